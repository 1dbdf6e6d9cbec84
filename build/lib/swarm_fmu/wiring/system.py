"""The swarm as a system of components, connections and parameter values (typed records).

The swarm's wiring written down once as data, for the SSP export and for any master that reads it
(the FMU plant steps the same connections):

  reference.{sigma_RN, omega_RN_R, omega_dot_RN_R}[k] -> <sat>_controller (same names)
  <sat>_dynamics.{sigma_BN, omega_BN_B}[k]            -> <sat>_controller (same names)
  <sat>_controller.s[k]                               -> network.<sat>.s[k]
  network.<sat>.coord_{K, S[k], Phi}                  -> <sat>_controller.coord_{K, S[k], Phi}
  <sat>_controller.torque_B[k]                        -> <sat>_dynamics.torque_B[k]

Parameter values are those the master sets (``dynamics_parameters``, with a satellite's actuator
fault if any, ``controller_parameters``, ``reference_parameters``); the network FMU has none (its
tables, link faults included, are in its resources).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from .roles import (MANIFOLD_KIND, COORD, CONTROLLER, DYN_OUT, DYNAMICS, NETWORK, REF_OUT, REFERENCE, SLIDING,
                    TORQUE_IN, controller_parameters, dynamics_parameters, reference_parameters)


@dataclass(frozen=True)
class Component:
    name: str                      #: element name in the system
    model: str                     #: FMU model name (a built-in one, or a user FMU's modelName)
    parameters: tuple              #: ((FMI variable name, Python value), ...), in a stable order
    role: str | None = None        #: reference | dynamics | controller | network | None (extra)
    satellite: str | None = None   #: the satellite it belongs to (None: swarm-wide)
    fmu: str | None = None         #: a user FMU's .fmu path (None: the built-in FMU `model`)
    rename: tuple = ()             #: ((role variable base, FMU variable base), ...)
    entry: object = field(default=None, compare=False, hash=False)   #: scenario.fmus.FmuEntry

    def fmi_name(self, var: str) -> str:
        """The FMU's own name of a role variable (``torque_B[2]`` -> ``tau[2]`` with torque_B: tau)."""
        base, sep, idx = var.partition("[")
        for role_base, fmu_base in self.rename:
            if role_base == base:
                return fmu_base + sep + idx
        return var

    @property
    def instance_name(self) -> str:
        """The FMI instance name swarm-run gives it: reference, <sat>.dynamics, <sat>.wheels, ..."""
        if self.satellite is None:
            return self.name
        return f"{self.satellite}.{self.name[len(self.satellite) + 1:]}"


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass(frozen=True)
class SystemWiring:
    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    h: float
    t_end: float

    def concrete(self, models: dict, model_descriptions: dict) -> "SystemWiring":
        """This wiring in the FMUs' own terms, for a tool that knows nothing of roles: every
        connector under the FMU's own name (``Component.fmi_name``), user FMUs renamed to the
        model keys in ``models`` (old model -> new), and only the parameters each FMU has (a
        role parameter the check let a user FMU lack is left out)."""
        comps, by = [], {}
        for c in self.components:
            m = models.get(c.model, c.model)
            md = model_descriptions.get(m)
            names = {v.name for v in md.modelVariables} if md is not None else None
            params = tuple((k, v) for k, v in c.parameters if names is None or k in names)
            by[c.name] = c
            comps.append(Component(c.name, m, params, c.role, c.satellite))
        name = lambda el, var: by[el].fmi_name(var) if el in by else var
        conns = tuple(Connection(k.start_element, name(k.start_element, k.start_connector),
                                 k.end_element, name(k.end_element, k.end_connector)) for k in self.connections)
        return SystemWiring(self.name, tuple(comps), conns, self.h, self.t_end)


def var_prefix(name: str) -> str:
    """A satellite's name in the network FMU's variable names (as fmus/swarm_fmu_network.py)."""
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) else f"'{name}'"


def element_names(sat_name: str) -> tuple[str, str]:
    return f"{sat_name}_dynamics", f"{sat_name}_controller"


def _renamed(entry, params: dict) -> tuple[tuple, tuple]:
    """(parameters under the FMU's own names, plus its extra parameters; the rename pairs)."""
    rename = tuple(sorted(entry.map.items())) if entry is not None else ()
    comp = Component("", "", (), rename=rename)
    out = {comp.fmi_name(k): v for k, v in params.items()}
    if entry is not None:
        out.update(entry.parameters)
    return tuple(out.items()), rename


def _role_component(name, role, model, params, sat_name, entry):
    if role == "controller" and entry is not None and not entry.builtin:
        kinds = {v: k for k, v in MANIFOLD_KIND.items()}     # a user FMU may take either form
        params = {**params, "manifold": kinds[params["manifold_kind"]]}
    if entry is not None and entry.builtin:
        model, entry_fmu = entry.fmu, None
    else:
        entry_fmu = entry.fmu if entry is not None else None
    p, rename = _renamed(entry, params)
    return Component(name, model if entry_fmu is None else f"file:{entry_fmu}", p, role, sat_name,
                     entry_fmu, rename, entry)


def swarm_wiring(scenario) -> SystemWiring:
    """The scenario's system: every instance with its parameters, and every connection, in role
    variable names (``Component.fmi_name`` gives an FMU's own). Extra components' connections
    replace the default connection into the same input."""
    sim = scenario.simulation
    entry = getattr(scenario, "entry", lambda role, i=None: None)
    comps = [_role_component("reference", "reference", REFERENCE,
                             reference_parameters(scenario.reference, sim.substeps), None, entry("reference"))]
    conns = []
    faults = getattr(scenario, "faults", None)
    extras = tuple(getattr(scenario, "components", ()))
    for i, sat in enumerate(scenario.satellites):
        dyn, ctl = element_names(sat.name)
        net = var_prefix(sat.name)
        act = faults.actuator(i) if faults is not None else None       # an actuator fault: as swarm-run
        dyn_params = (dynamics_parameters(sat, sim.substeps, act, sim.h) if act
                      else dynamics_parameters(sat, sim.substeps))
        comps += [_role_component(dyn, "dynamics", DYNAMICS, dyn_params, sat.name, entry("dynamics", i)),
                  _role_component(ctl, "controller", CONTROLLER, controller_parameters(sat), sat.name,
                                  entry("controller", i))]
        sat_conns = [Connection("reference", v, ctl, v) for v in REF_OUT]
        sat_conns += [Connection(dyn, v, ctl, v) for v in DYN_OUT]
        sat_conns += [Connection(ctl, v, "network", f"{net}.{v}") for v in SLIDING]
        sat_conns += [Connection("network", f"{net}.{v}", ctl, v) for v in COORD]
        sat_conns += [Connection(ctl, v, dyn, v) for v in TORQUE_IN]
        elements = {"dynamics": dyn, "controller": ctl, "reference": "reference"}
        for spec in extras:
            elements[spec.name] = f"{sat.name}_{spec.name}" if spec.per_satellite else spec.name
        for spec in extras:
            if not spec.per_satellite and i > 0:
                continue
            if spec.per_satellite or i == 0:
                name = elements[spec.name]
                p, rename = _renamed(spec.entry, {})
                model = spec.entry.fmu if spec.entry.builtin else f"file:{spec.entry.fmu}"
                comps.append(Component(name, model, p, None, sat.name if spec.per_satellite else None,
                                       None if spec.entry.builtin else spec.entry.fmu, rename, spec.entry))
        for spec in extras:
            if not spec.per_satellite and i > 0 and all(e[0] == spec.name or e[0] == "reference"
                                                          for c in spec.connections for e in c):
                continue
            for (ea, va), (eb, vb) in spec.connections:
                a, b = elements[ea], elements[eb]
                for k in _indices(va, vb):
                    end = (b, vb + k)
                    sat_conns = [c for c in sat_conns if (c.end_element, c.end_connector) != end]
                    sat_conns.append(Connection(a, va + k, b, vb + k))
        conns += sat_conns
    comps.append(Component("network", NETWORK, (), "network"))
    return SystemWiring(scenario.name, tuple(comps), tuple(dict.fromkeys(conns)), sim.h, sim.t_end)


def _indices(va: str, vb: str) -> list[str]:
    """The element suffixes of a connection given by base names: [1]..[3] for the 3-vectors of
    the roles, "" for scalars (an extra component's vectors follow its role partner's size)."""
    from .roles import ROLES
    for role in ROLES.values():
        for base in (va, vb):
            port = role.port(base)
            if port is not None:
                return [""] if port.size == 1 else [f"[{k}]" for k in range(1, port.size + 1)]
    return [f"[{k}]" for k in (1, 2, 3)]
