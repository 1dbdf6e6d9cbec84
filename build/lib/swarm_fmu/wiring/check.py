"""Does each FMU fit the role it fills? Checked against its modelDescription before anything runs.

For every component that fills a role, each role variable the master connects, reads or sets
must exist in the FMU under its (mapped) name, with the role's causality, type, vector size and
unit; a controller's ``s`` (and its tracking outputs) must not depend directly on the
coordination inputs, unless the entry says ``accept_lag: true``, in which case the master
reads them before it sets this step's coordination inputs: with the previous step's (a one-step
lag on the coordination term, accepted explicitly). A role parameter the FMU lacks is refused
when the scenario gives it a value other than the role's default (``ROLE_DEFAULTS``), and left
out otherwise. Every problem is reported at once, at the scenario position of the entry.
"""
from __future__ import annotations

import math

from ..scenario.errors import Problem
from .roles import CONTROLLER_ROLE, ROLES, Port
from .system import Component, SystemWiring

#: values of role parameters that an FMU lacking them is taken to have (else: refused)
ROLE_DEFAULTS = {
    "dynamics": {"disturbance_B": 0.0, "substeps": 1, "actuator_fail_time": 1e300,
                 "actuator_stuck_B": 0.0, "torque_bias_B": 0.0},
    "controller": {"manifold": "fsm", "manifold_kind": 1, "boundary_layer": 0.0},
    "reference": {"substeps": 1},
}
#: outputs the master reads from a role, besides what the connections carry
OBSERVED = {"controller": ("torque_cmd_B", "torque_B", "s", "sigma_BR", "omega_BR_B", "theta_err_deg"),
            "dynamics": ("sigma_BN", "omega_BN_B"), "reference": ()}
FMI_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Integer"}


class FmuInterfaceError(ValueError):
    """The FMUs do not fit their roles; carries every problem (file:line:col key: message)."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(str(p) for p in self.problems))


def _problem(comp: Component, message: str, key: str = "", expected: str | None = None) -> Problem:
    e = comp.entry
    if e is None:
        return Problem("", 0, 0, comp.name, message, expected)
    pos, path = e.key_pos.get(key, (e.pos, e.path)) if key else (e.pos, e.path)
    return Problem(pos.file, pos.line, pos.column, path, message, expected)


def _same_unit(a: str | None, b: str | None) -> bool:
    norm = lambda u: (u or "").replace(" ", "").replace("*", ".").replace("^", "")
    return norm(a) == norm(b) or a is None or b is None


def _needed_ports(comp: Component, wiring: SystemWiring, fault_applied: bool) -> dict[str, set]:
    """Role variable bases of ``comp`` that the master uses: {'input': {...}, 'output': {...}}."""
    role = ROLES[comp.role]
    used = {"input": set(), "output": set(OBSERVED[comp.role])}
    for c in wiring.connections:
        if c.end_element == comp.name:
            used["input"].add(c.end_connector.partition("[")[0])
        if c.start_element == comp.name:
            used["output"].add(c.start_connector.partition("[")[0])
    if comp.role == "dynamics" and fault_applied:
        used["output"].add("torque_applied_B")
    used["input"] = {b for b in used["input"] if role.port(b) is not None}
    used["output"] = {b for b in used["output"] if role.port(b) is not None}
    return used


def check_component(comp: Component, md, wiring: SystemWiring) -> list[Problem]:
    """Every way ``comp``'s FMU (modelDescription ``md``) does not fit its role."""
    problems = []
    role = ROLES[comp.role]
    vars_ = {v.name: v for v in md.modelVariables}
    params = dict(comp.parameters)
    fault = any(k == comp.fmi_name("actuator_fail_time") for k in params)

    def check_port(port: Port, causality: str, key_base: str):
        names = [comp.fmi_name(n) for n in port.names]
        mapped = comp.fmi_name(port.base)
        key = f"map.{port.base}" if mapped != port.base else ""
        missing = [n for n in names if n not in vars_]
        if missing:
            shown = mapped if port.size == 1 else f"{mapped}[1..{port.size}]"
            problems.append(_problem(comp, f"the FMU {md.modelName!r} has no {causality} {shown!r} for the"
                                           f" {role.name} role's {port.base!r}"
                                           + ("" if key else f" (map it: map: {{{port.base}: NAME}})"), key,
                                     expected=f"{port.size} {port.type} {causality}(s) named {shown}"))
            return
        if port.size > 1 and f"{mapped}[{port.size + 1}]" in vars_:
            problems.append(_problem(comp, f"{mapped!r} has more than {port.size} elements in {md.modelName!r}",
                                     key, expected=f"a {port.size}-vector"))
        for n in names:
            v = vars_[n]
            if v.causality != causality:
                problems.append(_problem(comp, f"{n!r} of {md.modelName!r} is {v.causality}, the {role.name}"
                                               f" role needs {causality}", key))
                return
            if FMI_TYPES.get(v.type, v.type) != port.type:
                problems.append(_problem(comp, f"{n!r} of {md.modelName!r} is {v.type}, the role needs {port.type}", key))
                return
            if port.type == "Real" and not _same_unit(getattr(v, "unit", None), port.unit):
                problems.append(_problem(comp, f"{n!r} of {md.modelName!r} has unit {v.unit!r}, the {role.name}"
                                               f" role's {port.base!r} is in {port.unit!r}", key))
                return

    used = _needed_ports(comp, wiring, fault)
    for port in role.inputs:
        if port.base in used["input"]:
            check_port(port, "input", port.base)
    for port in role.outputs:
        if port.base in used["output"]:
            check_port(port, "output", port.base)
    defaults = ROLE_DEFAULTS.get(role.name, {})
    missing = {}                      # role parameter base -> FMU base, reported once per base
    for name, value in comp.parameters:
        base = name.partition("[")[0]
        role_base = next((rb for rb, fb in comp.rename if fb == base), base)
        port = role.port(role_base)
        if name in vars_:
            v = vars_[name]
            if v.causality not in ("parameter", "input") or v.variability == "constant":
                problems.append(_problem(comp, f"{name!r} of {md.modelName!r} is {v.causality}"
                                               f" ({v.variability}), not a parameter that can be set"))
            continue
        if port is None:              # an extra parameter the user asked for
            problems.append(_problem(comp, f"the FMU {md.modelName!r} has no variable {name!r}",
                                     f"parameters.{name}"))
            continue
        if role_base in ("manifold", "manifold_kind") and ({comp.fmi_name("manifold"), comp.fmi_name("manifold_kind")}
                                                           & set(vars_)):
            continue                  # the manifold is set in whichever form the FMU has
        default = defaults.get(role_base)
        same = default is not None and (value == default or (isinstance(value, float) and isinstance(default, float)
                                                             and math.isclose(value, default)))
        if not same:
            missing.setdefault(role_base, base)
    for role_base, base in missing.items():
        port = role.port(role_base)
        shown = base if port.size == 1 else f"{base}[1..{port.size}]"
        key = f"map.{role_base}" if base != role_base else ""
        problems.append(_problem(comp, f"the FMU {md.modelName!r} has no parameter {shown!r} for the {role.name}"
                                       f" role's {role_base!r}, which the scenario sets"
                                       + ("" if key else f" (map it: map: {{{role_base}: NAME}})"), key))
    if comp.role == "controller":
        problems += _check_independence(comp, md, vars_)
    return problems


def _check_independence(comp: Component, md, vars_) -> list[Problem]:
    """A controller's s must be readable before this step's coordination inputs are set."""
    if comp.entry is not None and comp.entry.accept_lag:
        return []
    coord = {comp.fmi_name(n) for p in CONTROLLER_ROLE.inputs if p.base.startswith("coord_") for n in p.names}
    out = []
    deps = {u.variable.name: u.dependencies for u in md.outputs}
    for base in ("s", "sigma_BR", "omega_BR_B", "theta_err_deg"):
        port = CONTROLLER_ROLE.port(base)
        for n in (comp.fmi_name(x) for x in port.names):
            if n not in deps:
                continue
            d = deps[n]
            if d is None or any(v.name in coord for v in d):      # None: depends on every input
                out.append(_problem(comp, f"the controller FMU {md.modelName!r} declares that {n!r} depends on"
                                          " the coordination inputs (ModelStructure), so s_i(t_k) cannot be read"
                                          " before they are set; with accept_lag: true the master reads it with"
                                          " the previous step's coordination inputs (a one-step lag)"))
                return out
    return out


def check_wiring(wiring: SystemWiring, model_descriptions: dict) -> list[Problem]:
    """Every problem of every component that fills a role with a user FMU (built-ins fit by
    construction). ``model_descriptions``: component name -> fmpy ModelDescription."""
    problems = []
    for comp in wiring.components:
        if comp.role in ROLES and comp.entry is not None and comp.name in model_descriptions:
            problems += check_component(comp, model_descriptions[comp.name], wiring)
    names = {c.name for c in wiring.components}
    for comp in wiring.components:
        if comp.role is None and comp.name in model_descriptions:
            vars_ = {v.name: v for v in model_descriptions[comp.name].modelVariables}
            for c in wiring.connections:
                for el, var, want in ((c.start_element, c.start_connector, "output"),
                                      (c.end_element, c.end_connector, "input")):
                    if el == comp.name:
                        n = comp.fmi_name(var)
                        if n not in vars_:
                            problems.append(_problem(comp, f"the FMU {model_descriptions[comp.name].modelName!r}"
                                                           f" has no variable {n!r} (component {comp.name})"))
                        elif vars_[n].causality != want:
                            problems.append(_problem(comp, f"{n!r} of component {comp.name} is"
                                                           f" {vars_[n].causality}, the connection needs {want}"))
    del names
    for comp in wiring.components:                # the user's own parameters: of the FMU's type
        md = model_descriptions.get(comp.name)
        if md is None or comp.entry is None:
            continue
        vars_ = {v.name: v for v in md.modelVariables}
        for name, value in comp.entry.parameters.items():
            v = vars_.get(name)
            if v is None:
                if comp.role is None:
                    problems.append(_problem(comp, f"the FMU {md.modelName!r} has no variable {name!r}",
                                             f"parameters.{name}"))
                continue
            ok = {"Real": isinstance(value, (int, float)) and not isinstance(value, bool),
                  "Integer": isinstance(value, int) and not isinstance(value, bool),
                  "Enumeration": isinstance(value, int) and not isinstance(value, bool),
                  "Boolean": isinstance(value, bool), "String": isinstance(value, str)}.get(v.type, True)
            if not ok:
                problems.append(_problem(comp, f"{name!r} of {md.modelName!r} is {v.type}; got {value!r}",
                                         f"parameters.{name}", expected=f"a {v.type} value"))
    return list(dict.fromkeys(problems))
