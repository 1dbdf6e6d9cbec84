"""The whitelist walker: turns a parsed expression into a tree of numpy closures."""
from __future__ import annotations

import ast
import difflib
import warnings
from functools import reduce
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np

from ._expr_nodes import (BINOPS, CMPOPS, CONSTANTS, FUNCTIONS, MAX_CONST_EXPONENT, MAX_DEPTH,
                          MAX_EXPANDED, MAX_EXPANDED_DEPTH, MAX_LENGTH, ExpressionError, Frame, Node,
                          combine, const_node, op_symbol, refusal, truth, use_site)

if TYPE_CHECKING:
    from .expressions import Expression


class Compiler:
    """Walk one parsed expression against the whitelist and build its closures."""

    def __init__(self, source: str, offset: int, definitions: Mapping[str, "Expression"],
                 local_names: frozenset, resolve_def: Callable[[str], "Expression"] | None):
        self.source, self.offset = source, offset
        self.definitions, self.local_names = definitions, local_names
        self.resolve_def = resolve_def
        # the size of the tree with definitions expanded, each once per grid (see `cost`)
        self.ops = 0                 # nodes of this tree, plus the full cost of every call d(x)
        self.direct: dict[str, int] = {}       # uses d (at t) in this tree, by name
        self.closure: dict[str, "Expression"] = {}   # every definition evaluated at this grid
        self.closure_cost = 0
        self.depth = 0               # deepest node, definitions expanded
        self.cur = 0                 # depth of the node being walked

    def cost(self) -> int:
        return self.ops + self.closure_cost

    def charge(self, node: ast.AST, ops: int = 0, depth: int = 0) -> None:
        self.ops += ops
        self.depth = max(self.depth, depth)
        if self.cost() > MAX_EXPANDED:
            raise self.error(f"expression is too large with its definitions expanded (more than"
                             f" {MAX_EXPANDED} operations per time point)", node)
        if self.depth > MAX_EXPANDED_DEPTH:
            raise self.error(f"expression is nested too deeply with its definitions expanded (more"
                             f" than {MAX_EXPANDED_DEPTH} levels)", node)

    def use(self, name: str, d: "Expression", node: ast.AST, depth: int) -> None:
        """Account for a use of definition ``d`` at the current grid."""
        self.direct[name] = self.direct.get(name, 0) + 1
        for n, e in ((name, d), *d._closure.items()):
            if n not in self.closure:
                self.closure[n] = e
                self.closure_cost += e._own
        self.charge(node, depth=depth + 1 + d._depth)

    def error(self, message: str, node: ast.AST | None = None) -> ExpressionError:
        col = None
        if node is not None and hasattr(node, "col_offset"):
            line = self.source[self.offset:].encode("utf-8")[:node.col_offset]
            col = self.offset + len(line.decode("utf-8", "ignore")) + 1
        return ExpressionError(message, self.source, col)

    def definition(self, name: str, node: ast.AST) -> "Expression | None":
        if name in self.definitions:
            return self.definitions[name]
        if self.resolve_def is None:
            return None
        try:
            return self.resolve_def(name)
        except ExpressionError as exc:
            raise type(exc)(exc.message, self.source, self.error("", node).column) from None

    def known_names(self) -> list[str]:
        return ["t", *CONSTANTS, *sorted(self.local_names), *sorted(self.definitions)]

    def suggest(self, name: str, candidates) -> str:
        close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
        return f" (did you mean {close[0]!r}?)" if close else ""

    def walk(self, node: ast.AST, depth: int) -> Node:
        if depth > MAX_DEPTH:
            raise self.error(f"expression is nested too deeply (more than {MAX_DEPTH} levels)", node)
        d = depth + 1
        self.cur = depth
        self.charge(node, ops=1, depth=depth)
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.UnaryOp):
            operand = self.walk(node.operand, d)
            if isinstance(node.op, ast.USub):
                return combine(np.negative, [operand])
            if isinstance(node.op, ast.UAdd):
                return operand
            if isinstance(node.op, ast.Not):
                return combine(lambda x: (~truth(x)).astype(np.float64), [operand])
            raise self.error("bitwise inversion '~' is not allowed (use 'not')", node)
        if isinstance(node, ast.BinOp):
            op = BINOPS.get(type(node.op))
            if op is None:
                raise self.error(f"operator {op_symbol(node.op)!r} is not allowed"
                                 " (allowed: + - * / ** %; use 'and'/'or'/'not' for logic)", node)
            left, right = self.walk(node.left, d), self.walk(node.right, d)
            if op is np.power and right.const is not None and not abs(right.const) <= MAX_CONST_EXPONENT:
                raise self.error(f"constant exponent {float(right.const):g} is too large"
                                 f" (|exponent| must be <= {MAX_CONST_EXPONENT})", node.right)
            return combine(op, [left, right])
        if isinstance(node, ast.BoolOp):
            parts = [self.walk(v, d) for v in node.values]
            red = np.logical_and if isinstance(node.op, ast.And) else np.logical_or
            return combine(lambda *xs: reduce(red, [truth(x) for x in xs]).astype(np.float64), parts)
        if isinstance(node, ast.Compare):
            for op in node.ops:
                if type(op) not in CMPOPS:
                    raise self.error(f"comparison {op_symbol(op)!r} is not allowed"
                                     " (allowed: < <= > >= == !=)", node)
            parts = [self.walk(v, d) for v in [node.left, *node.comparators]]
            ops = [CMPOPS[type(op)] for op in node.ops]

            def compare(*xs, ops=ops):
                out = ops[0](xs[0], xs[1])
                for k in range(1, len(ops)):
                    out = np.logical_and(out, ops[k](xs[k], xs[k + 1]))
                return np.asarray(out, dtype=np.float64)
            return combine(compare, parts)
        if isinstance(node, ast.Call):
            return self.call(node, d)
        raise self.error(refusal(node), node)

    def constant(self, node: ast.Constant) -> Node:
        v = node.value
        if isinstance(v, bool) or v is None:
            raise self.error(f"{v!r} is not allowed (use 1 or 0)", node)
        if isinstance(v, str):
            raise self.error("strings are not allowed", node)
        if isinstance(v, (int, float)):
            try:
                f = float(v)
            except OverflowError:
                f = np.inf
            if not np.isfinite(f):
                raise self.error("number is too large", node)
            return const_node(f)
        if v is Ellipsis:
            raise self.error("'...' is not allowed", node)
        raise self.error(f"{type(v).__name__} numbers are not allowed", node)

    def name(self, node: ast.Name) -> Node:
        n = node.id
        if n == "t":
            return Node(lambda t, env: t, True, frozenset(), frozenset())
        if n in CONSTANTS:
            return const_node(CONSTANTS[n])
        if n in self.local_names:
            return Node(lambda t, env, n=n: env[n], False, frozenset({n}), frozenset())
        d = self.definition(n, node)
        if d is not None:
            return self.definition_node(n, d, None, node, self.cur)
        if n in FUNCTIONS:
            raise self.error(f"{n!r} is a function; call it, e.g. {n}(t)", node)
        raise self.error(f"unknown name {n!r}{self.suggest(n, self.known_names())}", node)

    def call(self, node: ast.Call, depth: int) -> Node:
        if not isinstance(node.func, ast.Name):
            if isinstance(node.func, ast.Attribute):
                raise self.error(f"attribute access ('.{node.func.attr}') is not allowed", node.func)
            raise self.error(f"only named functions can be called, not {refusal(node.func, bare=True)}",
                             node.func)
        name = node.func.id
        site = self.cur
        if node.keywords:
            raise self.error(f"keyword arguments are not allowed in a call of {name!r}", node)
        for a in node.args:
            if isinstance(a, ast.Starred):
                raise self.error(f"starred arguments (*) are not allowed in a call of {name!r}", a)
        n = len(node.args)
        if name in FUNCTIONS:
            lo, hi, impl = FUNCTIONS[name]
            if n < lo or (hi is not None and n > hi):
                want = f"{lo}" if lo == hi else f"at least {lo}" if hi is None else f"{lo} to {hi}"
                raise self.error(f"{name}() takes {want} argument{'s' if want != '1' else ''},"
                                 f" got {n}", node)
            return combine(impl, [self.walk(a, depth) for a in node.args])
        d = self.definition(name, node.func)
        if d is not None:
            if n != 1:
                raise self.error(f"definition {name!r} takes exactly 1 argument (the time), got {n}", node)
            return self.definition_node(name, d, self.walk(node.args[0], depth), node, site)
        if name == "t" or name in CONSTANTS or name in self.local_names:
            raise self.error(f"{name!r} is not a function", node.func)
        cands = [*FUNCTIONS, *self.definitions]
        raise self.error(f"unknown function {name!r}{self.suggest(name, cands)}", node.func)

    def definition_node(self, name: str, d: "Expression", arg: Node | None, node: ast.AST,
                        depth: int) -> Node:
        """The definition ``d`` evaluated at ``t`` (``arg`` None) or at ``t := arg``."""
        defs = frozenset({name}) | d._node.defs
        if d._node.const is not None:  # a constant definition has the same value at every time
            return Node(d._node.fn, False, frozenset(), defs | (arg.defs if arg else frozenset()),
                        d._node.const)
        if arg is None:
            self.use(name, d, node, depth)
            return Node(use_site(name, d._node.fn), True, frozenset(), defs)
        # d at a new grid: all of d, with its own definitions, once (charged before it runs)
        self.charge(node, ops=d._cost, depth=depth + 1 + d._depth)
        if arg.const is not None:
            with np.errstate(all="ignore"):
                node_c = const_node(run_at(d, arg.const))
            return Node(node_c.fn, False, frozenset(), defs | arg.defs, node_c.const)
        afn = arg.fn
        return Node(lambda t, env: run_at(d, afn(t, env)), arg.uses_t, arg.names, defs | arg.defs)


def run_at(d: "Expression", t):
    """Definition ``d`` on the grid ``t``, each of its definitions evaluated once there."""
    return d._node.fn(t, Frame(d._refs).env)




def parse(source: str) -> tuple[ast.expr, str, int]:
    if not isinstance(source, str):
        raise ExpressionError(f"expected an expression string, got {type(source).__name__}")
    if len(source) > MAX_LENGTH:
        raise ExpressionError(f"expression is too long ({len(source)} characters, at most {MAX_LENGTH})")
    flat = source.replace("\r", " ").replace("\n", " ").replace("\t", " ")
    offset = len(flat) - len(flat.lstrip(" "))
    body = flat[offset:]
    if not body.strip():
        raise ExpressionError("empty expression", source)
    try:
        with warnings.catch_warnings():  # e.g. SyntaxWarning for `t is 1`: refused anyway
            warnings.simplefilter("ignore")
            tree = ast.parse(body, mode="eval")
    except SyntaxError as exc:
        col = offset + exc.offset if exc.offset else None
        raise ExpressionError(f"syntax error: {exc.msg}", source, col) from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ExpressionError(f"cannot parse: {type(exc).__name__}: {exc}", source) from None
    return tree.body, source, offset
