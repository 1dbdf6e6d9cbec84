"""The ``network`` section: definitions, links (explicit or generated), and the
checks of the link expressions on the simulation's time grid.

Errors: unknown or self links, duplicates, refused expressions, non-finite
values, a delay negative everywhere (a warning if longer than t_end everywhere), k_i <= 0,
k_j < 0, k_s < 0, or k_s != 0 where k_j = 0. Warnings: a delay negative
somewhere (the network clamps it at 0), dT/dt >= 1 anywhere, and the worst
violation of Theorem 1's gain condition (1 - dT/dt) k_i^2 >= k_j^2.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .expressions import ExpressionError, compile_definitions, compile_expression
from .fields import Checker, Field, describe, implicit_hint, lookup
from .generate import random_pairs
from .model import Link, Network, Simulation
from .positioned import BAD, Implicit

NET_KEYS = ("definitions", "link_defaults", "links", "topology")
EXPR_KEYS = ("delay", "k_i", "k_j", "k_s")
LINK_KEYS = ("from", "to", *EXPR_KEYS)
TOPOLOGIES = ("ring", "star", "complete", "random")
RANDOM_KEYS = ("p", "degree", "seed")
BUILTIN_DEFAULTS = {"delay": "0", "k_s": "0"}
MAX_LINKS = 10_000
MAX_GRID = 200_001  #: grid checks sample at most this many points (bounds the loader's memory, ~40 MB)
MAX_CHECK_VALUES = 2 * 10 ** 7   #: links x sampled points, so that the checks take seconds
MIN_GRID = 10_001     #: ... but never fewer points than this


class _DependentError(ExpressionError):
    """An expression uses a definition that already has a reported error."""


@dataclass
class _Pending:
    sender: int
    receiver: int
    where: Field            # the link item, or `network.topology` for generated links
    generated: bool
    exprs: dict             # key -> (Expression, Field the source came from)


def _source(ck: Checker, f: Field) -> str | None:
    v = f.value
    if v is BAD:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float, str)) or isinstance(v, Implicit):
        ck.add(f, f"got {describe(v)}", expected=implicit_hint(v) or "a number or an expression")
        return None
    return v if isinstance(v, str) else str(v) if isinstance(v, int) else repr(float(v))


def _definitions(ck: Checker, net: Field):
    f = net.child("definitions")
    sources = {}
    allowed = list(f.value) if f is not None and isinstance(f.value, dict) else []
    if f is not None and f.value is not None and ck.mapping(f, allowed, what="a mapping name: expression"):
        for name in f.value:
            src = _source(ck, f.child(name))
            if src is not None:
                sources[name] = src
    compiled, errors = compile_definitions(sources)
    for name, exc in errors.items():
        ck.add(f.child(name), str(exc))
    return sources, compiled, errors


def _pairs(ck: Checker, net: Field, names: list) -> list[tuple[int, int, Field]]:
    links_f, topo_f = net.child("links"), net.child("topology")
    has_links = links_f is not None and links_f.value is not None
    if topo_f is not None and topo_f.value is not None:
        if has_links:
            ck.add(topo_f, "give either `links` or `topology`, not both")
            return []
        if not ck.mapping(topo_f, ("kind", *RANDOM_KEYS), required=("kind",)) or topo_f.child("kind") is None:
            return []
        kind = ck.string(topo_f.child("kind"))
        if kind is not None and kind not in TOPOLOGIES:
            ck.add(topo_f.child("kind"), f"unknown topology {kind!r}", expected=" | ".join(TOPOLOGIES))
        for key in RANDOM_KEYS if kind != "random" else ():
            if topo_f.child(key) is not None:
                ck.add(topo_f.child(key), f"`{key}` is only for kind: random")
        n = len(names or ())
        most = {"ring": n, "star": 2 * max(n - 1, 0), "complete": n * (n - 1)}.get(kind, 0)
        if most > MAX_LINKS:     # computed, not built
            ck.add(topo_f, f"a {kind} of {n} satellites has {most} links, too many",
                   expected=f"at most {MAX_LINKS} links")
            return []
        if kind == "ring":
            pairs = [(k, (k + 1) % n) for k in range(n)] if n > 1 else []
            pairs = list(dict.fromkeys(pairs))  # n = 2: both directions, once each
        elif kind == "star":
            pairs = [p for k in range(1, n) for p in ((0, k), (k, 0))]
        elif kind == "complete":
            pairs = [(j, i) for i in range(n) for j in range(n) if i != j]
        elif kind == "random" and names is not None:
            pairs = random_pairs(ck, topo_f, n) or []   # warns if not strongly connected
        else:
            return []
        return [(j, i, topo_f) for j, i in pairs]
    if not has_links:
        return []
    if links_f.value is BAD:
        return []
    if not isinstance(links_f.value, list):
        ck.add(links_f, f"got {describe(links_f.value)}", expected="a list of links")
        return []
    if names is None:
        return []
    index = {n: k for k, n in enumerate(names) if n is not None}
    out, seen = [], {}
    for item in links_f.items():
        if not ck.mapping(item, LINK_KEYS, required=("from", "to"), what="a link mapping {from, to, ...}"):
            continue
        ends = []
        for key in ("from", "to"):
            f = item.child(key)
            name = ck.string(f) if f is not None else None
            if name is not None and name not in index:
                if None not in names:  # an invalid satellite may be the one meant
                    ck.add(f, f"unknown satellite {name!r}", expected="one of " + ", ".join(index))
                name = None
            ends.append(None if name is None else index[name])
        j, i = ends
        if j is None or i is None:
            continue
        if j == i:
            ck.add(item, f"a satellite cannot link to itself ({names[i]} -> {names[i]})")
        elif (j, i) in seen:
            ck.add(item, f"duplicate link {names[j]} -> {names[i]} (first at line {seen[(j, i)].line})")
        else:
            seen[(j, i)] = item.pos
            out.append((j, i, item))
    return out


def build_network(ck: Checker, root: Field, names: list | None, sim: Simulation | None) -> Network | None:
    """Read ``network``; ``names`` are the satellite names (None where invalid; None if no list)."""
    net = root.child("network")
    if net is None or net.value is None:
        return Network(links=(), definitions=MappingProxyType({}))
    if not ck.mapping(net, NET_KEYS):
        return None
    sources, compiled, def_errors = _definitions(ck, net)
    defaults = net.child("link_defaults")
    ck.mapping(defaults, EXPR_KEYS)
    if defaults is not None and not isinstance(defaults.value, dict):
        defaults = None
    pairs = _pairs(ck, net, names)
    if len(pairs) > MAX_LINKS:
        ck.add(net, f"{len(pairs)} links is too many", expected=f"at most {MAX_LINKS}")
        return None

    def resolve(name):
        if name in def_errors:  # reported at the definition; not again at every use
            raise _DependentError(f"uses definition {name!r}, which has an error")
        return None

    cache: dict = {}
    pending, ok = [], True
    generated = net.child("topology") is not None and net.child("topology").value is not None
    for j, i, where in pairs:
        p = _Pending(j, i, where, generated, {})
        for key in EXPR_KEYS:
            f = lookup([None if generated else where, defaults], key)
            if f is None and key not in BUILTIN_DEFAULTS:
                if generated:
                    ck.add(where, "missing required key (generated links take it from link_defaults)",
                           path=f"network.link_defaults.{key}")
                else:
                    ck.add(where, "missing required key", path=f"{where.path}.{key}")
                ok = False
                continue
            src = BUILTIN_DEFAULTS[key] if f is None else _source(ck, f)
            if src is None:
                ok = False
                continue
            ck_key = (src, key == "k_s")
            try:
                if ck_key not in cache:
                    cache[ck_key] = compile_expression(src, definitions=compiled,
                                                       local_names=("i", "j", "k_j"), _resolve=resolve)
                e = cache[ck_key]
            except ExpressionError as exc:
                if not isinstance(exc, _DependentError):
                    ck.add(f, str(exc))
                ok = False
                continue
            if "k_j" in e.names and key != "k_s":
                ck.add(f, f"`k_j` can only be used in k_s (in {src!r})")
                ok = False
                continue
            p.exprs[key] = (e, f or where)
        pending.append(p)
    if not ok:
        return None
    links = tuple(Link(sender=p.sender, receiver=p.receiver, sender_name=names[p.sender],
                       receiver_name=names[p.receiver], **{k: v[0] for k, v in p.exprs.items()})
                  for p in pending)
    if sim is not None and names is not None and None not in names:
        check_on_grid(ck, pending, names, sim)
    return Network(links=links, definitions=MappingProxyType(dict(sources)))


class _Findings:
    """Collects grid findings, merging the same finding about one shared field
    (e.g. a ``link_defaults`` entry used by every link) into one report."""

    def __init__(self):
        self.items: dict = {}

    def add(self, tag: str, f: Field, message: str, expected: str | None = None, warn: bool = False):
        key = (tag, f.pos, f.path)
        if key in self.items:
            self.items[key][3] += 1
        else:
            self.items[key] = [f, message, expected, 1, warn]

    def flush(self, ck: Checker) -> None:
        for f, message, expected, count, warn in self.items.values():
            if count > 1:
                message += f" (and on {count - 1} more link{'s' if count > 2 else ''})"
            if warn:
                ck.warn(f, message)
            else:
                ck.add(f, message, expected=expected)


_VALUE_RULES = (("k_i", lambda v: ~(v["k_i"] > 0), "k_i > 0 everywhere"),
                ("k_j", lambda v: ~(v["k_j"] >= 0), "k_j >= 0 everywhere"),
                ("k_s", lambda v: ~(v["k_s"] >= 0), "k_s >= 0 everywhere"),
                ("k_s", lambda v: (v["k_j"] == 0) & (v["k_s"] != 0), "k_s = 0 wherever k_j = 0"))


def _check_link(out: _Findings, p: _Pending, label: str, t: np.ndarray, t_end: float):
    """Evaluate one link and apply the rules; returns (rate, values) or None if it failed."""
    env = {"i": float(p.receiver + 1), "j": float(p.sender + 1)}
    vals = {}
    for key in EXPR_KEYS:
        e, f = p.exprs[key]
        try:
            vals[key] = e.evaluate(t, **env, **({"k_j": vals["k_j"]} if key == "k_s" else {}))
        except (ExpressionError, KeyError) as exc:
            out.add("eval", f, f"link {label}: {exc}")
    if len(vals) < 4:
        return None
    d, df = vals["delay"], p.exprs["delay"][1]
    if (d < 0).all():
        out.add("neg", df, f"link {label}: delay is negative everywhere (max {d.max():g} s)",
                "a delay >= 0 somewhere")
    elif (d > t_end).all():
        # not an error: a short trial run of a long scenario is legitimate
        out.add("long", df, f"link {label}: delay exceeds t_end = {t_end:g} everywhere"
                            f" (min {d.min():g} s): the receiver only ever sees s_j(0)", warn=True)
    elif (d < 0).any():
        k = int(np.argmin(d))
        out.add("clamp", df, f"link {label}: delay is negative on {np.mean(d < 0):.1%} of the grid"
                             f" (min {d[k]:.4g} s at t = {t[k]:g}); it will be clamped to 0", warn=True)
    failed = set()
    for key, rule, expected in _VALUE_RULES:
        # one finding per key; k_s follows k_j, so a bad k_j says it all
        bad = rule(vals)
        if key not in failed and not (key == "k_s" and "k_j" in failed) and bad.any():
            failed.add(key)
            k = int(np.argmax(bad))
            e, f = p.exprs[key]
            out.add(expected, f, f"link {label}: {key} = {vals[key][k]:g} at t = {t[k]:g} in {e.source!r}",
                    expected)
    rate = np.gradient(np.maximum(d, 0.0), t)
    if rate.max() >= 1:
        k = int(np.argmax(rate))
        out.add("rate", df, f"link {label}: dT/dt reaches {rate[k]:.4g} at t = {t[k]:g};"
                            " Theorem 1 needs dT/dt < 1", warn=True)
    return rate, vals


def check_on_grid(ck: Checker, pending: list[_Pending], names: list, sim: Simulation) -> None:
    """Evaluate every link on the simulation grid and apply the value rules."""
    n = sim.n_steps + 1
    most = max(MIN_GRID, min(MAX_GRID, MAX_CHECK_VALUES // max(len(pending), 1)))
    t = sim.times() if n <= most else np.linspace(0.0, sim.t_end, most)
    out, worst, failing = _Findings(), None, 0
    for p in pending:
        label = f"{names[p.sender]} -> {names[p.receiver]}"
        res = _check_link(out, p, label, t, sim.t_end)
        if res is None:
            continue
        rate, v = res
        ki, kj = v["k_i"], v["k_j"]
        margin = np.where(kj > 0, (1 - rate) * ki ** 2 - kj ** 2, np.inf)
        k = int(np.argmin(margin))
        if margin[k] < 0:
            failing += 1
            if worst is None or margin[k] < worst[0]:
                worst = (margin[k], p, label, t[k], ki[k], kj[k], rate[k])
    out.flush(ck)
    if worst is not None:
        _, p, label, tk, ki, kj, rate = worst
        ck.warn(p.where, f"Theorem 1 gain condition fails on {failing} link{'s' if failing > 1 else ''};"
                         f" worst: {label} at t = {tk:g}: (1 - dT/dt) k_i^2 = (1 - {rate:.6g}) * {ki:g}^2"
                         f" = {(1 - rate) * ki ** 2:.4g} < k_j^2 = {kj ** 2:.4g} (it needs some beta >= 0"
                         " with k_i > beta and 4 (1 - dT/dt)(k_i - beta) beta >= k_j^2; the best beta is"
                         " k_i/2)")
    if n > most and pending:
        ck.warn(pending[0].where, f"network checks sampled on {most} of the {n} grid points",
                path="network")
