"""SatelliteDynamics: a rigid satellite, J omega_dot = -omega x J omega + u + d, MRP attitude.

Thin shell over swarm_fmu.core.rigid_body: RK4 with `substeps` per communication step, the
input torque held over the step, shadow-set switching when |sigma_BN| > 1.
"""
try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave

import math

from pythonfmu.enums import Fmi2Status

from swarm_fmu.core import rigid_body
from swarm_fmu.core.inertia import inertia_problems
from swarm_fmu.core.mrp import short

EYE = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


class SatelliteDynamics(SwarmSlave):
    description = "Rigid-body attitude dynamics with MRP kinematics (swarm-fmu)"
    state_attrs = ("sigma", "omega", "shadow_switches")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.vr_J = self.param("J", EYE, "true inertia J (row-major J[1]..J[9] = J11 J12 J13 J21 ..), kg.m2")
        self.vr_sigma0 = self.param("sigma0", (0.0,) * 3, "initial MRP sigma_BN, 1")
        self.vr_omega0 = self.param("omega0", (0.0,) * 3, "initial body rate omega_BN_B, rad/s")
        self.vr_dist = self.param("disturbance_B", (0.0,) * 3, "constant disturbance torque, body frame, N.m")
        self.int_param("substeps", 1, "RK4 substeps per communication step, 1")
        self.vr_u = self.input("torque_B", (0.0,) * 3, "applied control torque, body frame, N.m")
        self.vr_sigma = self.output("sigma_BN", (0.0,) * 3, "MRP of body B w.r.t. inertial N (short set), 1")
        self.vr_omega = self.output("omega_BN_B", (0.0,) * 3, "body rate w.r.t. N in body frame, rad/s")
        self.int_output("shadow_switches", "number of switches to the MRP shadow set so far, 1")
        self.sigma = self.omega = (0.0, 0.0, 0.0)
        self.body = None

    def _J(self):
        r = self.r[self.vr_J:self.vr_J + 9]
        return (tuple(r[0:3]), tuple(r[3:6]), tuple(r[6:9]))

    def validate(self):
        problems = [f"J: {p}" for p in inertia_problems(self._J())]
        if self.substeps < 1:
            problems.append(f"substeps: must be >= 1, got {self.substeps}")
        return problems

    def initialize(self):
        self.body = rigid_body.Body.from_inertia(self._J())
        self.sigma = short(self.vec(self.vr_sigma0))
        self.omega = self.vec(self.vr_omega0)
        self.shadow_switches = 0
        self._publish()

    def _publish(self):
        self.put(self.vr_sigma, self.sigma)
        self.put(self.vr_omega, self.omega)

    def step(self, t, h):
        r, u, d = self.r, self.vr_u, self.vr_dist
        torque = (r[u] + r[d], r[u + 1] + r[d + 1], r[u + 2] + r[d + 2])
        self.sigma, self.omega, sw = rigid_body.propagate(self.body, self.sigma, self.omega, torque,
                                                          h, self.substeps)
        self.shadow_switches += sw
        sig, om = self.sigma, self.omega
        if not math.isfinite(sig[0] + sig[1] + sig[2] + om[0] + om[1] + om[2]):
            self.log(f"{self.instance_name}: the state became non-finite in the step from t={t!r} s "
                     f"(sigma={sig}, omega={om}); the motion diverged", Fmi2Status.error)
            return False
        self._publish()

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None and self.body is None:
            self.body = rigid_body.Body.from_inertia(self._J())
