"""ReactionWheels: a reaction-wheel assembly, three wheels along the body axes, between a
satellite's controller and its dynamics.

Thin shell over swarm_fmu.core.wheels. Wired as controller.torque_B -> torque_cmd_B,
torque_B -> dynamics.torque_B, dynamics.omega_BN_B -> omega_BN_B:
- torque_B, h_dot_B and saturation are direct-feedthrough functions of the inputs just set
  (torque_cmd_B, omega_BN_B) and the wheel momentum h_B: the wheel rates that realize the command,
  h_dot = -u_cmd - omega x h, limited per wheel to +-tau_max and to 0 at a wheel's momentum limit,
  and the torque they apply to the body, -(h_dot + omega x h) (the command itself where no
  limit acts);
- doStep holds h_dot over the step: h_B(t + h) = h_B + h_dot h, clamped to +-h_max.
A set through pythonfmu computes them at once; a set the native loader stored (StepComplete) raises
the stale bit COMMAND, and the next get of them or doStep computes them (the same values: nothing
else they depend on changes in between).
"""
try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave, STALE
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave, STALE

import math

from pythonfmu.enums import Fmi2Status

from swarm_fmu.core import wheels

Z3 = (0.0, 0.0, 0.0)
COMMAND = 1                            # stale bit: torque_B, h_dot_B, saturation follow an input set


class ReactionWheels(SwarmSlave):
    description = "Reaction-wheel assembly, three wheels along the body axes (swarm-fmu)"
    state_attrs = ("h",)
    eager_refresh = True               # inputs_set computes at once what refresh computes later

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.vr_hmax = self.param("h_max", (2.0,), "momentum limit of each wheel", "N.m.s")
        self.vr_tmax = self.param("tau_max", (1.0,), "torque limit of each wheel motor", "N.m")
        self.vr_h0 = self.param("h0_B", Z3, "initial wheel momentum, body frame", "N.m.s")
        self.vr_u = self.input("torque_cmd_B", Z3, "commanded torque on the body (the controller's torque_B)",
                               "N.m", raises=COMMAND)
        self.vr_w = self.input("omega_BN_B", Z3, "body rate w.r.t. N in body frame (from the dynamics)", "rad/s",
                               raises=COMMAND)
        inputs = list(range(self.vr_u, self.vr_u + 6))
        self.vr_tau = self.output("torque_B", Z3, "torque the wheels apply to the body, -(h_dot + omega x h), "
                                                  "held over the next step", "N.m", inputs, needs=COMMAND)
        self.vr_h = self.output("h_B", Z3, "wheel momentum, body frame", "N.m.s")
        self.vr_hdot = self.output("h_dot_B", Z3, "wheel momentum rate (motor torque) over the next step", "N.m",
                                   inputs, needs=COMMAND)
        self.vr_sat = self.output("saturation", Z3, "per wheel: 0 free, 1 at its torque limit, 2 at its momentum "
                                                    "limit", "1", inputs, needs=COMMAND)
        self.wheels = None
        self.h = Z3
        self.h_dot = Z3

    def _wheels(self):
        return wheels.Wheels(self.r[self.vr_hmax], self.r[self.vr_tmax])

    def validate(self):                # finiteness: the base
        return wheels.problems(self._wheels())

    def initialize(self):
        self.wheels = self._wheels()
        self.h = wheels.clamp_momentum(self.wheels, self.vec(self.vr_h0))
        self._evaluate()

    def preview(self):
        self.initialize()

    def _evaluate(self):
        """The outputs from the inputs set so far and the momentum h."""
        self.h_dot, tau, sat = wheels.command(self.wheels, self.h, self.vec(self.vr_u), self.vec(self.vr_w))
        self.put(self.vr_tau, tau)
        self.put(self.vr_h, self.h)
        self.put(self.vr_hdot, self.h_dot)
        self.put(self.vr_sat, [float(s) for s in sat])
        self._ctl[STALE] = 0

    def inputs_set(self, vrs):
        if self.wheels is not None:    # direct feedthrough (before initialization: the preview)
            self._evaluate()

    def refresh(self, vrs, bits):
        if self.initialized:           # else: only a set before the preview raised it (as inputs_set)
            self._evaluate()

    def step(self, t, h):
        if self._ctl[STALE]:           # inputs the loader stored: h_dot from them first
            self._evaluate()
        self.h = wheels.advance(self.wheels, self.h, self.h_dot, h)
        if not math.isfinite(self.h[0] + self.h[1] + self.h[2]):
            self.log(f"{self.instance_name}: fmi2DoStep: h_B: the wheel momentum became non-finite in the step "
                     f"from t={t!r} s (h={self.h}, inputs torque_cmd_B={self.vec(self.vr_u)}, "
                     f"omega_BN_B={self.vec(self.vr_w)})", Fmi2Status.discard)
            return False
        self._evaluate()

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None and self.initialized:
            self.wheels = self._wheels()
            self._evaluate()
