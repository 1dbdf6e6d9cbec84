"""Seeded random draws shared by the `sweep` section and `satellites: {generate: ...}`.

A *draw* is written ``{uniform: [lo, hi]}``, ``{uniform: {low: L, high: H}}``,
``{normal: [mean, std]}`` or ``{normal: {mean: M, std: S}}``; L/H/M/S are numbers,
vectors or 3x3 matrices (a number broadcasts against a vector). Parsing goes through a
:class:`~.fields.Checker` (located problems); sampling takes a numpy Generator.

Also here: uniform random attitudes (Haar measure on SO(3), returned as the short MRP) and
the inertia dispersions, which only return matrices that are symmetric, positive definite
and physical (triangle inequality on the principal moments).
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from .fields import Checker, Field, describe
from .positioned import BAD, PosDict

DRAW_KEYS = ("uniform", "normal")
_ARGS = {"uniform": ("low", "high"), "normal": ("mean", "std")}
MAX_REJECTIONS = 1000   #: inertia draws tried before giving up


@dataclass(frozen=True)
class Draw:
    """A uniform or normal distribution of a number, vector or matrix."""

    kind: str                     #: "uniform" | "normal"
    a: tuple                      #: low / mean (nested tuples, or a float)
    b: tuple                      #: high / std

    def sample(self, rng: np.random.Generator):
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        a, b = np.broadcast_arrays(a, b)
        x = np.asarray(rng.uniform(a, b) if self.kind == "uniform" else rng.normal(a, b))
        return float(x) if x.ndim == 0 else x


def is_draw(value) -> bool:
    return isinstance(value, dict) and len(value) == 1 and next(iter(value)) in DRAW_KEYS


def _array(ck: Checker, f: Field):
    """A number, a list of numbers or a list of rows of numbers, as nested tuples / float."""
    v = f.value
    if isinstance(v, list) and v and isinstance(v[0], list):
        m = ck.matrix3(f) if len(v) == 3 else None
        if len(v) != 3:
            ck.add(f, f"got {describe(v)}", expected="a number, a list of 3 numbers or a 3x3 matrix")
        return m
    if isinstance(v, list):
        return ck.vector(f, n=len(v)) if v else ck.vector(f)
    return ck.number(f)


def parse_draw(ck: Checker, f: Field) -> Draw | None:
    """Read a draw mapping (the caller checked :func:`is_draw`)."""
    kind = next(iter(f.value))
    g = f.child(kind)
    names = _ARGS[kind]
    if isinstance(g.value, list):
        if len(g.value) != 2 or any(isinstance(x, (list, dict)) for x in g.value):
            ck.add(g, f"got {describe(g.value)}", expected=f"[{names[0]}, {names[1]}] (numbers), or "
                                                           f"{{{names[0]}: .., {names[1]}: ..}} for vectors")
            return None
        a, b = (ck.number(x) for x in g.items())
    elif isinstance(g.value, PosDict):
        if not ck.mapping(g, names, required=names):
            return None
        if g.child(names[0]) is None or g.child(names[1]) is None:
            return None
        a, b = _array(ck, g.child(names[0])), _array(ck, g.child(names[1]))
    else:
        if g.value is not BAD:
            ck.add(g, f"got {describe(g.value)}", expected=f"[{names[0]}, {names[1]}] or a mapping")
        return None
    if a is None or b is None:
        return None
    try:
        aa, bb = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    except ValueError:
        ck.add(g, f"{names[0]} and {names[1]} have different shapes", expected="matching shapes")
        return None
    if kind == "uniform" and np.any(aa > bb):
        ck.add(g, "low > high", expected="low <= high")
        return None
    if kind == "normal" and np.any(bb < 0):
        ck.add(g, "std < 0", expected="std >= 0")
        return None
    return Draw(kind, a, b)


def parse_factor(ck: Checker, f: Field | None, what: str) -> Draw | None:
    """A scalar factor: ``[lo, hi]`` (uniform) or a scalar draw mapping."""
    if f is None or f.value is BAD:
        return None
    if isinstance(f.value, list):
        f = Field(PosDict(f.pos, {"uniform": f.value}, key_pos={"uniform": f.pos}), f.pos, f.path)
    if not is_draw(f.value):
        ck.add(f, f"got {describe(f.value)}", expected=f"{what}: [lo, hi] or {{uniform: ..}} / {{normal: ..}}")
        return None
    d = parse_draw(ck, f)
    if d is not None and np.ndim(d.a) != 0:
        ck.add(f, "a factor is one number", expected="[lo, hi] or [mean, std] with numbers")
        return None
    return d


def stream(seed: int, *key) -> np.random.Generator:
    """An independent generator for (seed, key...): SeedSequence(seed, spawn_key=key).

    ``stream(s, k)`` is the k-th child of ``SeedSequence(s).spawn(...)``; strings in the key
    are hashed (crc32) so that a stream is named by what it draws."""
    parts = tuple(zlib.crc32(k.encode()) if isinstance(k, str) else int(k) for k in key)
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=parts))


# ---- attitudes and inertias ------------------------------------------------------------------

def random_mrp(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random attitude (Haar measure on SO(3)) as the short MRP (|sigma| <= 1)."""
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    return q[1:] / (1.0 + q[0])


def inertia_ok(J) -> bool:
    """Exactly symmetric, positive definite, principal moments obeying the triangle inequality."""
    J = np.asarray(J, dtype=float)
    if not np.all(np.isfinite(J)) or not np.array_equal(J, J.T):
        return False
    lam = np.linalg.eigvalsh(J)
    return bool(lam[0] > 1e-9 * max(lam[2], 1e-300) and lam[2] <= lam[0] + lam[1])


def _symmetric(J) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    return (J + J.T) / 2.0          # exactly symmetric: a + b == b + a


def rotation(axis, angle) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def scale_dJ(J0, dJ, factor: Draw, rng) -> tuple[np.ndarray, dict]:
    """J = J0 + f dJ with f drawn (redrawn until J is physical); returns (J, {"dJ_scale": f})."""
    J0, dJ = np.asarray(J0, dtype=float), np.asarray(dJ, dtype=float)
    for _ in range(MAX_REJECTIONS):
        f = factor.sample(rng)
        J = _symmetric(J0 + f * dJ)
        if inertia_ok(J):
            return J, {"dJ_scale": f}
    raise ValueError(f"no physical inertia J0 + f dJ in {MAX_REJECTIONS} draws of f")


def scale_moments(J, factor: Draw, rotate_deg: float, rng) -> tuple[np.ndarray, dict]:
    """Principal moments of J times independent factors, principal axes turned by a random
    rotation (uniform axis, angle uniform in [0, rotate_deg]); redrawn until physical."""
    lam, Q = np.linalg.eigh(np.asarray(J, dtype=float))
    for _ in range(MAX_REJECTIONS):
        f = np.array([factor.sample(rng) for _ in range(3)])
        angle = rng.uniform(0.0, np.radians(rotate_deg)) if rotate_deg > 0 else 0.0
        axis = rng.standard_normal(3)
        R = rotation(axis, angle) @ Q if angle else Q
        Jn = _symmetric(R @ np.diag(lam * f) @ R.T)
        if inertia_ok(Jn):
            return Jn, {"moment_scale[1]": f[0], "moment_scale[2]": f[1], "moment_scale[3]": f[2],
                        "rotate_deg": float(np.degrees(angle))}
    raise ValueError(f"no physical inertia from scaled principal moments in {MAX_REJECTIONS} draws")
