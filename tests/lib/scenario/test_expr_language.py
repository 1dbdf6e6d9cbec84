"""What the expression language computes (vectorised, numpy semantics)."""
import math
import pickle

import numpy as np
import pytest

from swarm_fmu.scenario.expressions import (ExpressionError, compile_definitions,
                                            compile_expression)

T = np.linspace(-10.0, 20.0, 301)


def ev(src, t=T, **loc):
    defs, errors = compile_definitions(loc.pop("defs", {}))
    assert not errors
    return compile_expression(src, definitions=defs, local_names=loc.keys()).evaluate(t, **loc)


@pytest.mark.parametrize("src, ref", [
    ("0.8 + 0.5*sin(t/10)*cos(t/5)", lambda t: 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)),
    ("t**2 - 3*t + 1", lambda t: t ** 2 - 3 * t + 1),
    ("-t + +t - -t", lambda t: t),
    ("t % 3", lambda t: np.mod(t, 3)),
    ("mod(t, 7)", lambda t: np.mod(t, 7)),
    ("atan2(t, 3)", lambda t: np.arctan2(t, 3)),
    ("exp(-abs(t)) + sqrt(abs(t)) + log(1 + abs(t)) + log10(2 + t*t)",
     lambda t: np.exp(-abs(t)) + np.sqrt(abs(t)) + np.log(1 + abs(t)) + np.log10(2 + t * t)),
    ("tan(t/100) + asin(t/30) + acos(t/30) + atan(t)",
     lambda t: np.tan(t / 100) + np.arcsin(t / 30) + np.arccos(t / 30) + np.arctan(t)),
    ("sinh(t/10) + cosh(t/10) + tanh(t)", lambda t: np.sinh(t / 10) + np.cosh(t / 10) + np.tanh(t)),
    ("sign(t) + floor(t/3) + ceil(t/3)", lambda t: np.sign(t) + np.floor(t / 3) + np.ceil(t / 3)),
    ("min(t, 2)", lambda t: np.minimum(t, 2)),
    ("max(t, 2, -t)", lambda t: np.maximum(np.maximum(t, 2), -t)),
    ("clip(t, -1, 3)", lambda t: np.clip(t, -1, 3)),
    ("where(t > 0, t, 0)", lambda t: np.where(t > 0, t, 0.0)),
    ("where(t > 0, log(t), 0)", lambda t: np.where(t > 0, np.log(np.where(t > 0, t, 1)), 0.0)),
    ("pi*e", lambda t: np.full_like(t, math.pi * math.e)),
])
def test_values_match_numpy(src, ref):
    np.testing.assert_allclose(ev(src), ref(T), rtol=1e-14, atol=1e-14)


def test_mod_is_floor_modulo_like_matlab():
    t = np.array([-7.5, -1.0, 0.0, 6.0, 6.5, 7.0, 13.9])
    np.testing.assert_array_equal(ev("mod(t, 7)", t), [6.5, 6.0, 0.0, 6.0, 6.5, 0.0, np.mod(13.9, 7)])
    np.testing.assert_array_equal(ev("4*(mod(t, 7) <= 6)", t), [0, 4, 4, 4, 0, 4, 0])


def test_comparisons_and_logic_give_one_or_zero():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_array_equal(ev("t < 2", t), [1, 1, 0, 0])
    np.testing.assert_array_equal(ev("t >= 2", t), [0, 0, 1, 1])
    np.testing.assert_array_equal(ev("t == 1", t), [0, 1, 0, 0])
    np.testing.assert_array_equal(ev("t != 1", t), [1, 0, 1, 1])
    np.testing.assert_array_equal(ev("0 < t <= 2", t), [0, 1, 1, 0])
    np.testing.assert_array_equal(ev("t > 0 and t < 3", t), [0, 1, 1, 0])
    np.testing.assert_array_equal(ev("t < 1 or t > 2", t), [1, 0, 0, 1])
    np.testing.assert_array_equal(ev("not (t > 1)", t), [1, 1, 0, 0])
    np.testing.assert_array_equal(ev("t and 5", t), [0, 1, 1, 1])  # 1.0/0.0, not Python's `and`
    np.testing.assert_array_equal(ev("not t", t), [1, 0, 0, 0])


def test_result_has_shape_of_t_and_float64_even_for_constants():
    t = np.zeros((4, 5))
    out = compile_expression("3").evaluate(t)
    assert out.shape == (4, 5) and out.dtype == np.float64 and (out == 3).all()
    out[0, 0] = 7  # a writable, independent array
    assert compile_expression("3").evaluate(t)[0, 0] == 3
    assert compile_expression("t + 1").evaluate(2.5).shape == ()


@pytest.mark.parametrize("src, value", [("5/7", 5 / 7), ("pi/2", math.pi / 2), ("2**-3", 0.125),
                                        ("1e-4", 1e-4), ("  -3 ", -3.0), ("e", math.e),
                                        ("max(1, 2, 3)", 3.0), ("mod(-1, 7)", 6.0)])
def test_constant_value(src, value):
    e = compile_expression(src)
    assert e.is_constant and not e.uses_t
    assert e.value() == pytest.approx(value, rel=1e-15)


def test_value_refuses_time_dependence_and_non_finite():
    with pytest.raises(ExpressionError, match="depends on t"):
        compile_expression("t + 1").value()
    with pytest.raises(ExpressionError, match="not finite"):
        compile_expression("1/0").value()
    with pytest.raises(ExpressionError, match="not finite"):
        compile_expression("sqrt(-1)").value()


def test_non_finite_names_first_bad_time():
    with pytest.raises(ExpressionError) as info:
        compile_expression("1/(t - 3)").evaluate(np.arange(0.0, 10.0))
    assert "at t = 3" in str(info.value) and "inf" in str(info.value)
    with pytest.raises(ExpressionError, match=r"nan\) at t = -2"):
        compile_expression("log(t)").evaluate(np.array([1.0, -2.0, -3.0]))
    with pytest.raises(ExpressionError, match="at t = 800"):
        compile_expression("exp(t)").evaluate(np.array([1.0, 800.0]))


def test_definitions_by_name_and_by_call():
    defs, errors = compile_definitions({"T12": "0.8 + 0.5*sin(t/10)*cos(t/5)",
                                        "k212": "4*(mod(t, 7) <= 6)",
                                        "twice": "2*T12", "shifted": "twice(t - 1) + k212(t/2)",
                                        "gain": "6", "g2": "gain(t - 100) + gain"})
    assert errors == {}
    t = np.linspace(0, 100, 1001)
    T12 = 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)
    np.testing.assert_allclose(compile_expression("T12 + 0.2", definitions=defs).evaluate(t), T12 + 0.2)
    k = compile_expression("k212(t - 2.6)", definitions=defs).evaluate(t)
    np.testing.assert_array_equal(k, np.where(np.mod(t - 2.6, 7) <= 6, 4.0, 0.0))
    s = compile_expression("shifted", definitions=defs).evaluate(t)
    ref = 2 * (0.8 + 0.5 * np.sin((t - 1) / 10) * np.cos((t - 1) / 5)) + 4 * (np.mod(t / 2, 7) <= 6)
    np.testing.assert_allclose(s, ref, rtol=1e-15)
    g = compile_expression("g2", definitions=defs)
    assert g.is_constant and g.value() == 12.0
    assert defs["k212"].evaluate(np.array([6.0, 6.5, 13.0])).tolist() == [4.0, 0.0, 4.0]


def test_locals_scalars_and_arrays():
    e = compile_expression("k_j/100 + i*10 + j", local_names=("i", "j", "k_j"))
    assert e.names == {"i", "j", "k_j"}
    out = e.evaluate(np.zeros(3), i=2.0, j=3.0, k_j=np.array([0.0, 4.0, 100.0]))
    np.testing.assert_allclose(out, [23.0, 23.04, 24.0])
    with pytest.raises(ExpressionError, match="missing value for 'k_j'"):
        e.evaluate(np.zeros(3), i=1.0, j=2.0)
    c = compile_expression("i + j", local_names=("i", "j"))
    assert not c.uses_t and not c.is_constant and c.value(i=1, j=2) == 3.0


def test_constant_folding_compiles_once_evaluates_many():
    e = compile_expression("sin(pi/2)*t + 2**10")
    t = np.arange(5.0)
    for _ in range(3):
        np.testing.assert_allclose(e.evaluate(t), t + 1024)
    assert e.source == "sin(pi/2)*t + 2**10"


def test_multiline_and_whitespace_sources():
    assert compile_expression("  1 +\n  2*t").evaluate(np.array([1.0])).tolist() == [3.0]
    assert compile_expression("\t(1 +\n 2)").value() == 3.0


def test_equality_hash_pickle():
    defs, _ = compile_definitions({"T12": "0.8 + t"})
    a = compile_expression("T12(t - 1)", definitions=defs)
    b = compile_expression("T12(t - 1)", definitions=compile_definitions({"T12": "0.8 + t"})[0])
    c = compile_expression("T12(t - 1)", definitions=compile_definitions({"T12": "0.9 + t"})[0])
    assert a == b and hash(a) == hash(b) and a != c
    r = pickle.loads(pickle.dumps(a))
    assert r == a and r.evaluate(np.array([2.0])).tolist() == [1.8]
    assert repr(a) == "Expression('T12(t - 1)')"
