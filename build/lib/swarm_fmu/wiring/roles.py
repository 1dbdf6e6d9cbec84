"""The roles a swarm's FMUs fill, and their interfaces as the master and the SSP export see them.

Each satellite has a dynamics and a controller; the swarm has one reference (and, in the SSP
export, one network FMU). The names here are the FMI variable names of the built-in FMUs; the
parameter functions turn a scenario's records into the values the master sets.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..scenario.faults import fail_time_parameter


def V3(name: str) -> list[str]:
    """The three scalar FMI variables of a 3-vector: name[1], name[2], name[3]."""
    return [f"{name}[{k}]" for k in (1, 2, 3)]


#: model name of each built-in FMU (its file is <model>.fmu)
REFERENCE, DYNAMICS, CONTROLLER, NETWORK = ("AttitudeReference", "SatelliteDynamics",
                                            "AttitudeController", "SwarmNetwork")

REF_OUT = V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R")      #: reference -> controllers
DYN_OUT = V3("sigma_BN") + V3("omega_BN_B")                             #: dynamics -> its controller
CTL_STATE_IN = DYN_OUT + REF_OUT                                        #: controller: own state, reference
COORD = ["coord_K"] + V3("coord_S") + ["coord_Phi"]                     #: network -> controller
SLIDING = V3("s")                                                       #: controller -> network
TORQUE_IN = V3("torque_B")                                              #: controller -> dynamics
TORQUE_APPLIED = V3("torque_applied_B")                                 #: dynamics, with an actuator fault
#: what the master reads from a controller each step, in this order (see runner/plant.py's Out)
CTL_OUT = V3("torque_cmd_B") + V3("torque_B") + V3("sigma_BR") + V3("omega_BR_B") + ["theta_err_deg"]


@dataclass(frozen=True)
class Port:
    """One variable of a role's interface: a scalar (size 1, FMI name = base) or a vector
    (FMI names base[1] .. base[size])."""
    base: str
    size: int
    unit: str | None            #: the unit the role expects (None: Integer/Boolean/String)
    type: str = "Real"

    @property
    def names(self) -> list[str]:
        return [self.base] if self.size == 1 else [f"{self.base}[{k}]" for k in range(1, self.size + 1)]


@dataclass(frozen=True)
class Role:
    """A role's declared interface: what a master connects and sets, and which outputs must
    not depend directly on which inputs (so the master may read them before setting those)."""
    name: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    parameters: tuple[Port, ...]
    #: output base -> input bases it must NOT depend on directly (read before those are set)
    independent: tuple[tuple[str, tuple[str, ...]], ...] = ()
    optional: frozenset = frozenset()    #: bases a user FMU may lack (only used when present)

    def port(self, base: str) -> Port | None:
        for p in self.inputs + self.outputs + self.parameters:
            if p.base == base:
                return p
        return None

    def causality(self, base: str) -> str | None:
        for kind, ports in (("input", self.inputs), ("output", self.outputs), ("parameter", self.parameters)):
            if any(p.base == base for p in ports):
                return kind
        return None


_v = lambda base, unit: Port(base, 3, unit)
_s = lambda base, unit, type="Real": Port(base, 1, unit, type)

REFERENCE_ROLE = Role(
    "reference", inputs=(),
    outputs=(_v("sigma_RN", "1"), _v("omega_RN_R", "rad/s"), _v("omega_dot_RN_R", "rad/s2")),
    parameters=(_v("amplitude", "rad/s"), _v("period", "s"), _v("phase", "rad"), _v("sigma0", "1"),
                _s("substeps", None, "Integer")))

DYNAMICS_ROLE = Role(
    "dynamics", inputs=(_v("torque_B", "N.m"),),
    outputs=(_v("sigma_BN", "1"), _v("omega_BN_B", "rad/s"), _v("torque_applied_B", "N.m")),
    parameters=(Port("J", 9, "kg.m2"), _v("sigma0", "1"), _v("omega0", "rad/s"), _v("disturbance_B", "N.m"),
                _s("substeps", None, "Integer"), _s("actuator_fail_time", "s"), _v("actuator_stuck_B", "N.m"),
                _v("torque_bias_B", "N.m")),
    independent=(("sigma_BN", ("torque_B",)), ("omega_BN_B", ("torque_B",))),
    optional=frozenset({"torque_applied_B", "actuator_fail_time", "actuator_stuck_B", "torque_bias_B"}))

CONTROLLER_ROLE = Role(
    "controller",
    inputs=(_v("sigma_BN", "1"), _v("omega_BN_B", "rad/s"), _v("sigma_RN", "1"), _v("omega_RN_R", "rad/s"),
            _v("omega_dot_RN_R", "rad/s2"), _s("coord_K", "1/s"), _v("coord_S", "1/s2"), _s("coord_Phi", "rad/s2")),
    outputs=(_v("torque_cmd_B", "N.m"), _v("torque_B", "N.m"), _v("s", "1/s"), _v("sigma_BR", "1"),
             _v("omega_BR_B", "rad/s"), _s("theta_err_deg", "deg")),
    parameters=(Port("J0", 9, "kg.m2"), _s("a", "1/s"), _s("b", "1/s"), _s("alpha", "1"), _s("eps", "1"),
                _s("d0", "rad/s2"), _s("u_max", "N.m"), _s("boundary_layer", "1/s"),
                _s("manifold", None, "String"), _s("manifold_kind", None, "Integer"),
                _s("limit_torque", None, "Boolean")),
    independent=tuple((o, ("coord_K", "coord_S", "coord_Phi")) for o in ("s", "sigma_BR", "omega_BR_B", "theta_err_deg")))

ROLES = {r.name: r for r in (REFERENCE_ROLE, DYNAMICS_ROLE, CONTROLLER_ROLE)}


def _flat(name, m):
    return {f"{name}[{i + 1}]": float(x) for i, x in enumerate(v for row in m for v in row)}


def _vec(name, v):
    return dict(zip(V3(name), (float(x) for x in v)))


def dynamics_parameters(sat, substeps, actuator=None, h=None):
    """The dynamics FMU's parameters; `actuator` (scenario.faults.Actuator, needs the step h)
    adds the actuator fault (fail time snapped on the grid: see fail_time_parameter)."""
    p = {**_flat("J", sat.J), **_vec("sigma0", sat.sigma0), **_vec("omega0", sat.omega0),
         **_vec("disturbance_B", sat.disturbance), "substeps": int(substeps)}
    if actuator is not None:
        p.update({"actuator_fail_time": fail_time_parameter(actuator, h),
                  **_vec("actuator_stuck_B", actuator.stuck_B), **_vec("torque_bias_B", actuator.bias_B)})
    return p


#: the controller's Integer manifold_kind of each manifold (0 would defer to its String `manifold`)
MANIFOLD_KIND = {"fsm": 1, "lsm": 2, "tsm": 3}


def controller_parameters(sat):
    """The controller FMU's parameters. The manifold goes in as the Integer manifold_kind, not
    the String manifold, so that hosts without String parameters (fmpy.simulate_ssp) can set it."""
    c = sat.controller
    return {**_flat("J0", sat.J0), "a": c.a, "b": c.b, "alpha": c.alpha, "eps": c.eps, "d0": c.d0,
            "u_max": 1.0 if c.u_max is None else c.u_max, "limit_torque": c.u_max is not None,
            "boundary_layer": c.boundary_layer, "manifold_kind": MANIFOLD_KIND[c.manifold]}


def reference_parameters(ref, substeps):
    return {**_vec("amplitude", ref.amplitude), **_vec("period", ref.period), **_vec("phase", ref.phase),
            **_vec("sigma0", ref.sigma0), "substeps": int(substeps)}
