"""AttitudeReference: the desired attitude, omega_d,k(t) = A_k cos(t/P_k + phi_k), sigma_RN integrated.

In StepComplete the native loader runs `step` in C (fmus/loader/swarm_fmu_native.c, the same
operations in the same order): the state is sigma_RN in self.r, the substeps in self.x.
"""
try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave, fast
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave, fast

from swarm_fmu.core import reference
from swarm_fmu.core.mrp import short

MAX_SUBSTEPS = 10000


class AttitudeReference(SwarmSlave):
    description = "Reference attitude motion omega_d(t) = A cos(t/P + phi), MRP sigma_RN (swarm-fmu)"
    state_attrs = ("sigma",)
    native_step = fast.NATIVE_REFERENCE
    sigma = fast.Reals("vr_sigma")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x.extend([0.0] * fast.NATIVE_SIZES[self.native_step][1])
        self.vr_amp = self.param("amplitude", (0.0,) * 3, "amplitude A_k of omega_d,k", "rad/s")
        self.vr_period = self.param("period", (1.0,) * 3, "period parameter P_k of omega_d,k (argument t/P_k)", "s")
        self.vr_phase = self.param("phase", (0.0,) * 3, "phase phi_k of omega_d,k", "rad")
        self.vr_sigma0 = self.param("sigma0", (0.0,) * 3, "initial MRP sigma_RN", "1")
        self.int_param("substeps", 1, f"RK4 substeps per communication step, 1 to {MAX_SUBSTEPS}", 1, MAX_SUBSTEPS)
        self.vr_sigma = self.output("sigma_RN", (0.0,) * 3, "MRP of reference R w.r.t. inertial N (short set)", "1")
        self.vr_omega = self.output("omega_RN_R", (0.0,) * 3, "reference rate in frame R", "rad/s")
        self.vr_omega_dot = self.output("omega_dot_RN_R", (0.0,) * 3, "reference angular acceleration in R",
                                        "rad/s2")
        self.sigma = (0.0, 0.0, 0.0)
        self.motion = None
        self.start_time = 0.0

    def validate(self):                # finiteness and the bounds of substeps: the base
        return [f"period[{k + 1}]: must be non-zero" for k, p in enumerate(self.vec(self.vr_period)) if p == 0.0]

    def native_offsets(self):
        return self.vr_amp, self.vr_period, self.vr_phase, self.vr_sigma, self.vr_omega, self.vr_omega_dot

    def _motion(self):
        self.x[fast.REF_X_SUBSTEPS] = self.substeps
        return reference.ReferenceMotion(self.vec(self.vr_amp), self.vec(self.vr_period), self.vec(self.vr_phase))

    def initialize(self):
        self.motion = self._motion()
        self.sigma = short(self.vec(self.vr_sigma0))
        self._publish(self.start_time)

    def preview(self):
        self.initialize()

    def _publish(self, t):
        """omega_RN_R and omega_dot_RN_R at t (sigma_RN is self.sigma, a Reals view)."""
        self.put(self.vr_omega, self.motion.omega(t))
        self.put(self.vr_omega_dot, self.motion.omega_dot(t))

    def experiment(self, start_time, stop_time, tolerance):
        self.start_time = start_time or 0.0

    def step(self, t, h):
        self.sigma, _ = reference.propagate(self.motion, self.sigma, t, h, self.substeps)
        self._publish(t + h)

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None:
            self.motion = self._motion()
