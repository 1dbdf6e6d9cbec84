"""Bad input that used to crash, hang or eat memory (issue 13, classes 1-3, 5, 8): generated
inputs of each class are refused with exit 2 and a `file:line:col key: message` line, by the
loader running in a child process under RLIMIT_AS = 500 MB and RLIMIT_CPU = 5 s, within 5 s
of wall time. The child runs what `swarm-run --check` runs: load_or_report, never a
simulation.

SCENARIO_FUZZ_SCALE=10 runs ten times the examples (a longer local campaign)."""
import json
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REPO = Path(__file__).resolve().parents[3]
PAPER = (REPO / "scenarios" / "paper.yaml").read_text()
MB = 1 << 20
MEMORY_MB, CPU_S, WALL_S = 500, 5, 5.0

# the child: limits are set before exec (preexec_fn), so they cover the interpreter too
CHILD = """
import json, resource, sys
from swarm_fmu.scenario.loader import load_or_report
sc = load_or_report(sys.argv[1], json.loads(sys.argv[2]), "check")
print(json.dumps({"maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
sys.exit(2 if sc is None else 0)
"""
# file:line:col key: message (the key is everything up to the next ": "; a problem about the
# file as a whole, e.g. a byte that is not UTF-8, has none)
LINE = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<col>\d+): (?:(?P<key>[^ ]+): )?(?P<msg>.+)$")


def _limits():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_MB * MB, MEMORY_MB * MB))
    resource.setrlimit(resource.RLIMIT_CPU, (CPU_S, CPU_S))


def run_loader(path, overrides=()):
    """(exit code, problem lines, child's max RSS in MB, wall seconds) of load_or_report."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", CHILD, str(path), json.dumps(list(overrides))],
                          capture_output=True, text=True, preexec_fn=_limits, env=env, timeout=60)
    wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stderr.splitlines() if not ln.startswith(("warning:", "check:"))]
    rss = json.loads(proc.stdout.strip().splitlines()[-1])["maxrss_mb"] if proc.stdout.strip() else None
    return proc.returncode, lines, rss, wall


def assert_refused(path, overrides=(), key=None, fragment=None):
    """Exit 2 in time and memory, every problem line `file:line:col key: message`, one of them
    at ``key`` (a prefix of its key path) containing ``fragment``."""
    rc, lines, rss, wall = run_loader(path, overrides)
    text = "\n".join(lines)[:3000]
    assert rc == 2, f"exit {rc} (a negative code is a signal: -24 = CPU limit, -11 = crash)\n{text}"
    assert wall < WALL_S, f"{wall:.1f} s\n{text}"
    assert rss is not None and rss < MEMORY_MB
    assert lines, "no problem printed"
    parsed = [LINE.match(ln) for ln in lines]
    assert all(parsed), text
    assert not any("internal error" in ln for ln in lines), text
    if key is not None:
        hits = [m for m in parsed if (m["key"] or "").startswith(key) and (fragment is None or fragment in m["msg"])]
        assert hits, f"nothing at {key!r} with {fragment!r}:\n{text}"
    for m in parsed:
        assert len(m.group(0)) < 2000, "a problem line echoes too much"
    return parsed


def budget(n):
    scale = float(os.environ.get("SCENARIO_FUZZ_SCALE", "1"))
    return settings(max_examples=max(1, int(n * scale)), deadline=None, derandomize=scale == 1,
                    suppress_health_check=list(HealthCheck))


def scenario(tmp, text, name="s.yaml"):
    tmp.mkdir(parents=True, exist_ok=True)
    p = tmp / name
    p.write_text(text, encoding="utf-8")
    return p


def with_key(text, section, line):
    """``text`` with ``line`` added under the top-level ``section:`` (which must exist)."""
    return text.replace(f"\n{section}:\n", f"\n{section}:\n{line}\n", 1)


# ---- class 1: deep nesting in files, extends targets and --set values ------------------------

def nested(kind, depth, closed):
    if kind == "flow-seq":
        return "[" * depth + ("]" * depth if closed else "")
    if kind == "flow-map":
        return "{a: " * depth + ("1" + "}" * depth if closed else "")
    if kind == "block-seq":
        return "- " * depth + "x"
    return "[{a: " * (depth // 2) + ("1" + "}]" * (depth // 2) if closed else "")


NESTING = st.tuples(st.sampled_from(["flow-seq", "flow-map", "block-seq", "mixed"]),
                    st.one_of(st.integers(66, 400), st.integers(400, 200_000)), st.booleans())


@budget(12)
@given(NESTING, st.sampled_from(["file", "extends", "set"]))
def test_deep_nesting_is_refused(tmp_path_factory, spec, where):
    kind, depth, closed = spec
    tmp = tmp_path_factory.mktemp("deep")
    value = nested(kind, depth, closed)
    if where == "file":
        body = f"x_deep:\n  {value}\n" if kind == "block-seq" else f"x_deep: {value}\n"
        assert_refused(scenario(tmp, PAPER + body), key="x_deep", fragment="too deep")
    elif where == "extends":
        body = f"name: base\nsatellite_defaults:\n  {value}\n" if kind == "block-seq" else \
            f"name: base\nsatellite_defaults: {value}\n"
        scenario(tmp, body, "base.yaml")
        parsed = assert_refused(scenario(tmp, "extends: base.yaml\n" + PAPER), key="extends",
                                fragment="too deep")
        assert all(m["file"].endswith("s.yaml") for m in parsed)
    else:
        assert_refused(scenario(tmp, PAPER), [f"controller.a={value}"], key="controller.a",
                       fragment="too deep")


# ---- class 2: chained definitions ------------------------------------------------------------

CHAINS = {
    # memoised: each definition evaluated once per grid, so these load (fast)
    "plain": ("d{k} + d{k}", 0),
    "plain3": ("d{k} * 0.5 + d{k} * 0.25 + d{k} * 0.25", 0),
    # every call d(x) is a new grid: exponential, refused by the expanded-size cap
    "calls": ("d{k}(t) + d{k}(t + 1)", 2),
    "calls-scaled": ("d{k}(t * 0.5) + d{k}(t * 0.25)", 2),
    "calls-const": ("d{k}(t) + d{k}(1) + d{k}(2)", 2),
}


@budget(10)
@given(st.sampled_from(sorted(CHAINS)), st.integers(20, 90))
def test_chained_definitions(tmp_path_factory, form, n):
    template, want = CHAINS[form]
    defs = "\n".join(["    d0: sin(t)"] + [f"    d{k + 1}: {template.format(k=k)}" for k in range(n)])
    text = PAPER.replace("  definitions:\n", "  definitions:\n" + defs + "\n", 1)
    text = text.replace("    k_i: 6 ", f"    k_i: 6 + 0*d{n}", 1)
    path = scenario(tmp_path_factory.mktemp("chain"), text)
    if want == 0:   # loads, fast; or, past ~65 levels, refused for its expanded depth
        rc, lines, rss, wall = run_loader(path)
        assert wall < WALL_S and rss < MEMORY_MB
        if rc != 0:
            assert_refused(path, fragment="nested too deeply with its definitions expanded",
                           key="network.")
            assert form != "plain" or n > 60    # the 60-deep chain loads
    else:
        assert_refused(path, key="network.definitions.d", fragment="too large with its definitions")


# ---- class 3: alias amplification, huge grids, widths in generated names ---------------------

@budget(10)
@given(st.integers(1_000, 200_000), st.integers(0, 3), st.sampled_from(["top", "sweep"]))
def test_alias_amplification_is_refused_before_expansion(tmp_path_factory, size, levels, where):
    # a string of `size` characters, aliased 9 times per level for `levels` levels, then aliased
    # often enough to pass the limits many times over if it were expanded
    lines = [f"s0: &s0 {'x' * size}"]
    for k in range(1, levels + 1):
        lines.append(f"s{k}: &s{k} [{', '.join([f'*s{k - 1}'] * 9)}]")
    times = max(2, min(100_000, 64 * MB // (size * 9 ** levels) + 2))
    uses = "[" + ", ".join([f"*s{levels}"] * times) + "]"
    anchors = "x_anchors:\n" + "".join(f"  {ln}\n" for ln in lines)
    body = f"x_uses: {uses}\n" if where == "top" else f"sweep:\n  grid:\n    controller.a: {uses}\n"
    path = scenario(tmp_path_factory.mktemp("alias"), anchors + PAPER + body)
    assert path.stat().st_size <= 1 << 20
    parsed = assert_refused(path)
    assert any((m["key"] or "").startswith(("x_", "sweep")) and "after alias expansion" in m["msg"] for m in parsed)


def test_billion_laughs_in_a_set_value(tmp_path):
    lol = "[&a [lol, lol, lol, lol, lol, lol, lol, lol, lol], " + ", ".join(
        f"&{chr(98 + k)} [{', '.join([f'*{chr(97 + k)}'] * 9)}]" for k in range(8)) + "]"
    assert_refused(scenario(tmp_path, PAPER), [f"description={lol}"], key="description",
                   fragment="after alias expansion")


GRID_PATHS = [f"satellites.sat{j}.controller.{k}" for j in range(1, 5)
              for k in ("a", "b", "eps", "boundary_layer", "u_max", "alpha")]


@budget(10)
@given(st.lists(st.integers(2, 40), min_size=2, max_size=12), st.integers(1, 10 ** 6))
def test_huge_grids_are_refused_before_the_product(tmp_path_factory, sizes, runs):
    import math
    while math.prod(sizes) * runs <= 10 ** 6:
        sizes = sizes + [40]                                 # make it too large
    axes = "".join(f"    {path}: [{', '.join(str(1 + v / 100) for v in range(n))}]\n"
                   for path, n in zip(GRID_PATHS, sizes))
    text = PAPER + f"sweep:\n  runs: {runs}\n  grid:\n{axes}"
    assert_refused(scenario(tmp_path_factory.mktemp("grid"), text), key="sweep", fragment="too many")


NAME_PATTERNS = st.one_of(
    st.integers(65, 10 ** 9).map(lambda w: f"s{{i:>{w}}}"),
    st.integers(65, 10 ** 9).map(lambda w: f"s{{i:0{w}d}}"),
    st.sampled_from(["{i.__class__}", "{i.__class__.__mro__}", "{i!r}", "{i!s}", "{0}", "{}", "{j}",
                     "{i:{i}}", "{i[0]}", "s{i:x}", "{i:,}", "{", "}", "{i:>9999999999999999999}"]),
    st.integers(64, 100_000).map(lambda n: "s" * n + "{i}"),
)


@budget(12)
@given(NAME_PATTERNS, st.integers(1, 1000))
def test_generated_name_patterns_are_limited(tmp_path_factory, pattern, count):
    sat = ("  generate:\n    count: %d\n    name: %s\n    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]\n"
           "    sigma0: [0, 0, 0]\n    omega0: [0, 0, 0]\n" % (count, json.dumps(pattern)))
    head, rest = PAPER.split("\nsatellites:\n", 1)
    rest = rest[rest.index("\n\n"):]
    text = head + "\nsatellites:\n" + sat + rest.split("\nnetwork:")[0] + "\nsimulation:" + \
        rest.split("\nsimulation:")[1]
    assert_refused(scenario(tmp_path_factory.mktemp("gen"), text), key="satellites.generate.name")


def test_generated_template_size_is_checked_before_expansion(tmp_path):
    big = "[" + ", ".join(["0.1"] * 400) + "]"
    sat = ("  generate:\n    count: 1000\n    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]\n"
           f"    sigma0: [0, 0, 0]\n    omega0: [0, 0, 0]\n    disturbance: {{cycle: [{big}, {big}]}}\n")
    head, rest = PAPER.split("\nsatellites:\n", 1)
    rest = rest[rest.index("\n\n"):]
    text = head + "\nsatellites:\n" + sat + rest.split("\nnetwork:")[0] + "\nsimulation:" + \
        rest.split("\nsimulation:")[1]
    assert_refused(scenario(tmp_path, text), key="satellites.generate.count", fragment="too large")


# ---- class 5: YAML 1.1 dates, timestamps, base-60 and octal numbers -------------------------

IMPLICIT = st.one_of(
    st.dates().map(lambda d: d.isoformat()),
    st.datetimes().map(lambda d: d.isoformat(sep=" ")),
    st.datetimes().map(lambda d: d.isoformat() + "Z"),
    st.tuples(st.integers(1, 999), st.integers(0, 59)).map(lambda p: f"{p[0]}:{p[1]:02d}"),
    st.integers(1, 7777).map(lambda n: f"0{n:o}"),
)
NUMBER_KEYS = [("simulation", "  t_end: {}", "simulation.t_end"), ("simulation", "  h: {}", "simulation.h"),
               ("controller", "  a: {}", "controller.a"), ("controller", "  eps: {}", "controller.eps"),
               ("simulation", "  seed: {}", "simulation.seed")]


@budget(15)
@given(IMPLICIT, st.sampled_from(NUMBER_KEYS), st.booleans())
def test_yaml_dates_are_not_numbers(tmp_path_factory, value, where, by_set):
    section, line, key = where
    tmp = tmp_path_factory.mktemp("ts")
    if by_set:
        parsed = assert_refused(scenario(tmp, PAPER), [f"{key}={value}"], key=key)
    else:
        field = line.split(":")[0].strip()
        text = re.sub(rf"(?m)^  {field}: .*$", line.format(value), PAPER, count=1) \
            if re.search(rf"(?m)^  {field}: ", PAPER) else with_key(PAPER, section, line.format(value))
        parsed = assert_refused(scenario(tmp, text), key=key)
    assert any("YAML" in m["msg"] for m in parsed if m["key"] == key)


def test_yaml_date_in_a_link_expression(tmp_path):
    text = PAPER.replace("delay: T12,       k_j: k212}", "delay: 2001-12-14, k_j: k212}")
    assert_refused(scenario(tmp_path, text), key="network.links.0.delay", fragment="a YAML date")


# ---- class 8: messages ----------------------------------------------------------------------

def test_extends_target_that_is_not_a_scenario(tmp_path):
    for target in ("/etc/passwd", "/etc/hostname", "/bin/sh"):
        if not os.path.exists(target):
            continue
        content = open(target, "rb").read(4096).decode("latin-1")
        parsed = assert_refused(scenario(tmp_path, f"name: x\nextends: {target}\n" + PAPER.split("\n", 6)[6]),
                                key="extends")
        m = [m for m in parsed if m["key"] == "extends"][0]
        assert m["file"].endswith("s.yaml") and m["line"] == "2" and "is not a scenario" in m["msg"]
        for word in re.findall(r"[A-Za-z0-9_/]{6,}", content)[:50]:
            assert word not in m["msg"].replace(target, ""), word


def test_non_utf8_input_is_located(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_bytes(PAPER.encode().replace(b"name: paper", b"name: pap\xe9r\xff", 1))
    parsed = assert_refused(p, key=None)
    line = PAPER.splitlines().index("name: paper") + 1
    assert (parsed[0]["line"], parsed[0]["col"]) == (str(line), "10") and "not UTF-8" in parsed[0]["msg"]


def test_long_literal_is_not_echoed(tmp_path):
    for value in ("1" * 10_000, "9" * 5000 + ".5", "'" + "1" * 900 + "'"):
        parsed = assert_refused(scenario(tmp_path, PAPER.replace("t_end: 100 ", f"t_end: {value}", 1)),
                                key="simulation.t_end")
        assert all("1" * 100 not in m.group(0) and "9" * 100 not in m.group(0) for m in parsed)
    parsed = assert_refused(scenario(tmp_path, PAPER), ["simulation.t_end=" + "7" * 10_000],
                            key="simulation.t_end")
    assert all("7" * 100 not in m.group(0) for m in parsed)


@pytest.mark.parametrize("key, shown", [("simul\u0430tion", "simul\\u0430tion"),
                                        ("simu\u200blation", "simu\\u200blation"),
                                        ("simulation\u202e", "simulation\\u202e"),
                                        ("\x1b[2Jsim", None)])
def test_lookalike_and_invisible_keys_are_escaped(tmp_path, key, shown):
    text = PAPER.replace("\nsimulation:\n", f"\n{json.dumps(key)}:\n  t_end: 1\nsimulation:\n", 1)
    parsed = assert_refused(scenario(tmp_path, text))
    line = [m.group(0) for m in parsed if "unknown key" in m["msg"]][0]
    assert line.isascii() and line.isprintable(), line
    if shown:
        assert f"{shown}: unknown key '{shown}'" in line


# ---- class 4 (up front): what cannot be run is refused ---------------------------------------

@pytest.mark.parametrize("edit, key", [
    ("  substeps: 1 ", "  substeps: 1000000"), ("  h: 0.01 ", "  h: 1.0e-9"),
    ("  tolerances_deg: [1, 0.1, 0.01]", "  tolerances_deg: [" + ", ".join(["1"] * 100) + "]"),
])
def test_what_cannot_be_run_is_refused_up_front(tmp_path, edit, key):
    assert edit in PAPER
    parsed = assert_refused(scenario(tmp_path, PAPER.replace(edit, key, 1)), key="simulation")
    assert any("too many" in m["msg"] for m in parsed)


def test_ten_million_steps_are_accepted_by_the_loader(tmp_path):
    rc, lines, rss, wall = run_loader(scenario(tmp_path, PAPER), ["simulation.t_end=100000"])
    assert rc == 0 and wall < 2 * WALL_S and rss < MEMORY_MB, "\n".join(lines)[:2000]
