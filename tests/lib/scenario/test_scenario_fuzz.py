"""Property tests: for any input the loader returns a Scenario or raises ScenarioError,
never anything else (and never an "internal error" problem)."""
import copy
import os

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm_fmu.scenario import Scenario, ScenarioError, load_scenario
from swarm_fmu.scenario.expressions import ExpressionError, compile_definitions, compile_expression



def budget(n):
    """Settings for n examples (scaled by $SCENARIO_FUZZ_SCALE for long local campaigns)."""
    scale = float(os.environ.get("SCENARIO_FUZZ_SCALE", "1"))
    return settings(max_examples=max(1, int(n * scale)), deadline=None,
                    suppress_health_check=list(HealthCheck))


FAST = budget(80)

TOKENS = ["name", "satellites", "controller", "network", "links", "simulation", "reference",
          "t_end", "h", "J0", "extends", "topology", "kind", "ring", ":", ": ", " ", "  ", "\n",
          "- ", "[", "]", "{", "}", ",", "&a ", "*a", "!!python/object/apply:os.system ", "!!binary ",
          "<<: ", "? ", "'", '"', "#", "|", ">", "---\n", "0.5", "-1", "1e3", ".inf", ".nan", "null",
          "true", "t", "sin(t)", "k_j", "__import__", "sat1", "\t", "\x00", "é", "\ufeff"]


def check_outcome(path, overrides=()):
    try:
        sc = load_scenario(path, overrides)
    except ScenarioError as exc:
        assert exc.problems
        for p in exc.problems:
            text = str(p)
            assert "internal error" not in text, text
            assert p.line >= 1 and p.column >= 1 and p.file
        return None
    assert isinstance(sc, Scenario)
    return sc


@FAST
@given(st.lists(st.sampled_from(TOKENS), max_size=60).map("".join))
def test_random_yamlish_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fz") / "s.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check_outcome(path)


@FAST
@given(st.text(max_size=300))
def test_random_unicode_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fz") / "s.yaml"
    path.write_bytes(text.encode("utf-8", errors="replace"))
    check_outcome(path)


def _paper_doc(paper_path):
    doc = yaml.safe_load(paper_path.read_text())
    doc["simulation"]["t_end"] = 10  # a smaller grid keeps each example fast
    return doc


VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 6, 10 ** 6), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["auto", "t", "5/7", "k_j/100", "T12 - 0.1", "k212(t - 1)", "sat1", "sat9", "ring",
                     "log(t)", "1/0", "2**10**10", "().__class__", "x", "", "fsm", "null", "[1", "pi/2"]),
    st.lists(st.integers(-3, 3), max_size=4),
    st.lists(st.lists(st.floats(-20, 20), min_size=3, max_size=3), min_size=3, max_size=3),
    st.dictionaries(st.sampled_from(["scale", "kind", "a", "name", "x"]), st.integers(-2, 2), max_size=2),
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            yield from _paths(v, prefix + (k,))


def _mutate(doc, path, action, value):
    if not path:
        return value if action == "replace" else doc
    parent = doc
    for seg in path[:-1]:
        parent = parent[seg]
    last = path[-1]
    if action == "delete":
        del parent[last]
    elif action == "replace":
        parent[last] = value
    elif isinstance(parent, dict):
        parent[f"{last}_x"] = value
    return doc


@budget(120)
@given(data=st.data())
def test_structural_mutations_of_paper(paper_path, tmp_path_factory, data):
    doc = _paper_doc(paper_path)
    all_paths = list(_paths(doc))
    for _ in range(data.draw(st.integers(1, 3))):
        all_paths = list(_paths(doc)) if isinstance(doc, (dict, list)) else [()]
        path = data.draw(st.sampled_from(all_paths))
        action = data.draw(st.sampled_from(["replace", "delete", "add"]))
        doc = _mutate(copy.deepcopy(doc), path, action, data.draw(VALUES))
    path = tmp_path_factory.mktemp("fz") / "s.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))
    check_outcome(path)


@budget(60)
@given(data=st.data())
def test_textual_mutations_of_paper(paper_path, tmp_path_factory, data):
    lines = paper_path.read_text().replace("t_end: 100 ", "t_end: 10  ").splitlines(keepends=True)
    for _ in range(data.draw(st.integers(1, 3))):
        k = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["drop", "dup", "insert", "cut"]))
        if op == "drop":
            del lines[k]
        elif op == "dup":
            lines.insert(k, lines[k])
        elif op == "insert":
            lines.insert(k, data.draw(st.lists(st.sampled_from(TOKENS), max_size=8).map("".join)) + "\n")
        else:
            cut = data.draw(st.integers(0, max(0, len(lines[k]) - 1)))
            lines[k] = lines[k][:cut] + "\n"
    path = tmp_path_factory.mktemp("fz") / "s.yaml"
    path.write_text("".join(lines))
    check_outcome(path)


KEYS = st.sampled_from(["simulation", "t_end", "h", "controller", "a", "alpha", "u_max", "satellites",
                        "sat1", "sat9", "0", "7", "name", "network", "links", "delay", "J0", "", "x"])


@budget(60)
@given(st.lists(st.tuples(st.lists(KEYS, min_size=0, max_size=4).map(".".join),
                          st.sampled_from(["=", "", "=="]),
                          st.sampled_from(["20", "null", "[0,0,0]", "{a: 1}", "-1", "'x'", "[1", "!!binary x",
                                           "t", "1/0", "", "&a [*a]"])).map("".join), max_size=3))
def test_random_overrides(paper_path, overrides):
    check_outcome(paper_path, ["simulation.t_end=10", *overrides])


@FAST
@given(st.lists(st.sampled_from(["t", "1", "2.5", "pi", "e", "+", "-", "*", "/", "**", "%", "(", ")", ",",
                                 "sin", "mod", "min", "where", "<", "==", "and", "not", " ", "k212", "T",
                                 "[", "]", ".", "lambda", ":", "'", "x", "1e308", "i"]),
                max_size=25).map("".join))
def test_expressions_fail_only_with_expression_error(src):
    defs, _ = compile_definitions({"T": "0.8 + 0.1*t", "k212": "4*(mod(t, 7) <= 6)"})
    try:
        e = compile_expression(src, definitions=defs, local_names=("i",))
        out = e.evaluate(np.linspace(-5, 5, 11), i=2.0)
    except ExpressionError as exc:
        assert str(exc)
        return
    assert out.shape == (11,) and out.dtype == np.float64 and np.isfinite(out).all()


@FAST
@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.sampled_from(["+", "-", "*", "/", "%", "<", ">="]))
def test_binary_operators_match_python_floats(a, b, op):
    with np.errstate(all="ignore"):
        ref = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide, "%": np.mod,
               "<": np.less, ">=": np.greater_equal}[op](np.float64(a), np.float64(b))
    try:
        got = compile_expression(f"({a!r}) {op} ({b!r})").value()
    except ExpressionError as exc:
        assert not np.isfinite(ref) and "not finite" in str(exc)
        return
    assert got == float(ref)
    if op in "+-*<>=":
        python = {"+": a + b, "-": a - b, "*": a * b, "<": float(a < b), ">=": float(a >= b)}[op]
        assert got == python
    elif op == "%":
        assert got == pytest.approx(a % b, rel=1e-12, abs=1e-12 * abs(b))
