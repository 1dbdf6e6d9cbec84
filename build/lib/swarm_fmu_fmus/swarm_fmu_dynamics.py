"""SatelliteDynamics: a rigid satellite, J omega_dot = -omega x J omega + u_a + d, MRP attitude.

Thin shell over swarm_fmu.core.rigid_body: RK4 with `substeps` per communication step, the
applied torque held over the step, shadow-set switching when |sigma_BN| > 1.

Actuator faults: the applied torque u_a of a step starting at t is `actuator_stuck_B` if
t >= `actuator_fail_time` (default 1e300: never), else the input torque_B plus `torque_bias_B`
(exactly torque_B when the bias is zero). `torque_applied_B` outputs u_a for the next step,
from the torque_B just set (direct feedthrough) and the FMU's time (the end of the last step):
at once for a set through pythonfmu, at the next get for one the native loader stored (stale bit
APPLIED; in StepComplete the same value, as nothing else it depends on changes before a doStep).

In StepComplete the native loader runs `step` in C (fmus/loader/swarm_fmu_native.c, the same
operations in the same order): the state is sigma_BN and omega_BN_B in self.r, and in self.x the
inverse inertia, the next step's time, the shadow switches and the substeps.
"""
try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave, STALE, fast
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave, STALE, fast

from array import array

from pythonfmu.enums import Fmi2Status

from swarm_fmu.core import actuator, rigid_body
from swarm_fmu.core.inertia import inertia_problems
from swarm_fmu.core.mrp import short

EYE = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
MAX_SUBSTEPS = 10000                   # one doStep of 10000 RK4 substeps takes ~0.1 s
APPLIED = 1                            # stale bit: torque_applied_B follows a torque_B set


class SatelliteDynamics(SwarmSlave):
    description = "Rigid-body attitude dynamics with MRP kinematics (swarm-fmu)"
    state_attrs = ("sigma", "omega", "shadow_switches", "t_next", "biased")
    eager_refresh = True               # inputs_set computes at once what refresh computes later
    native_step = fast.NATIVE_DYNAMICS
    sigma, omega = fast.Reals("vr_sigma"), fast.Reals("vr_omega")
    t_next, shadow_switches = fast.Native(fast.DYN_X_T_NEXT), fast.Native(fast.DYN_X_SWITCHES, int)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x.extend([0.0] * fast.NATIVE_SIZES[self.native_step][1])
        self.vr_J = self.param("J", EYE, "true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..)", "kg.m2")
        self.vr_sigma0 = self.param("sigma0", (0.0,) * 3, "initial MRP sigma_BN", "1")
        self.vr_omega0 = self.param("omega0", (0.0,) * 3, "initial body rate omega_BN_B", "rad/s")
        self.vr_dist = self.param("disturbance_B", (0.0,) * 3, "constant disturbance torque, body frame", "N.m")
        self.int_param("substeps", 1, f"RK4 substeps per communication step, 1 to {MAX_SUBSTEPS}", 1, MAX_SUBSTEPS)
        self.vr_u = self.input("torque_B", (0.0,) * 3, "control torque to apply (see torque_applied_B), body frame",
                               "N.m", raises=APPLIED)
        self.vr_sigma = self.output("sigma_BN", (0.0,) * 3, "MRP of body B w.r.t. inertial N (short set)", "1")
        self.vr_omega = self.output("omega_BN_B", (0.0,) * 3, "body rate w.r.t. N in body frame", "rad/s")
        self.int_output("shadow_switches", "number of switches to the MRP shadow set so far")   # in self.x
        # added last, so the value references above stay what they were
        self.vr_fail = self.param("actuator_fail_time", (1e300,),
                                  "from the first step starting at or after this time the actuators are stuck"
                                  " (+inf: never)", "s", allow_inf=True)
        self.vr_stuck = self.param("actuator_stuck_B", (0.0,) * 3, "torque of the failed actuators, body frame", "N.m")
        self.vr_bias = self.param("torque_bias_B", (0.0,) * 3, "actuator bias added to torque_B before failure", "N.m")
        self.vr_applied = self.output("torque_applied_B", (0.0,) * 3,
                                      "torque the actuators apply over the next step, body frame", "N.m",
                                      depends_on=range(self.vr_u, self.vr_u + 3), needs=APPLIED)
        self.sigma = self.omega = (0.0, 0.0, 0.0)
        self.body = None
        self.t_next = 0.0            # start of the next step: setupExperiment, then t + h
        self.biased = False

    def _J(self):
        r = self.r[self.vr_J:self.vr_J + 9]
        return (tuple(r[0:3]), tuple(r[3:6]), tuple(r[6:9]))

    def validate(self):                # finiteness and the bounds of substeps: the base
        return [f"J: {p}" for p in inertia_problems(self._J())]

    def experiment(self, start_time, stop_time, tolerance):
        self.t_next = start_time

    def native_offsets(self):
        return (self.vr_J, self.vr_u, self.vr_fail, self.vr_stuck, self.vr_bias, self.vr_dist, self.vr_sigma,
                self.vr_omega, self.vr_applied)

    def _make_body(self):
        """The body from J, and what the native step reads of it and of substeps in self.x."""
        self.body = rigid_body.Body.from_inertia(self._J())
        self.x[fast.DYN_X_JINV:fast.DYN_X_JINV + 9] = array("d", [v for row in self.body.Jinv for v in row])
        self.x[fast.DYN_X_SUBSTEPS] = self.substeps

    def initialize(self):
        self._make_body()
        self.sigma = short(self.vec(self.vr_sigma0))
        self.omega = self.vec(self.vr_omega0)
        self.shadow_switches = 0
        self.biased = any(self.vec(self.vr_bias))
        self._publish_applied()      # sigma_BN and omega_BN_B are self.sigma, self.omega (Reals views)

    def preview(self):
        self.initialize()

    def _publish_applied(self):
        self.put(self.vr_applied, self.applied(self.t_next))
        self._ctl[STALE] = 0

    def applied(self, t):
        """The torque the actuators apply over a step starting at t (core.actuator.applied)."""
        r, u, b, s = self.r, self.vr_u, self.vr_bias, self.vr_stuck
        return actuator.applied(r[u:u + 3], t, r[self.vr_fail], r[s:s + 3], r[b:b + 3])

    def inputs_set(self, vrs):
        self._publish_applied()

    def refresh(self, vrs, bits):
        self._publish_applied()

    def step(self, t, h):
        r, d = self.r, self.vr_dist
        a = self.applied(t)
        torque = (a[0] + r[d], a[1] + r[d + 1], a[2] + r[d + 2])
        self.sigma, self.omega, sw = rigid_body.propagate(self.body, self.sigma, self.omega, torque,
                                                          h, self.substeps)
        self.shadow_switches += sw
        sig, om = self.sigma, self.omega
        if not rigid_body.finite(sig, om):
            self.log(f"{self.instance_name}: fmi2DoStep: sigma_BN, omega_BN_B: the state became non-finite in the "
                     f"step from t={t!r} s (sigma={sig}, omega={om}); the motion diverged", Fmi2Status.discard)
            return False
        self.t_next = t + h
        self._publish_applied()

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None and self.body is None:
            self._make_body()
