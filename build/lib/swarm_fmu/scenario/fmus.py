"""The scenario's ``fmus:`` (which FMU fills a role, swarm-wide or per satellite) and
``components:`` (extra FMUs wired in through connections), as frozen records.

Only the structure is checked here (types, keys, that a path names an existing file); whether
an FMU fits its role is checked against its modelDescription by ``swarm_fmu.wiring.check``,
which reports at the positions recorded here. Format: docs/scenario-format.md, "Your own FMUs".
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

from .fields import Checker, Field, describe
from .positioned import BAD, Pos, PosDict, PosList

ROLES_TOP = ("dynamics", "controller", "reference")
ROLES_SAT = ("dynamics", "controller")
ENTRY_KEYS = ("fmu", "map", "parameters", "accept_lag")
COMPONENT_KEYS = ("fmu", "map", "parameters", "per_satellite", "connections")
BUILTIN = re.compile(r"[A-Z][A-Za-z0-9]*")          #: a built-in FMU's model name, e.g. ReactionWheels
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
ENDPOINT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z_][A-Za-z0-9_.]*)")
MAX_COMPONENTS, MAX_CONNECTIONS = 16, 256
FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


@dataclass(frozen=True)
class FmuEntry:
    """An FMU filling a role or a component: ``fmu`` is an absolute .fmu path, or a built-in
    model name (``builtin``). ``map``: role variable base -> the FMU's variable base;
    ``parameters``: the FMU's own extra parameters (FMI name -> value)."""
    fmu: str
    builtin: bool
    map: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    parameters: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))
    accept_lag: bool = False   #: the controller's s may depend on the coordination inputs (read lagged)
    pos: Pos = Pos("", 1, 1)   #: where the entry was written
    path: str = ""             #: its key path, e.g. satellites.sat1.fmus.dynamics
    key_pos: Mapping[str, tuple] = field(default_factory=lambda: MappingProxyType({}), hash=False)


@dataclass(frozen=True)
class ComponentSpec:
    """An extra FMU: one instance per satellite (``per_satellite``) or one for the swarm.
    ``connections``: ((from element, from variable base), (to element, to variable base)),
    elements being ``dynamics``, ``controller``, ``reference`` or a component's name."""
    name: str
    entry: FmuEntry
    per_satellite: bool
    connections: tuple[tuple[tuple[str, str], tuple[str, str]], ...]
    pos: Pos = Pos("", 1, 1)
    path: str = ""
    connection_pos: tuple = ()


def _location_dir(f: Field) -> str:
    return os.path.dirname(os.path.abspath(f.pos.file)) if f.pos.file else os.getcwd()


def _fmu_ref(ck: Checker, f: Field) -> tuple[str, bool] | None:
    """(absolute path or model name, builtin) of an ``fmu`` value."""
    if f.value is BAD:
        return None
    if not isinstance(f.value, str) or not f.value.strip():
        ck.add(f, f"got {describe(f.value)}", expected="a path to an .fmu file, or a built-in FMU's model name")
        return None
    v = f.value.strip()
    if BUILTIN.fullmatch(v):
        return v, True
    if not v.endswith(".fmu"):
        ck.add(f, f"{v!r} is neither an .fmu file nor a built-in FMU's model name",
               expected="a path ending in .fmu, or a model name such as ReactionWheels")
        return None
    p = v if os.path.isabs(v) else os.path.join(_location_dir(f), v)
    if not os.path.isfile(p):
        ck.add(f, f"no such file: {v} (relative paths are relative to the file that names them)",
               expected="an existing .fmu file")
        return None
    return os.path.normpath(p), False


def _names_map(ck: Checker, f: Field | None, what: str) -> tuple[dict, dict]:
    if f is None or f.value is None:
        return {}, {}
    if not ck.mapping(f, f.value.keys() if isinstance(f.value, PosDict) else (), what=what):
        return {}, {}
    out, pos = {}, {}
    for k in f.value:
        g = f.child(k)
        if not IDENT.fullmatch(str(k)):
            ck.add(g, f"{k!r} is not a variable name", expected="a variable base name, e.g. torque_B")
            continue
        if not isinstance(g.value, str) or not IDENT.fullmatch(g.value):
            ck.add(g, f"got {describe(g.value)}", expected="the FMU's variable base name")
            continue
        out[str(k)], pos[str(k)] = g.value, (g.pos, g.path)
    return out, pos


def _params(ck: Checker, f: Field | None) -> tuple[dict, dict]:
    if f is None or f.value is None:
        return {}, {}
    if not ck.mapping(f, f.value.keys() if isinstance(f.value, PosDict) else (), what="a mapping of FMU parameter names to values"):
        return {}, {}
    out, pos = {}, {}
    for k in f.value:
        g = f.child(k)
        v = g.value
        if isinstance(v, str) and FLOAT.fullmatch(v.strip()):     # YAML 1.1 reads 1e6 as a string
            v = float(v)
        if isinstance(v, bool) or (isinstance(v, (int, float)) and v == v and abs(v) != float("inf")) or isinstance(v, str):
            out[str(k)], pos[str(k)] = v, (g.pos, g.path)
        else:
            ck.add(g, f"got {describe(v)}", expected="a finite number, a boolean or a string")
    return out, pos


def entry(ck: Checker, f: Field, allow_lag: bool = True) -> FmuEntry | None:
    """An ENTRY: a path / model name, or {fmu, map, parameters[, accept_lag]}."""
    if isinstance(f.value, str):
        ref = _fmu_ref(ck, f)   # the caller writes an absolute path back into the document
        return None if ref is None else FmuEntry(ref[0], ref[1], pos=f.pos, path=f.path)
    if not ck.mapping(f, ENTRY_KEYS if allow_lag else ENTRY_KEYS[:3], required=("fmu",),
                      what="an .fmu path, or a mapping {fmu, map, parameters}"):
        return None
    g = f.child("fmu")
    ref = _fmu_ref(ck, g) if g is not None else None
    mp, mpos = _names_map(ck, f.child("map"), "a mapping of role variable names to the FMU's names")
    params, ppos = _params(ck, f.child("parameters"))
    lag = False
    if (g2 := f.child("accept_lag")) is not None and g2.value is not None:
        if not isinstance(g2.value, bool):
            ck.add(g2, f"got {describe(g2.value)}", expected="true or false")
        else:
            lag = g2.value
    if ref is None:
        return None
    if not ref[1]:                    # the effective document names the file absolutely (re-made anywhere)
        f.value["fmu"] = ref[0]
    return FmuEntry(ref[0], ref[1], MappingProxyType(mp), MappingProxyType(params), lag, f.pos, f.path,
                    MappingProxyType({**{f"map.{k}": v for k, v in mpos.items()},
                                      **{f"parameters.{k}": v for k, v in ppos.items()}}))


def role_entries(ck: Checker, f: Field | None, roles) -> Mapping[str, FmuEntry]:
    """``fmus: {ROLE: ENTRY, ...}`` -> {role: FmuEntry}."""
    if f is None or f.value is None or not ck.mapping(f, roles, what="a mapping of roles to FMUs"):
        return MappingProxyType({})
    out = {}
    for role in roles:
        g = f.child(role)
        if g is not None and g.value is not None and (e := entry(ck, g)) is not None:
            out[role] = e
            if isinstance(g.value, str) and not e.builtin:
                f.value[role] = e.fmu
    return MappingProxyType(out)


def _endpoint(ck: Checker, f: Field | None, elements) -> tuple[str, str] | None:
    if f is None:
        return None
    if not isinstance(f.value, str) or not (m := ENDPOINT.fullmatch(f.value.strip())):
        ck.add(f, f"got {describe(f.value)}", expected="ELEMENT.VARIABLE, e.g. controller.torque_B")
        return None
    if m.group(1) not in elements:
        ck.add(f, f"unknown element {m.group(1)!r}", expected="one of " + ", ".join(elements))
        return None
    return m.group(1), m.group(2)


def components(ck: Checker, root: Field) -> tuple[ComponentSpec, ...]:
    """``components: {NAME: {fmu, map, parameters, per_satellite, connections}}``."""
    f = root.child("components")
    if f is None or f.value is None or not ck.mapping(
            f, f.value.keys() if isinstance(f.value, PosDict) else (), what="a mapping of component names"):
        return ()
    names = [str(k) for k in f.value]
    if len(names) > MAX_COMPONENTS:
        ck.add(f, f"{len(names)} components", expected=f"at most {MAX_COMPONENTS}")
        return ()
    elements = ("dynamics", "controller", "reference", *names)
    out = []
    for name in names:
        g = f.child(name)
        if not re.fullmatch(r"[a-z][a-z0-9_]*", name) or name in ROLES_TOP or name == "network":
            ck.add(g, f"component name {name!r}", expected="lower-case letters, digits and _, not a role's name")
            continue
        if not ck.mapping(g, COMPONENT_KEYS, required=("fmu", "connections"), what="a component mapping"):
            continue
        sub = PosDict(g.value.pos, {k: g.value[k] for k in ("fmu", "map", "parameters") if k in g.value},
                      key_pos=g.value.key_pos)
        e = entry(ck, Field(sub, g.pos, g.path), allow_lag=False)
        if e is not None and not e.builtin:
            g.value["fmu"] = e.fmu
        per_sat = True
        if (p := g.child("per_satellite")) is not None and p.value is not None:
            if isinstance(p.value, bool):
                per_sat = p.value
            else:
                ck.add(p, f"got {describe(p.value)}", expected="true or false")
        conns, cpos = [], []
        c = g.child("connections")
        if c is not None and c.value is not BAD:
            if not isinstance(c.value, PosList) or not c.value:
                ck.add(c, f"got {describe(c.value)}", expected="a non-empty list of {from: A.x, to: B.y}")
            elif len(c.value) > MAX_CONNECTIONS:
                ck.add(c, f"{len(c.value)} connections", expected=f"at most {MAX_CONNECTIONS}")
            else:
                for item in c.items():
                    if not ck.mapping(item, ("from", "to"), required=("from", "to"), what="{from: A.x, to: B.y}"):
                        continue
                    a = _endpoint(ck, item.child("from"), elements)
                    b = _endpoint(ck, item.child("to"), elements)
                    if a is not None and b is not None:
                        if name not in (a[0], b[0]):
                            ck.add(item, f"the connection {a[0]}.{a[1]} -> {b[0]}.{b[1]} does not involve {name!r}")
                            continue
                        conns.append((a, b))
                        cpos.append((item.pos, item.path))
        if e is not None:
            out.append(ComponentSpec(name, e, per_sat, tuple(conns), g.pos, g.path, tuple(cpos)))
    return tuple(out)


def satellite_entries(ck: Checker, item: Field) -> Mapping[str, FmuEntry]:
    return role_entries(ck, item.child("fmus"), ROLES_SAT)


def top_entries(ck: Checker, root: Field) -> Mapping[str, FmuEntry]:
    return role_entries(ck, root.child("fmus"), ROLES_TOP)
