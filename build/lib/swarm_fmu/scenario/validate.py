"""Turn a merged, located scenario document into :class:`~.model.Scenario` records.

Every rule of ``docs/scenario-format.md`` is checked here (the network
section in :mod:`.network_check`); all problems are collected, then raised at
once as a :class:`~.errors.ScenarioError`.
"""
from __future__ import annotations

import re
import numpy as np

from .errors import ScenarioError
from .fields import Checker, Field, lookup
from . import fmus as fmu_entries
from .model import TOP_KEYS, MANIFOLDS, PAIRS_ALL_MAX_SATS, PAIRS_MODES, Controller, Output, Reference, Satellite, Scenario, Simulation
from .network_check import build_network
from .faults import build_faults
from .generate import generate_satellites
from .sweep import build_sweep
from .positioned import BAD, PosDict

SAT_KEYS = ("name", "J0", "dJ", "sigma0", "omega0", "disturbance", "disturbance_scale", "controller", "fmus")
CTRL_KEYS = ("manifold", "a", "b", "alpha", "eps", "d0", "u_max", "boundary_layer")
SIM_KEYS = ("t_end", "h", "substeps", "log_every", "seed", "tolerances_deg")

SCENARIO_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
SATELLITE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}")
MAX_STEPS = 10 ** 9            #: t_end / h
MAX_SUBSTEPS = 1000            #: RK4 substeps per step
MAX_INTEGRATION = 10 ** 10     #: t_end / h x substeps
MAX_TOLERANCES = 16            #: entries of tolerances_deg
MAX_SATELLITES = 1000          #: satellites, written or generated
ZERO3 = (0.0, 0.0, 0.0)
ZERO33 = (ZERO3, ZERO3, ZERO3)


def check_inertia(ck: Checker, f: Field, J, what: str) -> bool:
    """J symmetric (1e-12 relative), positive definite, principal moments obey the triangle inequality."""
    J = np.asarray(J, dtype=float)
    scale = float(np.max(np.abs(J))) or 1.0
    if np.max(np.abs(J - J.T)) > 1e-12 * scale:
        ck.add(f, f"{what} is not symmetric", expected="a symmetric matrix")
        return False
    lam = np.linalg.eigvalsh(J)
    if lam[0] <= 1e-12 * scale:
        ck.add(f, f"{what} is not positive definite (smallest principal moment {lam[0]:.6g})",
               expected="a positive definite matrix")
        return False
    if lam[2] > lam[0] + lam[1] + 1e-12 * lam.sum():
        ck.add(f, f"{what}'s principal moments {np.round(lam, 6).tolist()} violate the triangle"
                  f" inequality ({lam[2]:.6g} > {lam[0]:.6g} + {lam[1]:.6g})",
               expected="each principal moment <= the sum of the other two")
        return False
    return True


def _controller(ck: Checker, layers, root: Field) -> dict | None:
    def get(key):
        return lookup(layers, key)

    def need(key):
        f = get(key)
        if f is None:
            ctrl = root.child("controller")
            ck.add(ctrl or root, "missing required key", path=f"controller.{key}")
        return f

    out = {}
    f = get("manifold")
    out["manifold"] = "fsm" if f is None else ck.string(f)
    if out["manifold"] is not None and out["manifold"] not in MANIFOLDS:
        ck.add(f, f"unknown manifold {out['manifold']!r}", expected=" | ".join(MANIFOLDS))
        out["manifold"] = None
    out["a"] = ck.number(need("a"), gt=0)
    out["b"] = ck.number(need("b"), gt=0)
    out["alpha"] = ck.number(need("alpha"), gt=0.5, lt=1, expected="a number in (0.5, 1)")
    f = get("eps")
    out["eps"] = 1e-4 if f is None else ck.number(f, gt=0)
    f = get("d0")
    if f is None or f.value == "auto":
        out["d0"] = "auto"
    else:
        out["d0"] = ck.number(f, ge=0, expected="auto or a number >= 0")
    f = get("u_max")
    unlimited = f is None or f.value is None
    out["u_max"] = None if unlimited else ck.number(f, gt=0, expected="null (no limit) or a number > 0")
    f = get("boundary_layer")
    out["boundary_layer"] = 0.0 if f is None else ck.number(f, ge=0)
    ok = all(out[k] is not None for k in ("manifold", "a", "b", "alpha", "eps", "d0", "boundary_layer"))
    return out if ok and (unlimited or out["u_max"] is not None) else None


def _satellite(ck: Checker, item: Field, defaults: Field | None, root: Field, names: dict):
    if not ck.mapping(item, SAT_KEYS, required=("name",), what="a satellite mapping"):
        return None, None
    layers = [item, defaults]
    name = ck.string(item.child("name"), pattern=SATELLITE_NAME,
                     expected="a name: a letter, then letters, digits, _ or - (at most 64)")
    if name is not None:
        if name in names:
            ck.add(item.child("name"), f"duplicate satellite name {name!r} (first at line {names[name].line})")
        else:
            names[name] = item.child("name").pos
    f_J0 = ck.required(lookup(layers, "J0"), item, f"{item.path}.J0")
    J0 = ck.matrix3(f_J0)
    f_dJ = lookup(layers, "dJ")
    dJ = None
    if f_dJ is None or f_dJ.value is None:
        dJ = ZERO33
    elif isinstance(f_dJ.value, dict):
        if ck.mapping(f_dJ, ("scale",), required=("scale",)):
            s = ck.number(f_dJ.child("scale"))
            if s is not None and J0 is not None:
                dJ = tuple(tuple(s * x for x in row) for row in J0)
    elif f_dJ.value is not BAD:
        dJ = ck.matrix3(f_dJ)
    if J0 is not None and not check_inertia(ck, f_J0, J0, "J0"):
        J0 = None
    if J0 is not None and dJ is not None:
        if not check_inertia(ck, f_dJ or f_J0, np.asarray(J0) + np.asarray(dJ), "J = J0 + dJ"):
            dJ = None
    sigma0 = ck.vector(ck.required(lookup(layers, "sigma0"), item, f"{item.path}.sigma0"))
    omega0 = ck.vector(ck.required(lookup(layers, "omega0"), item, f"{item.path}.omega0"))
    f = lookup(layers, "disturbance")
    dist = ZERO3 if f is None else ck.vector(f)
    f = lookup(layers, "disturbance_scale")
    scale = 1.0 if f is None else ck.number(f)
    if item.child("controller") is not None:
        ck.mapping(item.child("controller"), CTRL_KEYS)
    ctrl = _controller(ck, [item.child("controller"), defaults and defaults.child("controller"),
                            root.child("controller")], root)
    own = fmu_entries.satellite_entries(ck, item)
    parts = (name, J0, dJ, sigma0, omega0, dist, scale, ctrl)
    if any(p is None for p in parts):
        return name, None
    return name, dict(name=name, J0=J0, dJ=dJ, sigma0=sigma0, omega0=omega0,
                disturbance=tuple(scale * d for d in dist), controller=ctrl, field=item, fmus=own)


def _reference(ck: Checker, root: Field) -> Reference | None:
    f = root.child("reference")  # missing: reported by the top-level check
    if f is None or not ck.mapping(f, ("sigma0", "omega"), required=("sigma0", "omega")):
        return None
    sigma0 = ck.vector(f.child("sigma0"))
    om = f.child("omega")
    if om is None or not ck.mapping(om, ("amplitude", "period", "phase"), required=("amplitude", "period")):
        return None
    amp = ck.vector(om.child("amplitude"))
    period = ck.vector(om.child("period"), gt=0)
    phase = ZERO3 if om.child("phase") is None else ck.vector(om.child("phase"))
    if None in (sigma0, amp, period, phase):
        return None
    return Reference(sigma0=sigma0, amplitude=amp, period=period, phase=phase)


def _simulation(ck: Checker, root: Field) -> Simulation | None:
    f = root.child("simulation")
    if f is None or not ck.mapping(f, SIM_KEYS, required=("t_end", "h")):
        return None
    t_end = ck.number(f.child("t_end"), gt=0)
    h = ck.number(f.child("h"), gt=0)
    opt = {k: f.child(k) for k in ("substeps", "log_every", "seed", "tolerances_deg")}
    substeps = 1 if opt["substeps"] is None else ck.integer(opt["substeps"], ge=1)
    if substeps is not None and substeps > MAX_SUBSTEPS:
        ck.add(opt["substeps"], f"{substeps} substeps is too many", expected=f"at most {MAX_SUBSTEPS}")
        substeps = None
    log_every = 1 if opt["log_every"] is None else ck.integer(opt["log_every"], ge=1)
    seed = 0 if opt["seed"] is None else ck.integer(opt["seed"], ge=0)
    tol = (1.0, 0.1, 0.01)
    if (g := opt["tolerances_deg"]) is not None:
        if isinstance(g.value, list) and len(g.value) > MAX_TOLERANCES:
            ck.add(g, f"{len(g.value)} tolerances is too many", expected=f"at most {MAX_TOLERANCES}")
            tol = None
        elif isinstance(g.value, list) and g.value:
            tol = ck.vector(g, n=len(g.value), gt=0)
        elif g.value is not BAD:
            ck.add(g, "got an empty list" if isinstance(g.value, list) else "not a list",
                   expected="a non-empty list of numbers > 0")
            tol = None
    if t_end is not None and h is not None:
        ratio = t_end / h
        if not np.isfinite(ratio) or ratio > MAX_STEPS:
            ck.add(f.child("h"), f"t_end/h = {ratio:g} steps is too many", expected=f"at most {MAX_STEPS}")
            h = None
        elif abs(ratio - round(ratio)) >= 1e-9 or round(ratio) < 1:
            ck.add(f.child("h"), f"h = {h:g} does not divide t_end = {t_end:g} (t_end/h = {ratio:.12g})",
                   expected="h dividing t_end")
            h = None
        elif substeps is not None and round(ratio) * substeps > MAX_INTEGRATION:
            ck.add(opt["substeps"] or f.child("h"), f"{round(ratio)} steps x {substeps} substeps is too"
                   " many integration steps", expected=f"at most {MAX_INTEGRATION}")
            h = None
    if None in (t_end, h, substeps, log_every, seed, tol):
        return None
    return Simulation(t_end=t_end, h=h, substeps=substeps, log_every=log_every, seed=seed,
                      tolerances_deg=tuple(tol))


def _resolve_d0(ck: Checker, sat: dict, ref: Reference) -> float | None:
    """``d0: auto``: the default of docs/model.md ("Switching gain d0"), from swarm_fmu.core.control."""
    path = f"{sat['field'].path}.controller.d0"
    try:
        from swarm_fmu.core.control import default_d0
    except Exception as exc:  # noqa: BLE001 - the core package may be missing or broken
        ck.add(sat["field"], "d0: auto needs swarm_fmu.core.control.default_d0, which is not"
                             f" available ({type(exc).__name__}: {exc})", path=path)
        return None
    try:
        with np.errstate(all="ignore"):  # extreme (but valid) inertias: judged by the result below
            d0 = float(default_d0(np.asarray(sat["J0"]), np.asarray(sat["dJ"]),
                                  np.asarray(sat["disturbance"]), ref.omega_d_max, ref.omega_dot_d_max))
    except Exception as exc:  # noqa: BLE001
        ck.add(sat["field"], f"d0: auto failed: {type(exc).__name__}: {exc}", path=path)
        return None
    if not np.isfinite(d0) or d0 < 0:
        ck.add(sat["field"], f"d0: auto gave {d0}; give d0 explicitly", path=path)
        return None
    return d0


def build_scenario(doc, root_field: Field, *, source_path, source_text, overrides=(),
                   effective_text="") -> Scenario:
    """Validate ``doc`` (the merged document) and build the :class:`Scenario`.

    Raises :class:`ScenarioError` with every problem found.
    """
    ck = Checker()
    root = root_field
    if not isinstance(doc, PosDict):
        ck.add(root, "the scenario must be a mapping (key: value lines)", expected="a YAML mapping")
        raise ScenarioError(ck.problems)
    ck.mapping(root, TOP_KEYS, required=("name", "satellites", "reference", "simulation"))
    name = ck.string(root.child("name"), pattern=SCENARIO_NAME,
                     expected="letters, digits, '.', '_' or '-' (at most 100), starting with a letter or digit")
    f = root.child("description")
    description = "" if f is None or f.value is None else ck.string(f)
    defaults = root.child("satellite_defaults")
    if defaults is not None and ck.mapping(defaults, [k for k in SAT_KEYS if k not in ("name", "fmus")]):
        if defaults.child("controller") is not None:
            ck.mapping(defaults.child("controller"), CTRL_KEYS)
    if defaults is not None and not isinstance(defaults.value, dict):
        defaults = None
    if root.child("controller") is not None:
        ck.mapping(root.child("controller"), CTRL_KEYS)
    sats_f = root.child("satellites")
    if sats_f is not None and isinstance(sats_f.value, PosDict):   # satellites: {generate: ...}
        sats_f = generate_satellites(ck, sats_f, SAT_KEYS)
    sats: list = []
    names: dict = {}
    if sats_f is not None and sats_f.value is not BAD:
        if not isinstance(sats_f.value, list) or not sats_f.value:
            ck.add(sats_f, "no satellites" if isinstance(sats_f.value, list) else "not a list",
                   expected="a non-empty list of satellites")
        elif len(sats_f.value) > MAX_SATELLITES:
            ck.add(sats_f, f"{len(sats_f.value)} satellites is too many", expected=f"at most {MAX_SATELLITES}")
        else:
            def label(k, x):
                n = x.get("name") if isinstance(x, dict) else None
                return n if isinstance(n, str) and SATELLITE_NAME.fullmatch(n) else k
            sats = [_satellite(ck, it, defaults, root, names) for it in sats_f.items(label)]
    # None: the list itself is unusable, so link ends cannot be checked against it
    sat_names = [name for name, _ in sats] if sats else None
    sats = [data for _, data in sats]
    ref = _reference(ck, root)
    sim = _simulation(ck, root)
    network = build_network(ck, root, sat_names, sim)
    f = root.child("output")
    out_path, pairs = None, None
    if f is not None and ck.mapping(f, ("path", "pairs")):
        if (g := f.child("path")) is not None and g.value is not None:
            out_path = ck.string(g, expected="a file path, or null for out/<name>.mcap")
        if (g := f.child("pairs")) is not None and g.value is not None:
            pairs = ck.string(g, expected=" | ".join(PAIRS_MODES))
            if pairs is not None and pairs not in PAIRS_MODES:
                ck.add(g, f"unknown output.pairs {pairs!r}", expected=" | ".join(PAIRS_MODES))
                pairs = None
    if pairs is None:       # the default: every pair for small swarms, the linked ones above
        pairs = "all" if len(sats or ()) <= PAIRS_ALL_MAX_SATS else "links"
    faults = build_faults(ck, root, sat_names, sim)
    sweep = build_sweep(ck, root)
    own_fmus = fmu_entries.top_entries(ck, root)
    components = fmu_entries.components(ck, root)
    satellites = []
    for s in sats:
        if s is None or ref is None:
            continue
        c = dict(s["controller"])
        if c["d0"] == "auto":
            c["d0"] = _resolve_d0(ck, s, ref)
        if c["d0"] is not None:
            satellites.append(Satellite(name=s["name"], J0=s["J0"], dJ=s["dJ"], sigma0=s["sigma0"],
                                        omega0=s["omega0"], disturbance=s["disturbance"],
                                        controller=Controller(**c), fmus=s["fmus"]))
    if ck.problems or None in (name, description, network, sim, ref) or len(satellites) != len(sats):
        raise ScenarioError(ck.problems)  # empty: only values already reported while parsing
    return Scenario(name=name, description=description, satellites=tuple(satellites), reference=ref,
                    network=network, simulation=sim, output=Output(path=out_path, pairs=pairs),
                    source_path=source_path, source_text=source_text,
                    warnings=tuple(str(w) for w in ck.warnings), overrides=tuple(overrides),
                    effective_text=effective_text, faults=faults, sweep=sweep, fmus=own_fmus,
                    components=components)

