# The paper's example with actuators: each satellite's torque comes from a reaction-wheel
# assembly (the built-in ReactionWheels FMU, three wheels along the body axes) between the
# controller's torque and the dynamics: the wheels apply -(h_dot + omega x h) to the body, with
# each wheel's torque limited to tau_max and its momentum to h_max. The controller's own limit
# (u_max = 1 N m, paper.yaml) stays. Its effect on the example: docs/reproduction.md, "Reaction wheels".
extends: paper.yaml
name: paper-wheels
description: paper.yaml with a reaction-wheel assembly between each controller and its body.
components:
  wheels:
    fmu: ReactionWheels
    parameters: {h_max: 4.0, tau_max: 1.0}
    connections:
      - {from: controller.torque_B, to: wheels.torque_cmd_B}
      - {from: dynamics.omega_BN_B, to: wheels.omega_BN_B}
      - {from: wheels.torque_B, to: dynamics.torque_B}
