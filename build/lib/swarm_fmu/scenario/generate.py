"""Generated swarms: ``satellites: {generate: {...}}`` and the ``random`` network topology.

``satellites`` may be a mapping instead of a list::

    satellites:
      generate:
        count: 64                 # 1..MAX_COUNT satellites
        name: "sat{i}"            # str.format with i = 1-based index (e.g. "s{i:03d}"); default sat{i}
        seed: 0                   # seed of every drawn value (default 0)
        J0: {cycle: [M1, M2]}     # any satellite key: a fixed value, or a value spec (below)
        omega0: {uniform: {low: [-0.1, -0.1, -0.1], high: [0.1, 0.1, 0.1]}}
        sigma0: {attitude: uniform}
      sat7: {omega0: [0, 0, 0]}   # optional per-satellite entries, merged over the generated ones

A value spec is a mapping with the single key ``cycle`` (satellite i takes item
(i-1) mod len), ``uniform`` / ``normal`` (a draw, see :mod:`.draws`) or ``attitude: uniform``
(uniform on SO(3), as the short MRP). Specs may appear at any depth (``dJ: {scale: {uniform:
[0.2, 0.4]}}``, ``controller: {a: {cycle: [0.6, 1.2]}}``). Each (satellite, key path) draws
from its own stream, so adding a key never changes the others' values.

The expansion yields an ordinary satellite list (positions point at the spec that produced
each value), which then goes through the usual satellite checks.
"""
from __future__ import annotations

import re
import string

import numpy as np

from .draws import parse_draw, random_mrp, stream
from .errors import show
from .fields import Checker, Field, describe, suggest
from .merge import deep_merge
from .positioned import BAD, PosDict, PosList

MAX_COUNT = 1000
MAX_LINKS = 10_000       #: as network_check.MAX_LINKS
MAX_NAME = 64            #: longest satellite name (validate.SATELLITE_NAME)
MAX_GENERATED_NODES = 200_000   #: count x template size, checked before any satellite is made
#: a name field: {i} or {i:SPEC}, SPEC = [[fill]align][0][width][d] (width <= MAX_NAME)
_SPEC = re.compile(r"(?:[A-Za-z0-9_-]?[<>^])?0?(?P<width>[0-9]{1,2})?d?")
GEN_KEYS = ("count", "name", "seed")
SPEC_KEYS = ("cycle", "uniform", "normal", "attitude")


def _is_spec(v) -> bool:
    return isinstance(v, dict) and len(v) == 1 and next(iter(v)) in SPEC_KEYS


def _located(value, pos):
    """A plain value (numpy arrays allowed) as PosDict/PosList/float located at pos."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, dict):
        return PosDict(pos, {k: _located(v, pos) for k, v in value.items()}, key_pos={k: pos for k in value})
    if isinstance(value, list):
        return PosList(pos, [_located(v, pos) for v in value], [pos] * len(value))
    return float(value) if isinstance(value, (np.floating, np.integer)) else value


class _Template:
    """A satellite template: fixed values and value specs, checked once, instantiated per satellite."""

    def __init__(self, ck: Checker, f: Field, seed: int):
        self.ck, self.seed, self.ok = ck, seed, True
        self.root = self._compile(f)

    def _compile(self, f: Field):
        v = f.value
        if _is_spec(v):
            key = next(iter(v))
            g = f.child(key)
            if key == "cycle":
                if not isinstance(g.value, list) or not g.value:
                    self.ck.add(g, f"got {describe(g.value)}", expected="a non-empty list of values")
                    self.ok = False
                    return None
                return ("cycle", f, [self._compile(item) for item in g.items()])
            if key == "attitude":
                if g.value != "uniform":
                    self.ck.add(g, f"got {describe(g.value)}", expected="uniform")
                    self.ok = False
                return ("attitude", f, None)
            d = parse_draw(self.ck, f)
            self.ok = self.ok and d is not None
            return ("draw", f, d)
        if isinstance(v, PosDict):
            return ("map", f, {k: self._compile(f.child(k)) for k in v})
        if isinstance(v, PosList):
            return ("list", f, [self._compile(item) for item in f.items()])
        return ("value", f, v)

    def make(self, node, i: int):
        """The value of ``node`` for satellite i (0-based)."""
        kind, f, data = node
        if kind == "value":
            return data
        if kind == "map":
            return PosDict(f.value.pos, {k: self.make(n, i) for k, n in data.items()}, key_pos=f.value.key_pos)
        if kind == "list":
            return PosList(f.value.pos, [self.make(n, i) for n in data], f.value.item_pos)
        if kind == "cycle":
            return self.make(data[i % len(data)], i)
        rng = stream(self.seed, i, f.path)
        value = random_mrp(rng) if kind == "attitude" else data.sample(rng)
        return _located(value, f.pos)


def _size(value) -> int:
    if isinstance(value, dict):
        return 1 + sum(1 + _size(v) for v in value.values())
    if isinstance(value, list):
        return 1 + sum(_size(v) for v in value)
    return 1


def _bad_pattern(pattern: str, count: int) -> str | None:
    """Why ``pattern`` is not a documented name pattern (None if it is), judged before any
    name is formatted: fields are {i} or {i:SPEC} only (no attribute access, no
    conversions), and the longest name is computed, not built."""
    longest = 0
    try:
        parts = list(string.Formatter().parse(pattern))
    except ValueError as exc:
        return f"cannot read the pattern {show(pattern)}: {exc}"
    for literal, field, spec, conversion in parts:
        longest += len(literal)
        if field is None:
            continue
        if field != "i" or conversion is not None:
            shown = "{" + field + (f"!{conversion}" if conversion else "") + "}"
            return f"{show(shown)} is not allowed in a name pattern (only {{i}} and {{i:SPEC}})"
        m = _SPEC.fullmatch(spec or "")
        if m is None or "{" in (spec or ""):
            return f"format spec {show(spec)} is not allowed in a name pattern"
        width = int(m.group("width") or 0)
        longest += max(width, len(str(count)))
        if longest > MAX_NAME:
            break
    if longest > MAX_NAME:
        return f"the pattern {show(pattern)} makes names longer than {MAX_NAME} characters"
    return None


def generate_satellites(ck: Checker, f: Field, satellite_keys) -> Field | None:
    """Expand a ``satellites`` mapping into a located satellite list (None if unusable)."""
    extra = [k for k in f.value if k != "generate"]
    gen = f.child("generate")
    if gen is None:
        ck.add(f, "not a list, and a satellites mapping needs `generate`",
               expected="a non-empty list of satellites, or {generate: ...}")
        return None
    if not ck.mapping(gen, (*GEN_KEYS, *(k for k in satellite_keys if k != "name")), required=("count",)):
        return None
    count = ck.integer(gen.child("count"), ge=1) if gen.child("count") is not None else None
    if count is not None and count > MAX_COUNT:
        ck.add(gen.child("count"), f"{count} satellites is too many", expected=f"at most {MAX_COUNT}")
        count = None
    pattern = "sat{i}" if gen.child("name") is None else ck.string(gen.child("name"))
    seed = 0 if gen.child("seed") is None else ck.integer(gen.child("seed"), ge=0)
    if None in (count, pattern, seed):
        return None
    why = _bad_pattern(pattern, count)
    if why is not None:
        ck.add(gen.child("name"), why, expected="a pattern like sat{i} or s{i:03d}: {i} or"
               f" {{i:[[fill]align][0][width]d}}, names of at most {MAX_NAME} characters")
        return None
    names = [pattern.format(i=k + 1) for k in range(count)]
    size = sum(_size(gen.value[k]) for k in gen.value if k not in GEN_KEYS) + 2
    if count * size > MAX_GENERATED_NODES:
        ck.add(gen.child("count"), f"{count} satellites of {size} values each is too large"
               f" ({count * size} values)", expected=f"count x template size <= {MAX_GENERATED_NODES}")
        return None
    template = {k: _Template(ck, gen.child(k), seed) for k in gen.value if k not in GEN_KEYS}
    if not all(t.ok for t in template.values()):
        return None
    index = {n: k for k, n in enumerate(names)}
    overrides = {}
    for key in extra:
        g = f.child(key)
        if key not in index:
            ck.add(g, f"no generated satellite is named {show(key)}{suggest(key, names[:50])}",
                   expected=f"a generated name ({names[0]} .. {names[-1]})")
        elif g.value is not BAD and ck.mapping(g, [k for k in satellite_keys if k != "name"],
                                                what="a satellite mapping (without name)"):
            if isinstance(g.value, PosDict):
                overrides[key] = g.value
    items, item_pos = [], []
    for k, name in enumerate(names):
        item = PosDict(gen.pos, {"name": name}, key_pos={"name": gen.pos})
        for key, t in template.items():
            item[key] = t.make(t.root, k)
            item.key_pos[key] = gen.value.key_pos.get(key, gen.pos)
        if name in overrides:
            item = deep_merge(item, overrides[name])
            item.pos = overrides[name].pos
        items.append(item)
        item_pos.append(item.pos)
    return Field(PosList(f.value.pos if isinstance(f.value, PosDict) else f.pos, items, item_pos), f.pos, f.path)


# ---- random directed topology ----------------------------------------------------------------

def random_pairs(ck: Checker, topo: Field, n: int) -> list[tuple[int, int]] | None:
    """Links (sender, receiver) of ``{kind: random, p: P | degree: D, seed: S}``; warns if the
    graph is not strongly connected."""
    pairs = _random_pairs(ck, topo, n)
    if pairs and not strongly_connected(n, pairs):
        ck.warn(topo, f"the random graph ({len(pairs)} links) is not strongly connected:"
                      " some satellites never hear from some others")
    return pairs


def _random_pairs(ck: Checker, topo: Field, n: int) -> list[tuple[int, int]] | None:
    """Links (sender, receiver) of ``{kind: random, p: P | degree: D, seed: S}``.

    p: every ordered pair j -> i (j != i) is a link with probability P; degree: every receiver
    gets exactly D distinct senders, drawn uniformly. Ordered by receiver, then sender."""
    p_f, d_f, s_f = topo.child("p"), topo.child("degree"), topo.child("seed")
    if (p_f is None) == (d_f is None):
        ck.add(topo, "a random topology needs exactly one of `p` and `degree`",
               expected="{kind: random, p: 0.1} or {kind: random, degree: 3}")
        return None
    seed = 0 if s_f is None else ck.integer(s_f, ge=0)
    rng = None if seed is None else np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0x70706f,)))
    if p_f is not None:
        p = ck.number(p_f, ge=0, le=1)
        if p is None or rng is None:
            return None
        m = rng.random((n, n)) < p           # m[i, j]: link j -> i
        np.fill_diagonal(m, False)
        if int(m.sum()) > MAX_LINKS:
            ck.add(topo, f"the random graph has {int(m.sum())} links, too many", expected=f"at most {MAX_LINKS} links")
            return None
        return [(j, i) for i in range(n) for j in range(n) if i != j and m[i, j]]
    d = ck.integer(d_f, ge=1)
    if d is not None and d > n - 1:
        ck.add(d_f, f"degree {d} needs at least {d + 1} satellites (there are {n})",
               expected=f"a degree <= {max(n - 1, 0)}")
        return None
    if d is None or rng is None:
        return None
    if n * d > MAX_LINKS:
        ck.add(d_f, f"degree {d} with {n} satellites makes {n * d} links, too many",
               expected=f"at most {MAX_LINKS} links")
        return None
    out = []
    for i in range(n):
        others = np.array([j for j in range(n) if j != i])
        out += [(int(j), i) for j in np.sort(rng.choice(others, size=d, replace=False))]
    return out


def strongly_connected(n: int, pairs) -> bool:
    """True if every satellite reaches every other along the directed links."""
    if n <= 1:
        return True
    fwd, bwd = [[] for _ in range(n)], [[] for _ in range(n)]
    for j, i in pairs:
        fwd[j].append(i)
        bwd[i].append(j)

    def reach(adj):
        seen, todo = {0}, [0]
        while todo:
            for b in adj[todo.pop()]:
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return len(seen) == n
    return reach(fwd) and reach(bwd)
