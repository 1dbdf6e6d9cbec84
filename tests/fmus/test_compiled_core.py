"""The compiled core (fmus/compiled_core.py) against the pure-Python core it is compiled from.

The pure-Python swarm_fmu.core is the oracle: every compiled function must return the same
floats, bit for bit (compared through repr, which tells -0.0 from 0.0 and keeps nan), on random
and on edge-case inputs, and the engines must give bit-identical runs with either core.
"""
import math
import random
import subprocess
import sys

import pytest

from swarm_fmu_fmus import compiled_core

pytestmark = pytest.mark.skipif(compiled_core.key() == "pure", reason="Cython is not installed")


@pytest.fixture(scope="module")
def cores():
    folder = compiled_core.build()
    assert folder is not None, "the core did not compile (Cython and cc are both here)"
    fast, pure = compiled_core.modules(folder), compiled_core.modules(None)
    assert fast.compiled and not pure.compiled
    return fast, pure


def bits(x):
    """A float tree as text that tells every bit apart (-0.0, nan, the last digit)."""
    if isinstance(x, float):
        return x.hex() if not math.isnan(x) else "nan"
    if isinstance(x, tuple):
        return "(" + ",".join(bits(v) for v in x) + ")"
    return repr(x)


def outcome(f, *args):
    try:
        return bits(f(*args))
    except Exception as e:            # the same exception where Python raises one
        return f"raises {type(e).__name__}"


EDGE = [0.0, -0.0, 1.0, -1.0, 1e-300, -5e-324, 0.999999999, 1.0000001, 1e-9, 3.0, -7.5, 1e30, 1e160]


def vec(rng):
    if rng.random() < 0.2:
        return tuple(rng.choice(EDGE) for _ in range(3))
    scale = rng.choice([1e-6, 0.1, 1.0, 2.0, 50.0])
    return tuple(rng.uniform(-scale, scale) for _ in range(3))


def test_the_hot_modules_are_extension_modules(cores):
    fast, _ = cores
    for name in compiled_core.COMPILED:
        assert not getattr(fast, name).__file__.endswith(".py"), name


def test_compiled_with_optimisation_and_without_rewritten_arithmetic():
    """The flags the build used (recorded beside it): the interpreter's -O level kept (setuptools
    replaces it by $CFLAGS otherwise), no builtin pow/x*x rewrite, no fused multiply-add."""
    rec = (compiled_core.build() / compiled_core.OK_FILE).read_text()
    flags = rec.split("cflags=", 1)[1].split()
    assert any(f in ("-O2", "-O3") for f in flags) and "-O0" not in flags
    assert "-fno-builtin" in flags and "-ffp-contract=off" in flags


@pytest.mark.parametrize("name", ["norm2", "shadow", "principal_angle", "dcm", "relative", "G_times",
                                  "Ginv_times", "Gdot_times"])
def test_mrp_functions_bit_identical(cores, name):
    fast, pure = cores
    f, g = getattr(fast.mrp, name), getattr(pure.mrp, name)
    nargs = g.__code__.co_argcount
    rng = random.Random(name)
    for _ in range(3000):
        args = [vec(rng) for _ in range(nargs)]
        assert outcome(f, *args) == outcome(g, *args), (name, args)


def test_sliding_and_switch_bit_identical(cores):
    fast, pure = cores
    rng = random.Random(2)
    for _ in range(5000):
        x = rng.choice(EDGE + [rng.uniform(-2, 2), rng.uniform(-1e-3, 1e-3)])
        al, ep = rng.uniform(0.51, 0.99), rng.choice([1e-3, 1e-2, 0.1])
        assert outcome(fast.sliding.sig_dsig, x, al, ep) == outcome(pure.sliding.sig_dsig, x, al, ep)
        w = rng.choice([0.0, 0.01, 0.5])
        assert outcome(fast.control._switch, x, w) == outcome(pure.control._switch, x, w)


def _params(ns, rng):
    J = tuple(tuple((rng.uniform(20, 60) if i == j else rng.uniform(-2, 2)) for j in range(3)) for i in range(3))
    J = tuple(tuple(0.5 * (J[i][j] + J[j][i]) for j in range(3)) for i in range(3))
    kind = rng.choice(["fsm", "lsm", "tsm"])
    m = ns.sliding.Manifold(kind, rng.uniform(0.1, 2), rng.uniform(0.1, 2), rng.uniform(0.55, 0.95), 1e-3)
    return J, ns.control.ControlParams(J, m, rng.uniform(0, 0.5), rng.choice([None, 1.0, 10.0]),
                                       rng.choice([0.0, 0.01]))


def on_both(cores, case, seeds=1500):
    """case(ns, rng) -> text, run on the compiled and the pure core with the same random draws."""
    for seed in range(seeds):
        outs = []
        for ns in cores:
            try:
                outs.append(case(ns, random.Random(seed)))
            except Exception as e:
                outs.append(f"raises {type(e).__name__}")
        assert outs[0] == outs[1], seed


def test_control_law_bit_identical(cores):
    def case(ns, rng):
        _, p = _params(ns, rng)
        a = [vec(rng) for _ in range(5)]
        K, S, Phi = rng.uniform(0, 3), vec(rng), rng.uniform(0, 2)
        tr = ns.control.tracking(p, *a)
        return bits(tuple(tr)) + bits(ns.control.torque(p, tr, K, S, Phi))
    on_both(cores, case)


def test_rigid_body_and_reference_bit_identical(cores):
    def case(ns, rng):
        J, _ = _params(ns, rng)
        body = ns.rigid_body.Body.from_inertia(J)
        s, w, u = vec(rng), vec(rng), vec(rng)
        h, n = rng.choice([0.01, 0.1, 1e-4]), rng.choice([1, 3])
        motion = ns.reference.ReferenceMotion(vec(rng), (rng.uniform(5, 50),) * 3, vec(rng))
        return (outcome(ns.rigid_body.propagate, body, s, w, u, h, n)
                + outcome(ns.rigid_body.derivatives, body, s, w, u)
                + outcome(ns.reference.propagate, motion, s, rng.uniform(0, 100), h, n))
    on_both(cores, case)


def test_direct_engine_bit_identical_with_either_core(cores):
    from swarm_fmu.network.make import make_network
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.plant_direct import DirectPlant
    from pathlib import Path
    sc = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "paper.yaml", ["simulation.t_end=5"])
    runs = []
    for folder in (compiled_core.build(), None):
        rows = []
        plant = DirectPlant(sc, core=folder)
        run(sc, plant, make_network(sc), [lambda k, t, p, n, s: rows.append(bits(tuple(tuple(x) for x in p.x + p.out)))])
        runs.append(rows)
    assert len(runs[0]) == 501 and runs[0] == runs[1]


def test_fmus_carry_and_run_the_compiled_core(fmu_dir):
    """The controller FMU holds the extension modules next to the .py files, and a Python host
    that loads it imports the compiled ones."""
    import zipfile
    names = zipfile.ZipFile(fmu_dir / "AttitudeController.fmu").namelist()
    ext = [n for n in names if "/core/" in n and n.endswith(".so")]
    assert sorted(n.rsplit("/", 1)[1].split(".")[0] for n in ext) == sorted(compiled_core.COMPILED)
    code = (
        "import sys, fmpy\n"
        f"fmpy.simulate_fmu({str(fmu_dir / 'AttitudeController.fmu')!r}, stop_time=0.02, step_size=0.01)\n"
        "m = [k for k in sys.modules if k.endswith('.core.control') and k.startswith('swarm_fmu_AttitudeController')]\n"
        "print(sys.modules[m[0]].__file__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith(".so")


def test_pure_core_when_asked(monkeypatch, capsys):
    monkeypatch.setenv(compiled_core.PURE_ENV, "1")
    monkeypatch.setattr(compiled_core, "_notified", False)
    assert compiled_core.key() == "pure"
    assert compiled_core.build() is None
    assert capsys.readouterr().err.count("pure-Python core") == 1
    assert not compiled_core.modules().compiled


def test_the_one_known_difference_overflow_in_power(cores):
    """Python's float power raises OverflowError where the result overflows; C's pow returns inf
    and carries on. Only reachable far outside the short set (|sigma| > 1e77 here)."""
    fast, pure = cores
    s = (1.2e77, 0.0, 0.0)
    assert fast.mrp.dcm(s)[0] == (1.0, 0.0, 0.0)
    with pytest.raises(OverflowError):
        pure.mrp.dcm(s)


def test_no_compiler_means_the_pure_core_and_one_notice(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(compiled_core, "_notified", False)
    assert compiled_core.build(cache=tmp_path) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiling the core failed" in err and "pure-Python core" in err
    assert not (tmp_path / "core" / compiled_core.key()).exists()


def test_a_cache_that_cannot_be_written_means_the_pure_core(monkeypatch, capsys, tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    monkeypatch.setattr(compiled_core, "_notified", False)
    assert compiled_core.build(cache=blocked / "cache") is None
    assert "pure-Python core" in capsys.readouterr().err
