"""A user's controller FMU (plain pythonfmu) with the role's names, the paper's law from
swarm_fmu.core, but no declared dependencies: by FMI 2.0 every output then depends on every input,
including s on the coordination inputs. tests/runner/test_own_fmus.py uses it for accept_lag."""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Fmi2Initial, Real, String

from swarm_fmu.core import control
from swarm_fmu.core.sliding import Manifold

V3 = lambda n: [f"{n}[{k}]" for k in (1, 2, 3)]
INPUTS = V3("sigma_BN") + V3("omega_BN_B") + V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R") + \
    ["coord_K"] + V3("coord_S") + ["coord_Phi"]
OUTPUTS = V3("torque_cmd_B") + V3("torque_B") + V3("s") + V3("sigma_BR") + V3("omega_BR_B") + ["theta_err_deg"]
PARAMS = [f"J0[{k}]" for k in range(1, 10)] + ["a", "b", "alpha", "eps", "d0", "u_max", "boundary_layer"]


class MyController(Fmi2Slave):
    description = "the paper's law, no declared dependencies (test FMU)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v = dict.fromkeys(INPUTS + OUTPUTS + PARAMS, 0.0)
        self.v.update({"J0[1]": 1.0, "J0[5]": 1.0, "J0[9]": 1.0, "a": 0.6, "b": 0.8, "alpha": 5 / 7,
                       "eps": 1e-4, "d0": 0.02, "u_max": 1.0})
        self.manifold, self.limit_torque = "fsm", True
        for n in PARAMS:
            self.register_variable(Real(n, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                        getter=lambda n=n: self.v[n], setter=lambda x, n=n: self._set(n, x)))
        self.register_variable(String("manifold", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("limit_torque", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        for n in INPUTS:
            self.register_variable(Real(n, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        getter=lambda n=n: self.v[n], setter=lambda x, n=n: self._set(n, x)))
        for n in OUTPUTS:
            self.register_variable(Real(n, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact, getter=lambda n=n: self._out(n)))
        self.fresh = False

    def _set(self, n, x):
        self.v[n] = x
        self.fresh = False

    def _out(self, n):
        if not self.fresh:
            self._compute()
        return self.v[n]

    def _compute(self):
        v = self.v
        g = lambda n: tuple(v[x] for x in V3(n))
        J0 = tuple(tuple(v[f"J0[{3 * r + c + 1}]"] for c in range(3)) for r in range(3))
        p = control.ControlParams(J0, Manifold(self.manifold, v["a"], v["b"], v["alpha"], v["eps"]), v["d0"],
                                  v["u_max"] if self.limit_torque else None, v["boundary_layer"])
        tr = control.tracking(p, g("sigma_BN"), g("omega_BN_B"), g("sigma_RN"), g("omega_RN_R"), g("omega_dot_RN_R"))
        u_cmd, u = control.torque(p, tr, v["coord_K"], g("coord_S"), v["coord_Phi"])
        for name, vec in (("torque_cmd_B", u_cmd), ("torque_B", u), ("s", tr.s), ("sigma_BR", tr.sigma_e),
                          ("omega_BR_B", tr.omega_e)):
            for k, x in zip(V3(name), vec):
                v[k] = x
        v["theta_err_deg"] = tr.theta_deg
        self.fresh = True

    def do_step(self, t, h):
        return True
