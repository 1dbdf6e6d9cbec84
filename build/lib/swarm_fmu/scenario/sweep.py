"""The `sweep` section: a grid and/or Monte Carlo dispersions over a scenario.

Parsed into a frozen :class:`Sweep` (``Scenario.sweep``); the runs themselves are planned by
``swarm_fmu_runner.sweep.plan`` as lists of ``--set`` overrides of this very file, so every
run is an ordinary, validated scenario. Format: docs/scenario-format.md, "Sweeps".

    sweep:
      runs: 64                 # Monte Carlo runs per grid point (default 1)
      seed: 2013               # master seed; run k draws from SeedSequence(seed, spawn_key=(k, ...))
      output: out/mc           # folder for run-<k>.mcap and summary.csv (default out/<name>)
      redesign_d0: false       # false: d0 stays the grid point's nominal value under dispersions
      only: [3]                # run only these indices (re-running run 3 alone)
      grid: {controller.a: [0.6, 1.2]}          # product over --set paths; or a list of points
      disperse:
        - inertia: {dJ_scale: [0.7, 1.3]}       # or {moments: [0.9, 1.1], rotate_deg: 5}
        - disturbance: {scale: [0.5, 1.5], per: component}    # per: satellite (default) | component
        - attitude: uniform                     # sigma0 uniform on SO(3)
        - delay: {scale: [0.5, 1.5], per: swarm}              # per: swarm (default) | link
        - {set: satellites.*.omega0, uniform: {low: [-0.1, -0.1, -0.1], high: [0.1, 0.1, 0.1]}}
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .draws import Draw, parse_draw, parse_factor
from .fields import Checker, Field, describe, implicit_hint
from .positioned import BAD, Implicit, PosDict, PosList, plain

SWEEP_KEYS = ("runs", "seed", "output", "redesign_d0", "only", "grid", "disperse")
KINDS = ("set", "inertia", "disturbance", "attitude", "delay")
MODES = {"inertia": ("dJ_scale", "moments"), "disturbance": ("satellite", "component"),
         "delay": ("swarm", "link")}
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Dispersion:
    """One entry of ``disperse``."""

    kind: str                       #: set | inertia | disturbance | attitude | delay
    index: int                      #: its place in the list: names its random stream
    draw: Draw | None = None        #: set: the value drawn; inertia/disturbance/delay: the factor
    path: str = ""                  #: set: a --set path (``satellites.*.x``: every satellite)
    mode: str = ""                  #: inertia: dJ_scale | moments; disturbance: satellite | component;
                                    #: delay: swarm | link
    rotate_deg: float = 0.0         #: inertia moments: largest rotation of the principal axes
    satellites: tuple[str, ...] | None = None   #: None: every satellite


@dataclass(frozen=True)
class Sweep:
    runs: int                                   #: Monte Carlo runs per grid point
    seed: int                                   #: master seed
    grid: tuple[tuple[tuple[str, object], ...], ...]   #: points: ((path, plain value), ...);
                                                       #: a product is a ProductGrid (computed per point)
    dispersions: tuple[Dispersion, ...]
    output: str | None = None
    redesign_d0: bool = False
    only: tuple[int, ...] | None = None

    @property
    def points(self) -> int:
        return max(len(self.grid), 1)

    @property
    def total(self) -> int:
        """Number of runs: grid points x runs. Run k is grid point k // runs, replicate k % runs."""
        return self.points * self.runs

    def grid_point(self, k: int) -> tuple[tuple[str, object], ...]:
        return self.grid[k // self.runs] if self.grid else ()


def _path(ck: Checker, f: Field, path, star=False) -> str | None:
    from .model import TOP_KEYS
    if not isinstance(path, str) or not path.strip():
        ck.add(f, f"got {describe(path)}", expected="a dotted --set path, e.g. controller.a")
        return None
    segs = [s.strip() for s in path.split(".")]
    if any(not s for s in segs) or segs[0] not in TOP_KEYS or segs[0] in ("extends", "sweep"):
        ck.add(f, f"{path!r} is not a scenario path",
               expected="a dotted --set path starting with a scenario section (not extends/sweep)")
        return None
    if "*" in segs and not (star and segs[0] == "satellites" and segs[1:2] == ["*"] and segs.count("*") == 1):
        ck.add(f, f"{path!r}: `*` may only stand for every satellite (satellites.*.key)")
        return None
    return ".".join(segs)


class ProductGrid(Sequence):
    """Every combination of the axes (first slowest), as a sequence of points, never built
    as a whole: point k is computed from k (a 10^6-point grid costs its axes, not 10^6 tuples)."""

    def __init__(self, axes):
        self.axes = tuple(tuple(a) for a in axes)
        self._len = math.prod(len(a) for a in self.axes)

    def __len__(self):
        return self._len

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[j] for j in range(*k.indices(self._len)))
        if k < 0:
            k += self._len
        if not 0 <= k < self._len:
            raise IndexError("grid point out of range")
        point = []
        for axis in reversed(self.axes):
            k, r = divmod(k, len(axis))
            point.append(axis[r])
        return tuple(reversed(point))

    def __eq__(self, other):
        if not isinstance(other, Sequence) or len(other) != len(self):
            return False
        return all(a == b for a, b in zip(self, other))

    def __hash__(self):
        return hash(self._len)

    def __repr__(self):
        return f"ProductGrid({len(self)} points over {len(self.axes)} axes)"


def _value(ck: Checker, f: Field):
    """A grid value as a plain value; a YAML date or base-60/octal number is refused here,
    since as --set text it would be read as an expression."""
    bad = []

    def walk(v):
        if isinstance(v, Implicit):
            bad.append(v)
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
    walk(f.value)
    if bad:
        ck.add(f, f"got {describe(bad[0])}", expected=implicit_hint(bad[0]))
        return BAD
    return plain(f.value)


def _grid(ck: Checker, f: Field | None):
    if f is None or f.value is None:
        return ()
    if isinstance(f.value, PosDict):                 # product
        axes, failed = [], False
        for key in f.value:
            g = f.child(key)
            path = _path(ck, g, key)
            if not isinstance(g.value, list) or not g.value:
                ck.add(g, f"got {describe(g.value)}", expected="a non-empty list of values")
                path = None
            values = [_value(ck, x) for x in g.items()]
            if path is None or BAD in values:
                failed = True
            else:
                axes.append(tuple((path, v) for v in values))
        if failed:
            return None
        if not axes:
            return ()
        points = math.prod(len(a) for a in axes)     # computed, not built
        if points > MAX_RUNS:
            ck.add(f, f"the grid has {points} points, too many", expected=f"at most {MAX_RUNS} runs")
            return None
        return ProductGrid(axes)
    if isinstance(f.value, PosList) and f.value:     # explicit points
        points, failed = [], False
        for item in f.items():
            if not isinstance(item.value, PosDict) or not item.value:
                ck.add(item, f"got {describe(item.value)}", expected="a mapping path: value")
                continue
            pt = [(_path(ck, item.child(k), k), _value(ck, item.child(k))) for k in item.value]
            failed = failed or any(p is None or v is BAD for p, v in pt)
            points.append(tuple(pt))
        return None if failed else tuple(points)
    if f.value is not BAD:
        ck.add(f, f"got {describe(f.value)}",
               expected="{path: [values]} (every combination) or a list of {path: value} points")
    return ()


def _names(ck: Checker, f: Field | None):
    if f is None or f.value is None:
        return None
    if not isinstance(f.value, list) or not f.value or not all(isinstance(x, str) for x in f.value):
        ck.add(f, f"got {describe(f.value)}", expected="a list of satellite names")
        return None
    return tuple(f.value)


def _dispersion(ck: Checker, item: Field, index: int) -> Dispersion | None:
    v = item.value
    kinds = [k for k in KINDS if isinstance(v, PosDict) and k in v]
    if len(kinds) != 1:
        ck.add(item, f"got {describe(v)}" if not kinds else f"one entry, one kind (got {', '.join(kinds)})",
               expected="a mapping with one of " + ", ".join(KINDS))
        return None
    kind = kinds[0]
    g = item.child(kind)
    if kind == "set":
        draw_keys = [k for k in v if k in ("uniform", "normal")]
        ck.mapping(item, ("set", *(draw_keys or ("uniform", "normal"))), required=("set",))
        path = _path(ck, g, g.value, star=True)
        if len(draw_keys) != 1:
            ck.add(item, "a `set` dispersion needs one of `uniform`, `normal`")
            return None
        f = Field(PosDict(item.pos, {draw_keys[0]: v[draw_keys[0]]},
                          key_pos={draw_keys[0]: v.key_pos[draw_keys[0]]}), item.pos, item.path)
        draw = parse_draw(ck, f)
        return None if None in (path, draw) else Dispersion("set", index, draw, path=path)
    ck.mapping(item, (kind, "satellites"))
    sats = _names(ck, item.child("satellites"))
    if kind == "attitude":
        if g.value != "uniform":
            ck.add(g, f"got {describe(g.value)}", expected="uniform")
            return None
        return Dispersion("attitude", index, satellites=sats)
    if kind == "delay" and item.child("satellites") is not None:
        ck.add(item.child("satellites"), "delay dispersions apply to links, not satellites")
    modes = MODES[kind]
    factor_key = {"inertia": None, "disturbance": "scale", "delay": "scale"}[kind]
    if kind == "inertia":
        present = [m for m in modes if isinstance(g.value, PosDict) and m in g.value]
        if not ck.mapping(g, (*modes, "rotate_deg")) or len(present) != 1:
            if isinstance(g.value, PosDict):
                ck.add(g, "give exactly one of dJ_scale, moments", expected="{dJ_scale: [lo, hi]} or "
                                                                              "{moments: [lo, hi], rotate_deg: 5}")
            return None
        mode, factor_key = present[0], present[0]
        rot = g.child("rotate_deg")
        rotate = 0.0 if rot is None else ck.number(rot, ge=0, le=180)
        if rot is not None and mode != "moments":
            ck.add(rot, "rotate_deg goes with moments")
    else:
        if not ck.mapping(g, ("scale", "per"), required=("scale",)) or g.child("scale") is None:
            return None
        per = g.child("per")
        mode = modes[0] if per is None else ck.string(per)
        if mode is not None and mode not in modes:
            ck.add(per, f"unknown {mode!r}", expected=" | ".join(modes))
            mode = None
        rotate = 0.0
    draw = parse_factor(ck, g.child(factor_key), factor_key)
    if None in (draw, mode, rotate):
        return None
    return Dispersion(kind, index, draw, mode=mode, rotate_deg=rotate, satellites=sats)


def _only(ck: Checker, f: Field | None, total: int | None):
    if f is None or f.value is None:
        return None
    items = f.items() if isinstance(f.value, list) else [f]
    ks = [ck.integer(x, ge=0) for x in items]
    if not ks or None in ks:
        if not ks:
            ck.add(f, "empty list", expected="a run index or a list of them")
        return None
    if total is not None and max(ks) >= total:
        ck.add(f, f"run {max(ks)} does not exist (the sweep has {total} runs)", expected=f"indices < {total}")
        return None
    return tuple(dict.fromkeys(ks))


def build_sweep(ck, root: Field):
    """Parse `sweep`; None when absent (or null)."""
    f = root.child("sweep")
    if f is None or f.value is None:
        return None
    if not ck.mapping(f, SWEEP_KEYS):
        return None
    g = f.child("runs")
    runs = 1 if g is None else ck.integer(g, ge=1)
    g = f.child("seed")
    seed = 0 if g is None else ck.integer(g, ge=0)
    if seed is not None and seed >= 2 ** 63:
        ck.add(g, "seed too large", expected="an integer < 2**63")
        seed = None
    grid = _grid(ck, f.child("grid"))
    disp, g = [], f.child("disperse")
    if g is not None and g.value is not None:
        if isinstance(g.value, list):
            disp = [_dispersion(ck, item, k) for k, item in enumerate(g.items())]
        elif g.value is not BAD:
            ck.add(g, f"got {describe(g.value)}", expected="a list of dispersions")
    g = f.child("output")
    output = None if g is None or g.value is None else ck.string(g, expected="a folder path or null")
    g = f.child("redesign_d0")
    redesign = False if g is None else g.value
    if not isinstance(redesign, bool):
        ck.add(g, f"got {describe(redesign)}", expected="true or false")
        redesign = None
    total = None if runs is None or grid is None else max(len(grid), 1) * runs
    if total is not None and total > MAX_RUNS:
        ck.add(f, f"{total} runs is too many", expected=f"at most {MAX_RUNS}")
        total = None
    only = _only(ck, f.child("only"), total)
    if None in (runs, seed, redesign, total, grid) or None in disp:
        return None
    if not grid and not disp and runs == 1 and only is None:
        ck.warn(f, "the sweep has one run and nothing to vary")
    return Sweep(runs=runs, seed=seed, grid=grid, dispersions=tuple(disp), output=output,
                 redesign_d0=redesign, only=only)
