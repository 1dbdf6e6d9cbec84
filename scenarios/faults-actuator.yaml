# paper.yaml without the torque limit, and sat3's actuators dead from t = 20 s (torque stuck
# at zero; the constant disturbance keeps acting on it). Coordination stays on: the healthy
# satellites keep receiving sat3's s and are pulled after it (Remark 3: the formation acts
# as a whole), so they leave the reference. Compare scenarios/faults-isolated.yaml, where
# sat3 also goes silent, and `--set network=null` (no coordination). Format:
# docs/scenario-format.md, "Faults".
extends: paper.yaml
name: faults-actuator
description: paper.yaml without the torque limit; sat3's actuators fail (torque 0) at t = 20 s.
controller:
  u_max: null
faults:
  actuators:
    - {satellite: sat3, fail_time: 20, stuck_B: [0, 0, 0]}
