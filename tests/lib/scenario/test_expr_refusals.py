"""Everything outside the whitelist is refused, with the construct and its column named."""
import ast
import pathlib

import numpy as np
import pytest

from swarm_fmu.scenario.expressions import (MAX_DEPTH, MAX_LENGTH, ExpressionError,
                                            compile_definitions, compile_expression)

SRC = pathlib.Path(__file__).resolve().parents[3] / "src" / "swarm_fmu" / "scenario"


def refused(src, **kw):
    with pytest.raises(ExpressionError) as info:
        compile_expression(src, **kw)
    return info.value


@pytest.mark.parametrize("src, fragment, column", [
    ("t.real", "attribute access", 1),
    ("1 + t[0]", "subscripts", 5),
    ("'abc'", "strings are not allowed", 1),
    ("1 + \"x\"", "strings are not allowed", 5),
    ("lambda: 1", "lambdas are not allowed", 1),
    ("[x for x in t]", "list comprehensions are not allowed", 1),
    ("{x for x in t}", "set comprehensions", 1),
    ("{x: 1 for x in t}", "dict comprehensions", 1),
    ("sum(x for x in t)", "unknown function 'sum'", 1),
    ("max(x for x in t)", "max() takes at least 2 arguments", 1),
    ("min(t, (x for x in t))", "generator expressions are not allowed", 8),
    ("sin(x=t)", "keyword arguments are not allowed", 1),
    ("min(*t, 1)", "starred arguments", 5),
    ("f'{t}'", "f-strings are not allowed", 1),
    ("[1, 2]", "lists are not allowed", 1),
    ("(1, 2)", "tuples are not allowed", 1),
    ("{1: 2}", "dicts are not allowed", 1),
    ("1 if t else 2", "use where(c, a, b)", 1),
    ("(y := 3)", "assignments (:=) are not allowed", 2),
    ("t // 2", "operator '//' is not allowed", 1),
    ("t & 1", "operator '&' is not allowed", 1),
    ("t @ t", "operator '@' is not allowed", 1),
    ("~t", "'~' is not allowed", 1),
    ("t is 1", "comparison 'is' is not allowed", 1),
    ("t in t", "comparison 'in' is not allowed", 1),
    ("True + 1", "True is not allowed", 1),
    ("None", "None is not allowed", 1),
    ("1j", "complex numbers are not allowed", 1),
    ("...", "'...' is not allowed", 1),
    ("(yield)", "'yield' is not allowed", 2),
    ("1e999", "number is too large", 1),
    ("x + 1", "unknown name 'x'", 1),
    ("2 * tt", "unknown name 'tt' (did you mean 't'?)", 5),
    ("sine(t)", "unknown function 'sine' (did you mean 'sin'?)", 1),
    ("1 + sin", "'sin' is a function", 5),
    ("t(3)", "'t' is not a function", 1),
    ("pi(3)", "'pi' is not a function", 1),
    ("(t + 1)(2)", "only named functions can be called", 2),
    ("sin(t, t)", "sin() takes 1 argument, got 2", 1),
    ("atan2(t)", "atan2() takes 2 arguments, got 1", 1),
    ("where(t, 1)", "where() takes 3 arguments, got 2", 1),
    ("clip(t)", "clip() takes 3 arguments", 1),
    ("min(t)", "min() takes at least 2 arguments, got 1", 1),
    ("mod(t)", "mod() takes 2 arguments", 1),
    ("t ** 65", "constant exponent 65 is too large", 6),
    ("t ** -65", "constant exponent -65 is too large", 6),
    ("2 ** (8 * 9)", "constant exponent 72 is too large", 7),
    ("sin(", "syntax error", None),
    ("1 +", "syntax error", None),
    ("", "empty expression", None),
    ("   ", "empty expression", None),
    ("1; 2", "syntax error", 2),
    ("import os", "syntax error", None),
])
def test_refused_constructs(src, fragment, column):
    err = refused(src)
    assert fragment in err.message
    if column is not None:
        assert err.column == column, err
    assert repr(src) in str(err) or not src.strip()


@pytest.mark.parametrize("src, fragment", [
    ("__import__('os').system('x')", "attribute access ('.system')"),
    ("__import__('os')", "unknown function '__import__'"),
    ("().__class__", "attribute access"),
    ("().__class__.__bases__[0].__subclasses__()", "attribute access"),
    ("[x for x in t]", "list comprehensions"),
    ("lambda: 1", "lambdas"),
    ("2**10**10", "constant exponent 1e+10 is too large"),
    ("9**9**9**9", "constant exponent"),
    ("__builtins__", "unknown name '__builtins__'"),
    ("open", "unknown name 'open'"),
    ("eval(t)", "unknown function 'eval'"),
    ("exec(t)", "unknown function 'exec'"),
    ("getattr(t, t)", "unknown function 'getattr'"),
    ("globals()", "unknown function 'globals'"),
    ("breakpoint()", "unknown function 'breakpoint'"),
])
def test_injection_attempts_are_refused_at_compile_time(src, fragment):
    # refused by compile_expression itself: nothing has been evaluated yet
    with pytest.raises(ExpressionError) as info:
        compile_expression(src)
    assert fragment in str(info.value)


def test_refused_source_has_no_side_effect(tmp_path):
    target = tmp_path / "pwned"
    with pytest.raises(ExpressionError):
        compile_expression(f"__import__('os').system('touch {target}')").evaluate(np.zeros(1))
    assert not target.exists()


def test_parse_warnings_are_not_emitted(recwarn):
    for src in ("t is 1", "'\\d'", "1 is not t"):
        with pytest.raises(ExpressionError):
            compile_expression(src)
    assert len(recwarn) == 0


def test_exponent_limit_is_inclusive_and_only_for_constants():
    assert compile_expression("2 ** 64").value() == 2.0 ** 64
    assert compile_expression("t ** -64").evaluate(np.array([2.0])).tolist() == [2.0 ** -64]
    # a time-dependent exponent is allowed; overflow is then caught as non-finite
    with pytest.raises(ExpressionError, match="not finite"):
        compile_expression("2 ** (t * 1000)").evaluate(np.array([0.0, 10.0]))


def test_length_limit():
    ok = "+".join(["t"] * 25)
    assert compile_expression(ok)
    long = "t" + " " * MAX_LENGTH
    assert "too long" in refused(long).message


def test_depth_limit():
    assert compile_expression("-" * (MAX_DEPTH - 1) + "t")
    assert "nested too deeply" in refused("-" * (MAX_DEPTH + 1) + "t").message
    assert "nested too deeply" in refused("sin(" * 60 + "t" + ")" * 60).message
    assert "nested too deeply" in refused("+".join(["1"] * 60)).message
    # deep parentheses never reach the walker (Python's parser stops at 200)
    assert "syntax error" in refused("(" * 300 + "t" + ")" * 300).message


def test_null_byte_and_non_string():
    assert "null bytes" in refused("1 + \x00").message
    with pytest.raises(ExpressionError, match="expected an expression string"):
        compile_expression(3)


def test_column_counts_characters_not_bytes():
    err = refused("σ + 1")  # non-ASCII identifier: unknown, at column 1
    assert err.column == 1
    err = refused("(1 + 2) + ü.x")
    assert err.column == 11 and "attribute access" in err.message


def test_definition_errors_are_per_definition():
    defs, errors = compile_definitions({
        "ok": "t + 1", "A": "B + 1", "B": "A * t", "self": "self + 1", "C": "A(t)",
        "bad": "sin(", "uses_bad": "bad + 1", "t": "1", "sin": "2", "k_j": "3", "_x": "1",
        "2x": "1", "late": "ok(t - 1)"})
    assert set(defs) == {"ok", "late"}
    assert "definitions form a cycle: A -> B -> A" in str(errors["A"])
    assert "cycle" in str(errors["B"])
    assert "self -> self" in str(errors["self"])
    assert "cycle" in str(errors["C"])
    assert "syntax error" in str(errors["bad"])
    assert "uses definition 'bad', which has an error" in str(errors["uses_bad"])
    for name in ("t", "sin", "k_j"):
        assert "reserved" in str(errors[name])
    for name in ("_x", "2x"):
        assert "not a valid definition name" in str(errors[name])


def test_definition_call_arity_and_local_names_unknown_in_definitions():
    defs, errors = compile_definitions({"T": "t + 1", "uses_local": "k_j + t"})
    assert "unknown name 'k_j'" in str(errors["uses_local"])
    assert "takes exactly 1 argument" in refused("T(t, 2)", definitions=defs).message
    assert "takes exactly 1 argument" in refused("T()", definitions=defs).message
    assert "did you mean 'T'" in refused("Tx(t)", definitions=defs).message


def test_no_eval_exec_compile_or_yaml_load_in_the_package():
    forbidden = {"eval", "exec", "compile", "__import__"}
    for path in SRC.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Name):
                assert node.id not in forbidden, f"{path.name}:{node.lineno} uses {node.id}"
            if isinstance(node, ast.Attribute) and node.attr in {"load", "unsafe_load", "full_load"}:
                assert not (isinstance(node.value, ast.Name) and node.value.id == "yaml"), \
                    f"{path.name}:{node.lineno} uses yaml.{node.attr}"
