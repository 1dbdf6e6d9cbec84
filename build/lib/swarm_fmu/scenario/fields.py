"""Typed readers for located YAML values, collecting problems instead of raising.

A :class:`Field` is a value with its position and dotted key path. Each reader
returns the converted value, or None after recording a problem in the
:class:`Checker` (values already marked :data:`~.positioned.BAD` are skipped
silently, they were reported when parsed).
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Iterable

from .errors import Problem, clip, show
from .expressions import ExpressionError, compile_expression
from .positioned import BAD, Implicit, Pos, PosDict, PosList


@dataclass(frozen=True)
class Field:
    """A value found at ``pos`` under the dotted ``path``."""

    value: Any
    pos: Pos
    path: str

    def child(self, key: str) -> "Field | None":
        """The entry ``key`` of this mapping, or None if absent (or not a mapping)."""
        v = self.value
        if not isinstance(v, PosDict) or key not in v:
            return None
        return Field(v[key], v.key_pos.get(key, self.pos), f"{self.path}.{key}" if self.path else key)

    def items(self, label=None) -> list["Field"]:
        """The items of this list; ``label(k, item)`` names each in the path (default: k)."""
        v = self.value
        if not isinstance(v, PosList):
            return []
        return [Field(x, p, f"{self.path}.{label(k, x) if label else k}")
                for k, (x, p) in enumerate(zip(v, v.item_pos))]


def lookup(layers: Iterable["Field | None"], key: str) -> "Field | None":
    """``key`` from the first mapping in ``layers`` that has it (present-but-null counts)."""
    for layer in layers:
        if layer is not None and (f := layer.child(key)) is not None:
            return f
    return None


def describe(value) -> str:
    """A short description of a YAML value's type, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"number {clip(str(value), 40)}" if value.bit_length() < 4000 else \
            f"number of {value.bit_length()} bits"
    if isinstance(value, float):
        return f"number {value!r}"
    if isinstance(value, Implicit):
        return f"{value.kind} {show(value, 40)}"
    if isinstance(value, str):
        return f"string {show(value, 40)}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return type(value).__name__


def implicit_hint(value) -> str | None:
    """What to write instead of a YAML 1.1 date, timestamp, base-60 or octal number."""
    if not isinstance(value, Implicit):
        return None
    if "date" in value.kind or "timestamp" in value.kind:
        return "a number or an expression (a date or time is not a number)"
    return (f"a number written in decimal (YAML 1.1 would read {value!s} in base"
            f" {'60' if 'base-60' in value.kind else '8'}; quote it for an expression)")


def suggest(word: str, candidates) -> str:
    """`` (did you mean 'x'?)`` for the closest candidate (by similarity or prefix), else ``""``."""
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    if not close and len(word) >= 2:
        close = [c for c in candidates if c.startswith(word) or word.startswith(c) and len(c) >= 2][:1]
    return f" (did you mean {close[0]!r}?)" if close else ""


class Checker:
    """Collects problems (errors) and warnings."""

    def __init__(self):
        self.problems: list[Problem] = []
        self.warnings: list[Problem] = []
        self._seen: set = set()

    def add(self, where: "Field | Pos", message: str, expected: str | None = None, path: str | None = None):
        pos = where.pos if isinstance(where, Field) else where
        path = path if path is not None else (where.path if isinstance(where, Field) else "")
        p = Problem(pos.file, pos.line, pos.column, path, message, expected)
        if p not in self._seen:  # a shared default is reported once, not per user
            self._seen.add(p)
            self.problems.append(p)

    def warn(self, where: "Field | Pos", message: str, path: str | None = None):
        pos = where.pos if isinstance(where, Field) else where
        path = path if path is not None else (where.path if isinstance(where, Field) else "")
        p = Problem(pos.file, pos.line, pos.column, path, message)
        if p not in self.warnings:
            self.warnings.append(p)

    # --- structure ---------------------------------------------------------------
    def mapping(self, f: Field | None, allowed: Iterable[str], required: Iterable[str] = (),
                what: str = "a mapping") -> bool:
        """Check that ``f`` is a mapping with only ``allowed`` keys and all ``required`` ones.

        A missing or null ``f`` counts as an empty mapping. Returns False if ``f``
        is not a mapping at all.
        """
        if f is None or f.value is None:
            for key in required:
                self.add(f.pos if f else Pos("", 1, 1), f"missing required key {key!r}",
                         path=f.path if f else "")
            return True
        if f.value is BAD:
            return False
        if not isinstance(f.value, PosDict):
            self.add(f, f"got {describe(f.value)}", expected=what)
            return False
        allowed = list(allowed)
        for key in f.value:
            if key not in allowed:
                hint = suggest(key, allowed)
                self.add(f.child(key), f"unknown key {show(key)}{hint}",
                         expected="one of " + ", ".join(allowed))
        for key in required:
            if key not in f.value:
                self.add(f, f"missing required key {key!r}")
        return True

    def required(self, f: Field | None, where: Field | Pos, path: str) -> Field | None:
        """``f``, or None after reporting ``path`` missing at ``where``."""
        if f is None:
            self.add(where, "missing required key", path=path)
        return f

    # --- scalars -------------------------------------------------------------------
    def number(self, f: Field | None, *, gt=None, ge=None, lt=None, le=None,
               expected: str | None = None) -> float | None:
        """A finite number; a string is read as a constant expression (e.g. ``5/7``)."""
        if f is None or f.value is BAD:
            return None
        v = f.value
        if isinstance(v, bool) or not isinstance(v, (int, float, str)) or isinstance(v, Implicit):
            self.add(f, f"got {describe(v)}", expected=expected or implicit_hint(v) or "a number")
            return None
        if isinstance(v, str):
            try:
                e = compile_expression(v)
                if e.uses_t or e.names:
                    self.add(f, f"{show(v)} must be a constant (it depends on t)", expected=expected or "a number")
                    return None
                x = e.value()
            except ExpressionError as exc:
                self.add(f, str(exc), expected=expected or "a number or a constant expression")
                return None
        else:
            try:
                x = float(v)
            except OverflowError:
                x = math.inf
        if not math.isfinite(x):
            self.add(f, f"{x} is not finite", expected=expected or "a finite number")
            return None
        for bound, ok, sym in ((gt, lambda: x > gt, ">"), (ge, lambda: x >= ge, ">="),
                               (lt, lambda: x < lt, "<"), (le, lambda: x <= le, "<=")):
            if bound is not None and not ok():
                self.add(f, f"{x:g} is out of range", expected=expected or f"a number {sym} {bound:g}")
                return None
        return x

    def integer(self, f: Field | None, *, ge: int | None = None, expected: str | None = None) -> int | None:
        """A whole number (``2`` or ``2.0``, or a constant expression with an integral value)."""
        x = self.number(f, expected=expected or "an integer")
        if x is None:
            return None
        if not x.is_integer() or abs(x) >= 2 ** 63:
            self.add(f, f"{x:g} is not an integer", expected=expected or "an integer")
            return None
        if ge is not None and x < ge:
            self.add(f, f"{int(x)} is out of range", expected=expected or f"an integer >= {ge}")
            return None
        return int(x)

    def string(self, f: Field | None, *, pattern=None, expected: str | None = None) -> str | None:
        """A string (optionally matching the compiled regex ``pattern``)."""
        if f is None or f.value is BAD:
            return None
        if not isinstance(f.value, str):
            self.add(f, f"got {describe(f.value)}", expected=expected or "a string")
            return None
        if pattern is not None and not pattern.fullmatch(f.value):
            self.add(f, f"{show(f.value)} is not allowed", expected=expected)
            return None
        return f.value

    def vector(self, f: Field | None, n: int = 3, **bounds) -> tuple[float, ...] | None:
        """A list of ``n`` numbers (each may be a constant expression)."""
        if f is None or f.value is BAD:
            return None
        if not isinstance(f.value, list) or len(f.value) != n:
            self.add(f, f"got {describe(f.value)}", expected=f"a list of {n} numbers")
            return None
        xs = [self.number(item, **bounds) for item in f.items()]
        return None if any(x is None for x in xs) else tuple(xs)

    def matrix3(self, f: Field | None) -> tuple[tuple[float, ...], ...] | None:
        """A 3x3 matrix written as a list of 3 rows of 3 numbers."""
        if f is None or f.value is BAD:
            return None
        if not isinstance(f.value, list) or len(f.value) != 3:
            self.add(f, f"got {describe(f.value)}", expected="a 3x3 matrix [[..], [..], [..]]")
            return None
        rows = [self.vector(row) for row in f.items()]
        return None if any(r is None for r in rows) else tuple(rows)
