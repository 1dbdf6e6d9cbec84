"""A small, safe, vectorised expression language for scenario files.

An expression such as ``0.8 + 0.5*sin(t/10)*cos(t/5)`` or ``k212(t - 1)`` is
parsed with :func:`ast.parse` (``mode="eval"``) and then walked against a strict
whitelist (:mod:`._expr_compile`); the accepted tree becomes a tree of small
numpy closures, compiled once and evaluated many times on whole time grids.
Python's ``eval``/``exec``/code objects are never used, so nothing outside the
whitelist can run: no attribute access, subscripts, strings, lambdas,
comprehensions, keyword or starred arguments, f-strings, unknown names or
functions. The language is specified in ``docs/scenario-format.md``.

Public API: :func:`compile_expression`, :func:`compile_definitions`,
:class:`Expression`, :class:`ExpressionError`, :data:`FUNCTIONS`,
:data:`CONSTANTS`, :data:`RESERVED_NAMES`.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from ._expr_compile import Compiler, parse
from ._expr_nodes import (CONSTANTS, FRAME, FUNCTIONS, MAX_CONST_EXPONENT, MAX_DEPTH, MAX_EXPANDED,
                          MAX_EXPANDED_DEPTH, MAX_LENGTH, RESERVED_NAMES, ExpressionError, Frame, Node)

__all__ = ["Expression", "ExpressionError", "compile_expression", "compile_definitions",
           "FUNCTIONS", "CONSTANTS", "RESERVED_NAMES", "MAX_LENGTH", "MAX_DEPTH",
           "MAX_CONST_EXPONENT", "MAX_EXPANDED", "MAX_EXPANDED_DEPTH"]


class Expression:
    """A compiled expression. Evaluate with :meth:`evaluate` (on a grid) or :meth:`value` (a constant)."""

    __slots__ = ("source", "local_names", "_node", "_def_sources", "_own", "_closure", "_refs",
                 "_cost", "_depth", "_direct")

    def __init__(self, source: str, local_names: frozenset, node: Node, def_sources: Mapping[str, str],
                 comp: Compiler | None = None):
        self.source, self.local_names, self._node = source, local_names, node
        self._def_sources = dict(def_sources)
        #: size with definitions expanded: _own (this tree, calls d(x) in full) + the _own of
        #: every definition evaluated at the same grid (_closure, each once); _refs counts the
        #: uses of each of those at one grid (so that a value is dropped after its last use)
        self._own = comp.ops if comp else 1
        self._closure = dict(comp.closure) if comp else {}
        self._cost = comp.cost() if comp else 1
        self._depth = comp.depth if comp else 0
        self._direct = dict(comp.direct) if comp else {}
        refs = dict(self._direct)
        for e in self._closure.values():
            for n, k in e._direct.items():
                refs[n] = refs.get(n, 0) + k
        self._refs = refs

    def _env(self, local_values) -> dict:
        env = dict(local_values)
        env[FRAME] = Frame(self._refs)
        return env

    @property
    def uses_t(self) -> bool:
        """True when the value depends on ``t``."""
        return self._node.uses_t

    @property
    def names(self) -> frozenset:
        """The caller-provided local names (e.g. ``k_j``) this expression reads."""
        return self._node.names

    @property
    def is_constant(self) -> bool:
        """True when the expression depends on neither ``t`` nor any local name."""
        return self._node.const is not None

    def evaluate(self, t, **local_values) -> np.ndarray:
        """Values on the time grid ``t``: a float64 array of ``t``'s shape.

        ``local_values`` supplies the caller-provided names (arrays broadcastable to
        ``t`` or scalars). Raises :class:`ExpressionError` if a value is not finite,
        naming the first ``t`` where that happens.
        """
        t = np.asarray(t, dtype=np.float64)
        missing = self._node.names - local_values.keys()
        if missing:
            raise ExpressionError(f"missing value for {sorted(missing)[0]!r}", self.source)
        with np.errstate(all="ignore"):
            out = np.array(np.broadcast_to(self._node.fn(t, self._env(local_values)), t.shape),
                           dtype=np.float64)
        bad = ~np.isfinite(out)
        if bad.any():
            k = int(np.argmax(bad.ravel()))
            raise ExpressionError(f"value is not finite ({out.ravel()[k]}) at t = {t.ravel()[k]:g}",
                                  self.source)
        return out

    def value(self, **local_values) -> float:
        """The value of an expression without ``t`` (e.g. ``5/7``, ``pi/2``) as a float."""
        if self._node.uses_t:
            raise ExpressionError("expected a constant, but the expression depends on t", self.source)
        missing = self._node.names - local_values.keys()
        if missing:
            raise ExpressionError(f"missing value for {sorted(missing)[0]!r}", self.source)
        with np.errstate(all="ignore"):
            v = np.asarray(self._node.fn(np.float64(0.0), self._env(local_values)), dtype=np.float64)
        if v.shape != ():
            raise ExpressionError("expected a single number", self.source)
        if not np.isfinite(v):
            raise ExpressionError(f"value is not finite ({float(v)})", self.source)
        return float(v)

    def _key(self):
        return (self.source, self.local_names, tuple(sorted(self._def_sources.items())))

    def __eq__(self, other):
        return isinstance(other, Expression) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        return f"Expression({self.source!r})"

    def __reduce__(self):
        return (_rebuild, (self.source, tuple(sorted(self.local_names)), self._def_sources))


def _rebuild(source, local_names, def_sources):
    defs, errors = compile_definitions(def_sources)
    assert not errors, errors
    return compile_expression(source, definitions=defs, local_names=local_names)


def compile_expression(source: str, *, definitions: Mapping[str, Expression] | None = None,
                       local_names=(), _resolve=None) -> Expression:
    """Parse, check and compile ``source``.

    ``definitions`` maps names to compiled :class:`Expression` s of ``t`` (from
    :func:`compile_definitions`); ``local_names`` are extra names the caller will
    supply to :meth:`Expression.evaluate` (e.g. ``("i", "j", "k_j")``).
    """
    body, source, offset = parse(source)
    definitions = definitions or {}
    local_names = frozenset(local_names)
    comp = Compiler(source, offset, definitions, local_names, _resolve)
    node = comp.walk(body, 1)
    used = {}
    for n in node.defs:
        d = definitions.get(n) or (_resolve(n) if _resolve else None)
        if d is not None:
            used[n] = d.source
            used.update(d._def_sources)
    return Expression(source, local_names, node, used, comp)


def compile_definitions(sources: Mapping[str, str]) -> tuple[dict[str, Expression], dict[str, ExpressionError]]:
    """Compile named definitions (functions of ``t``) that may use each other.

    Returns ``(compiled, errors)``: every definition that compiled, and an error
    per definition that did not (bad name, refused construct, cycle, or use of
    a definition that has an error).
    """
    compiled: dict[str, Expression] = {}
    errors: dict[str, ExpressionError] = {}
    stack: list[str] = []

    def ensure(name: str) -> None:
        stack.append(name)
        try:
            compiled[name] = compile_expression(sources[name], _resolve=resolve)
        except ExpressionError as exc:
            errors[name] = exc
        finally:
            stack.pop()

    def resolve(name: str) -> Expression | None:
        if name not in sources:
            return None
        if name in stack:
            cycle = " -> ".join(stack[stack.index(name):] + [name])
            raise _CycleError(f"definitions form a cycle: {cycle}")
        if name not in compiled and name not in errors:
            ensure(name)
        if name in errors:
            if isinstance(errors[name], _CycleError):
                raise _CycleError(errors[name].message)
            raise ExpressionError(f"uses definition {name!r}, which has an error")
        return compiled[name]

    for name in sources:
        if not (isinstance(name, str) and name.isidentifier() and name.isascii()) or name.startswith("_"):
            errors[name] = ExpressionError(f"{name!r} is not a valid definition name"
                                           " (letters, digits and _, starting with a letter)")
        elif name in RESERVED_NAMES:
            errors[name] = ExpressionError(f"{name!r} is reserved and cannot be a definition name")
    for name in sources:
        if name not in errors and name not in compiled:
            ensure(name)
    return compiled, errors


class _CycleError(ExpressionError):
    """A definition refers back to itself (directly or through others)."""
