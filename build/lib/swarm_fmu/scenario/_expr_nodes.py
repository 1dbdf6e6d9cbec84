"""Primitives of the scenario expression language: the whitelist tables, the error
type, and the compiled-node record with constant folding (see :mod:`.expressions`)."""
from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import reduce
from typing import Callable, Mapping

import numpy as np

MAX_LENGTH = 1000        #: longest accepted source, characters
MAX_DEPTH = 50           #: deepest accepted expression tree
MAX_CONST_EXPONENT = 64  #: largest accepted |c| in ``x ** c`` for a constant c
MAX_EXPANDED = 10_000    #: most operations per grid point, definitions expanded (each evaluated once per grid)
MAX_EXPANDED_DEPTH = 200  #: deepest tree, definitions expanded

FRAME = "#frame"         #: the env key of the per-grid evaluation frame (not an identifier)

CONSTANTS: dict[str, float] = {"pi": float(np.pi), "e": float(np.e)}


def _min(*a):
    return reduce(np.minimum, a)


def _max(*a):
    return reduce(np.maximum, a)


def _where(c, a, b):
    return np.where(np.asarray(c) != 0, a, b)


def _clip(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


#: name -> (min args, max args or None for "any", numpy implementation)
FUNCTIONS: dict[str, tuple[int, int | None, Callable]] = {
    **{n: (1, 1, f) for n, f in {
        "sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin,
        "acos": np.arccos, "atan": np.arctan, "sinh": np.sinh, "cosh": np.cosh,
        "tanh": np.tanh, "exp": np.exp, "log": np.log, "log10": np.log10,
        "sqrt": np.sqrt, "abs": np.abs, "sign": np.sign, "floor": np.floor,
        "ceil": np.ceil}.items()},
    "atan2": (2, 2, np.arctan2),
    "mod": (2, 2, np.mod),
    "min": (2, None, _min),
    "max": (2, None, _max),
    "where": (3, 3, _where),
    "clip": (3, 3, _clip),
}

#: names a definition may not take
RESERVED_NAMES = frozenset({"t", *CONSTANTS, *FUNCTIONS, "i", "j", "k_i", "k_j", "k_s", "delay"})

BINOPS = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
          ast.Div: np.true_divide, ast.Pow: np.power, ast.Mod: np.mod}
CMPOPS = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater,
          ast.GtE: np.greater_equal, ast.Eq: np.equal, ast.NotEq: np.not_equal}

Fn = Callable[[object, Mapping[str, object]], object]
NO_LOCALS: Mapping[str, object] = {}


class ExpressionError(ValueError):
    """A refused or failing expression. ``column`` is 1-based within ``source`` (or None)."""

    def __init__(self, message: str, source: str = "", column: int | None = None):
        self.message, self.source, self.column = message, source, column
        where = f" at column {column}" if column is not None else ""
        shown = repr(source) if len(source) <= 80 else \
            f"{source[:50]!r}...{source[-12:]!r} ({len(source)} characters)"
        super().__init__(f"{message}{where} in {shown}" if source else message)


@dataclass(frozen=True)
class Node:
    """A compiled sub-expression: ``fn(t, locals)``; ``const`` is set when it needs neither."""

    fn: Fn
    uses_t: bool
    names: frozenset        # caller-provided local names it reads
    defs: frozenset         # definition names it reads (directly or not)
    const: float | None = None


class Frame:
    """One evaluation on one grid: the values of the definitions used there, each computed at
    its first use and dropped after its last (``left`` counts the uses still to come)."""

    __slots__ = ("values", "left", "env")

    def __init__(self, refs: Mapping[str, int]):
        self.values: dict = {}
        self.left = dict(refs)
        self.env = {FRAME: self}


_NONE = object()


def use_site(name: str, dfn: Fn) -> Fn:
    """A use of the definition ``name`` at the current grid: evaluated once per grid."""
    def fn(t, env):
        fr = env.get(FRAME)
        if fr is None:  # pragma: no cover - every evaluation starts with a frame
            return dfn(t, NO_LOCALS)
        v = fr.values.get(name, _NONE)
        if v is _NONE:
            v = dfn(t, fr.env)
        left = fr.left.get(name, 1) - 1
        if left > 0:
            fr.left[name] = left
            fr.values[name] = v
        else:
            fr.values.pop(name, None)
        return v
    return fn


def const_node(value) -> Node:
    v = np.float64(value)
    return Node(lambda t, env, v=v: v, False, frozenset(), frozenset(), v)


def combine(op, parts: list[Node]) -> Node:
    """Apply ``op`` to the parts' values; fold at compile time if they are all constant."""
    if all(p.const is not None for p in parts):
        with np.errstate(all="ignore"):
            return const_node(op(*[p.const for p in parts]))
    fns = tuple(p.fn for p in parts)
    if len(fns) == 1:
        f0 = fns[0]
        fn = lambda t, env: op(f0(t, env))  # noqa: E731
    elif len(fns) == 2:
        f0, f1 = fns
        fn = lambda t, env: op(f0(t, env), f1(t, env))  # noqa: E731
    else:
        fn = lambda t, env: op(*[f(t, env) for f in fns])  # noqa: E731
    return Node(fn, any(p.uses_t for p in parts),
                frozenset().union(*[p.names for p in parts]),
                frozenset().union(*[p.defs for p in parts]))


def truth(x):
    return np.asarray(x) != 0


_REFUSED = {
    ast.Attribute: "attribute access is", ast.Subscript: "subscripts ([...]) are",
    ast.Slice: "slices are", ast.Lambda: "lambdas are", ast.ListComp: "list comprehensions are",
    ast.SetComp: "set comprehensions are", ast.DictComp: "dict comprehensions are",
    ast.GeneratorExp: "generator expressions are", ast.JoinedStr: "f-strings are",
    ast.FormattedValue: "f-strings are", ast.List: "lists are", ast.Tuple: "tuples are",
    ast.Set: "sets are", ast.Dict: "dicts are", ast.NamedExpr: "assignments (:=) are",
    ast.IfExp: "conditional expressions ('a if c else b') are", ast.Starred: "starred expressions (*) are",
    ast.Await: "'await' is", ast.Yield: "'yield' is", ast.YieldFrom: "'yield from' is",
}


def refusal(node: ast.AST, bare: bool = False) -> str:
    """A message saying that the construct ``node`` is not allowed (``bare``: just its name)."""
    what = _REFUSED.get(type(node), f"{type(node).__name__} expressions are")
    if bare:
        return what.rsplit(" ", 1)[0]
    hint = " (use where(c, a, b))" if isinstance(node, ast.IfExp) else ""
    return f"{what} not allowed{hint}"


def op_symbol(op: ast.AST) -> str:
    """The source symbol of an operator node, for messages."""
    return {ast.FloorDiv: "//", ast.BitAnd: "&", ast.BitOr: "|", ast.BitXor: "^",
            ast.LShift: "<<", ast.RShift: ">>", ast.MatMult: "@", ast.Is: "is",
            ast.IsNot: "is not", ast.In: "in", ast.NotIn: "not in"}.get(type(op), type(op).__name__)
