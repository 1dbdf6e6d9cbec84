"""AttitudeController: the paper's fast terminal sliding-mode coordination law for one satellite.

Stateless; every output is a direct-feedthrough function of the inputs just set, computed
lazily, in two stages, when an output of the stage is read (and in doStep, for masters that read
only after a step):
- stage 1, control.tracking: s, sigma_BR, omega_BR_B, theta_err_deg depend on the own state and
  the reference only, so a master can read s_i(t_k) *before* it delivers the neighbours'
  coordination inputs; reading them computes only this stage;
- stage 2, control.torque: torque_cmd_B / torque_B also depend on the coordination inputs K, S,
  Phi, the network's per-receiver sums (see swarm_fmu.core.control).
Stale bits (fmus/swarm_fmu_slave.py): a set of the own state or the reference raises TRACKING and
TORQUE, a set of coord_* raises TORQUE; stage 1 clears TRACKING, stage 2 TORQUE. With both clear
doStep does nothing (pure_step: the native loader answers it).

In StepComplete the native loader computes the stale stages in C (fmus/loader/swarm_fmu_native.c,
the same operations in the same order) when a get needs them: stage 1's outputs are in self.r,
what stage 2 takes from it (Q, -R0) in self.x beside the manifold's coefficients, and stage 2 in
Python reads them from there too.
"""
try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave, STALE, fast
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave, STALE, fast
from array import array

from swarm_fmu.core import control
from swarm_fmu.core.inertia import inertia_problems
from swarm_fmu.core.sliding import Manifold, KINDS

EYE = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
Z3 = (0.0, 0.0, 0.0)
TRACKING, TORQUE = 1, 2                # stale bits: stage 1 (control.tracking), stage 2 (control.torque)
BOTH = TRACKING | TORQUE
NAN = float("nan")


class AttitudeController(SwarmSlave):
    description = "Fast terminal sliding-mode attitude coordination controller (swarm-fmu)"
    pure_step = True                   # doStep only computes stale outputs
    native_step = fast.NATIVE_CONTROLLER

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x.extend([0.0] * fast.NATIVE_SIZES[self.native_step][1])
        self.vr_J0 = self.param("J0", EYE, "nominal inertia J0 (row-major J0[1]..J0[9])", "kg.m2")
        self.vr_a = self.param("a", (0.6,), "linear manifold gain a", "1/s")
        self.vr_b = self.param("b", (0.8,), "terminal manifold gain b", "1/s")
        self.vr_alpha = self.param("alpha", (5.0 / 7.0,), "terminal exponent alpha, 0.5 < alpha < 1", "1")
        self.vr_eps = self.param("eps", (1e-4,), "radius of the C1 patch of sig(x)^alpha", "1")
        self.vr_d0 = self.param("d0", (0.02,), "switching gain d0", "rad/s2")
        self.vr_umax = self.param("u_max", (1.0,), "torque limit per axis (if limit_torque)", "N.m")
        self.vr_bl = self.param("boundary_layer", (0.0,), "0: exact sgn(s); > 0: sat(s/boundary_layer)", "1/s")
        # The manifold as an Integer, for hosts that set no Strings (fmpy's simulate_ssp): 1 fsm,
        # 2 lsm, 3 tsm; 0 (the start value) leaves the choice to the String `manifold`, kept for
        # hosts and archives that set it. swarm-run and the SSP export set manifold_kind.
        self.int_param("manifold_kind", 0, "sliding manifold: 1 fsm, 2 lsm, 3 tsm; "
                       "0: as the String manifold says", 0, len(KINDS))
        self.str_param("manifold", "fsm", "sliding manifold: fsm | lsm | tsm (used when manifold_kind = 0)")
        self.bool_param("limit_torque", True, "clip each torque component to +-u_max")
        own = self.input("sigma_BN", Z3, "own MRP sigma_BN", "1", raises=BOTH)
        self.input("omega_BN_B", Z3, "own body rate", "rad/s", raises=BOTH)
        self.input("sigma_RN", Z3, "reference MRP sigma_RN", "1", raises=BOTH)
        self.input("omega_RN_R", Z3, "reference rate in R", "rad/s", raises=BOTH)
        self.input("omega_dot_RN_R", Z3, "reference angular acceleration in R", "rad/s2", raises=BOTH)
        self.vr_coord = self.input("coord_K", (0.0,), "network: K_i = sum_j k^i_ij", "1/s", raises=TORQUE)
        self.input("coord_S", Z3, "network: S_i = sum_j k^j_ij s_j(t - T_ij)", "1/s2", raises=TORQUE)
        self.input("coord_Phi", (0.0,), "network: Phi_i = sum_j k^s_ij |s_j(t - T_ij)|^(1/2)", "rad/s2",
                   raises=TORQUE)
        self.vr_in = own
        n_in = self.vr_coord + 5 - own
        tracking_inputs = list(range(own, own + 12))         # sigma, omega, sigma_RN, omega_RN_R
        all_inputs = list(range(own, own + n_in))
        self.vr_ucmd = self.output("torque_cmd_B", Z3, "commanded torque before saturation", "N.m", all_inputs,
                                   needs=BOTH)
        self.vr_u = self.output("torque_B", Z3, "commanded torque after saturation", "N.m", all_inputs, needs=BOTH)
        self.vr_s = self.output("s", Z3, "sliding variable s_i", "1/s", tracking_inputs, needs=TRACKING)
        self.vr_se = self.output("sigma_BR", Z3, "attitude error MRP of B w.r.t. R (short set)", "1", tracking_inputs,
                                 needs=TRACKING)
        self.vr_we = self.output("omega_BR_B", Z3, "rate error omega_BN_B - C_BR omega_RN_R", "rad/s",
                                 tracking_inputs, needs=TRACKING)
        self.vr_theta = self.output("theta_err_deg", (0.0,), "principal attitude error angle", "deg", tracking_inputs,
                                    needs=TRACKING)
        assert self.vr_theta == self.vr_s + 9 and self.vr_u == self.vr_ucmd + 3     # _evaluate's slices
        self.params = None

    # the law's parameters -----------------------------------------------------------------
    def _J0(self):
        r = self.r[self.vr_J0:self.vr_J0 + 9]
        return (tuple(r[0:3]), tuple(r[3:6]), tuple(r[6:9]))

    def validate(self):
        r = self.r
        p = [f"J0: {x}" for x in inertia_problems(self._J0())]
        a, b, al, ep = r[self.vr_a], r[self.vr_b], r[self.vr_alpha], r[self.vr_eps]
        if not a > 0:
            p.append(f"a: must be > 0, got {a}")
        if not b > 0:
            p.append(f"b: must be > 0, got {b}")
        if not 0.5 < al < 1.0:
            p.append(f"alpha: must be in (0.5, 1), got {al}")
        if not ep > 0:
            p.append(f"eps: must be > 0, got {ep}")
        if not r[self.vr_d0] >= 0:
            p.append(f"d0: must be >= 0, got {r[self.vr_d0]}")
        if not r[self.vr_umax] > 0:
            p.append(f"u_max: must be > 0, got {r[self.vr_umax]}")
        if not r[self.vr_bl] >= 0:
            p.append(f"boundary_layer: must be >= 0, got {r[self.vr_bl]}")
        if self.manifold not in KINDS:
            p.append(f"manifold: must be one of {', '.join(KINDS)}, got {self.manifold!r}")
        elif self.manifold_kind and self.manifold not in (KINDS[0], self._kind()):
            p.append(f"manifold_kind = {self.manifold_kind} ({self._kind()}) and manifold = "
                     f"{self.manifold!r} disagree: set one of them")
        return p

    def native_offsets(self):
        return (self.vr_in, self.vr_coord, self.vr_J0, self.vr_alpha, self.vr_eps, self.vr_d0, self.vr_umax, self.vr_bl,
                self.vr_s, self.vr_ucmd)

    def _kind(self):
        """The manifold in use: manifold_kind if non-zero, else the String manifold."""
        return KINDS[self.manifold_kind - 1] if self.manifold_kind else self.manifold

    def initialize(self):
        r = self.r
        m = Manifold(self._kind(), r[self.vr_a], r[self.vr_b], r[self.vr_alpha], r[self.vr_eps])
        self.params = control.ControlParams(self._J0(), m, r[self.vr_d0],
                                            r[self.vr_umax] if self.limit_torque else None, r[self.vr_bl])
        self.x[fast.CTL_X_LIN:fast.CTL_X_LIMIT + 1] = array("d", (m.lin, m.term, 1.0 if self.limit_torque else 0.0))
        self._ctl[STALE] = BOTH
        self._evaluate(BOTH)

    # lazy direct feedthrough -------------------------------------------------------------
    def refresh(self, vrs, bits):
        if not self.initialized:
            return None
        try:
            self._evaluate(bits)
        except Exception as e:                   # never let an exception reach pythonfmu (fmi2Fatal)
            self._refuse("fmi2GetReal", f"{self._names(vrs)}: evaluating the law failed: {e!r}")
            return [NAN] * len(vrs)
        return None

    def _evaluate(self, bits):
        """Compute the stages `bits` asks for that are stale (stage 2 needs stage 1 current)."""
        ctl, r, x = self._ctl, self.r, self.x
        stale = ctl[STALE]
        j, q = self.vr_s, fast.CTL_X_Q
        if stale & TRACKING:
            i = self.vr_in
            v = r[i:i + 15].tolist()
            tr = control.tracking(self.params, tuple(v[0:3]), tuple(v[3:6]), tuple(v[6:9]), tuple(v[9:12]),
                                  tuple(v[12:15]))
            s, se, we = tr.s, tr.sigma_e, tr.omega_e
            r[j:j + 10] = array("d", (s[0], s[1], s[2], se[0], se[1], se[2], we[0], we[1], we[2], tr.theta_deg))
            x[q:q + 6] = array("d", (*tr.q, *tr.feedforward))          # CTL_X_Q, then CTL_X_FF
            stale &= ~TRACKING
            ctl[STALE] = stale
        if bits & TORQUE and stale & TORQUE:
            tr = control.Tracking(self.vec(j + 3), self.vec(j + 6), self.vec(j), tuple(x[q + 3:q + 6]),
                                  tuple(x[q:q + 3]), r[j + 9])         # stage 1, from C or from above
            c = self.vr_coord
            u_cmd, u = control.torque(self.params, tr, r[c], (r[c + 1], r[c + 2], r[c + 3]), r[c + 4])
            r[self.vr_ucmd:self.vr_ucmd + 6] = array("d", (u_cmd[0], u_cmd[1], u_cmd[2], u[0], u[1], u[2]))
            ctl[STALE] = stale & ~TORQUE

    def preview(self):
        self.initialize()

    def step(self, t, h):
        if self._ctl[STALE]:
            self._evaluate(BOTH)

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None:
            self.initialize()
