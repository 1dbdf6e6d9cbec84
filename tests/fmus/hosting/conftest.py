"""The hosting matrix: fixtures and helpers (handed out as fixtures: tests are imported with
--import-mode=importlib). Every host runs in a subprocess, so a crash fails its cell only.

Each FMU gets a probe: a few Real inputs set before initialization, 10 steps of 0.01 s, a few
Real outputs read. Every cell must give the values of the FMU run alone through fmpy's FMU2Slave.
"""
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from itertools import permutations
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from swarm_fmu_fmus.build import HERE as FMUS, SCRIPTS, BASE, base_files, fmu_paths

HERE = Path(__file__).resolve().parent
DRIVE = HERE / "drive.py"
PROBES = {"SatelliteDynamics": ({"torque_B[1]": 0.1}, ["omega_BN_B[1]", "sigma_BN[1]", "omega_BN_B[2]"]),
          "AttitudeReference": ({}, ["sigma_RN[1]", "sigma_RN[2]", "omega_RN_R[3]"]),
          "AttitudeController": ({"sigma_BN[1]": 0.1, "omega_BN_B[2]": 0.05},
                                 ["torque_cmd_B[1]", "torque_cmd_B[2]", "s[1]"])}
MODELS = list(PROBES)
#: the variant build: SatelliteDynamics taking two steps per doStep (so it is told apart)
VARIANT = '''

class SatelliteDynamics(SatelliteDynamics):     # hosting-test variant: two steps per doStep
    def step(self, t, h):
        if super().step(t, h) is False:
            return False
        return super().step(t + h, h)
'''
#: what the probe reads from the dynamics: J = 1, 0.1 N.m about x from rest, for 0.1 s
OMEGA_1 = {"base": 0.01, "variant": 0.02}


def python_env(tmp):
    """This environment for a Python host, without PYTHONPATH/LD_PRELOAD/PYTHONHOME; TMPDIR in tmp."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD", "PYTHONHOME")}
    env["TMPDIR"] = str(tmp)
    return env


def plain_env(tmp, **extra):
    """A plain environment, as a user's shell or a tool's menu starts a program."""
    return {"PATH": "/usr/local/bin:/usr/bin:/bin", "HOME": os.environ.get("HOME", str(Path.home())), "LANG": "C.UTF-8",
            "TMPDIR": str(tmp), **extra}


@pytest.fixture(scope="session")
def variant_dir(tmp_path_factory):
    """A second build of the FMUs whose SatelliteDynamics steps twice per doStep."""
    root = tmp_path_factory.mktemp("variant")
    src = root / "src"
    src.mkdir()
    for f in list(SCRIPTS.values()) + [p.name for p in base_files(BASE)]:
        shutil.copy2(FMUS / f, src / f)
    with open(src / SCRIPTS["SatelliteDynamics"], "a") as f:
        f.write(VARIANT)
    out = root / "fmus"
    p = subprocess.run([sys.executable, "-c", "import sys; from swarm_fmu_fmus.build import build_all; "
                        "build_all(sys.argv[1], src_dir=sys.argv[2])", str(out), str(src)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="session")
def builds(fmu_dir, variant_dir):
    """{"base": {model: .fmu}, "variant": {model: .fmu}}."""
    return {"base": fmu_paths(fmu_dir), "variant": fmu_paths(variant_dir)}


@pytest.fixture(scope="session")
def probe(builds):
    """probe(model, build="base", instance=None) -> the drive.py spec of one FMU."""
    def make(model, build="base", instance=None):
        sets, gets = PROBES[model]
        return {"path": str(builds[build][model]), "instance": instance or f"{model}_{build}",
                "model": model, "build": build, "sets": sets, "gets": gets}
    return make


def _skip_reason(host):
    if host in ("libcosim",) and importlib.util.find_spec("libcosimpy") is None:
        return "libcosimpy is not installed (pip install libcosimpy==0.0.6)"
    if host in ("ecospy", "proxyfmu", "ecos-cli"):
        if importlib.util.find_spec("ecospy") is None:
            return "ecospy is not installed (pip install ecospy==0.7.2)"
        if not (Path(sys.prefix) / "lib" / "libtbb.so.12").exists():
            return f"ecospy needs libtbb.so.12 in {sys.prefix}/lib (pip install tbb)"
    return None


def ecos_binary(name, tmp):
    """An executable copy of the ecospy wheel's `name` (shipped without the execute bit)."""
    src = Path(importlib.util.find_spec("ecospy").origin).parent / "binaries" / name
    if not src.is_file():
        pytest.skip(f"the ecospy wheel has no Linux `{name}` at {src}")
    exe = Path(tmp) / "bin" / name
    exe.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, exe)
    exe.chmod(0o755)
    return exe


@pytest.fixture(scope="session")
def drive(tmp_path_factory):
    """drive(host, runs, free=True, env=None) -> (results, completed process): drive.py in a subprocess."""
    def run(host, runs, free=True, env=None, path_prefix=()):
        reason = _skip_reason(host)
        if reason:
            pytest.skip(reason)
        tmp = tmp_path_factory.mktemp(host)
        spec, out = tmp / "spec.json", tmp / "out.json"
        spec.write_text(json.dumps({"runs": runs, "free": free}))
        e = env if env is not None else python_env(tmp)
        if host == "proxyfmu":        # Ecos starts `proxyfmu` from PATH: an executable copy first
            exe = ecos_binary("proxyfmu", tmp)
            e["PATH"] = os.pathsep.join([str(exe.parent), str(Path(sys.executable).parent), e.get("PATH", "")])
        p = subprocess.run([sys.executable, str(DRIVE), host, str(spec), str(out)], capture_output=True, text=True,
                           timeout=120, env=e, cwd=tmp)
        results = json.loads(out.read_text()) if out.exists() else []
        return results, p
    return run


@pytest.fixture(scope="session")
def expected(drive, probe):
    """{(model, build): {output: value}}: each FMU alone in fmpy's FMU2Slave, each in its own process."""
    out = {}
    for model, build in [(m, "base") for m in MODELS] + [("SatelliteDynamics", "variant")]:
        results, p = drive("fmpy-slave", [[probe(model, build)]])
        assert p.returncode == 0, p.stderr[-3000:]
        out[(model, build)] = next(iter(results[0].values()))
    for build, w in OMEGA_1.items():
        assert out[("SatelliteDynamics", build)]["omega_BN_B[1]"] == pytest.approx(w, abs=1e-12)
    return out


@pytest.fixture(scope="session")
def check(expected):
    """check(runs, results, tol) -> asserts every run gave every FMU's expected outputs (a variant
    build of an FMU whose code is that of the base build gives the base's)."""
    def do(runs, results, tol=1e-12):
        assert len(results) == len(runs), f"only {len(results)} of {len(runs)} runs finished"
        for run, res in zip(runs, results):
            for f in run:
                want = expected.get((f["model"], f["build"])) or expected[(f["model"], "base")]
                got = res[f["instance"]]
                for k, v in want.items():
                    assert got[k] == pytest.approx(v, abs=tol, rel=tol), f"{f['instance']}.{k}"
    return do


def every_order():
    """Every order of the three FMUs, one after another, and the whole twice over: each ordered pair
    (A then B) occurs, and every FMU runs again after the others."""
    return [m for _ in range(2) for perm in permutations(MODELS) for m in perm]


@pytest.fixture(scope="session")
def chost(tmp_path_factory):
    """The minimal C host (chost.c), compiled with the system C compiler; its path."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    import fmpy
    out = tmp_path_factory.mktemp("chost") / "chost"
    p = subprocess.run([cc, "-O1", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(out), str(HERE / "chost.c"),
                        "-ldl"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture(scope="session")
def extracted(builds, tmp_path_factory):
    """extracted(model, build) -> (unzip folder, model description), each FMU extracted once."""
    cache = {}
    root = tmp_path_factory.mktemp("extracted")

    def get(model, build="base"):
        if (model, build) not in cache:
            path = str(builds[build][model])
            cache[(model, build)] = (Path(extract(path, str(root / f"{build}_{model}"))), read_model_description(path))
        return cache[(model, build)]
    return get


@pytest.fixture(scope="session")
def c_spec(extracted, probe):
    """c_spec(model, build, instance) -> (the chost argument, the probe)."""
    def make(model, build="base", instance=None):
        folder, md = extracted(model, build)
        f = probe(model, build, instance)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        binary = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        sets = ",".join(f"{vr[k]}={v!r}" for k, v in f["sets"].items())
        gets = ",".join(str(vr[g]) for g in f["gets"])
        return f"{binary}|{(folder / 'resources').as_uri()}|{md.guid}|{f['instance']}|{sets}|{gets}", f, vr
    return make


def parse_chost(stdout, probes_vr):
    """chost's OUT lines as drive.py results: one run, {instance: {name: value}}."""
    res = {}
    for line in stdout.splitlines():
        if line.startswith("OUT "):
            _, inst, *pairs = line.split()
            f, vr = probes_vr[inst]
            by_vr = {int(a): float(b) for a, b in (p.split("=") for p in pairs)}
            res[inst] = {g: by_vr[vr[g]] for g in f["gets"]}
    return res


@pytest.fixture(scope="session")
def hosting():
    """The helpers above, for the test module (conftest functions are not importable)."""
    from types import SimpleNamespace
    return SimpleNamespace(MODELS=MODELS, OMEGA_1=OMEGA_1, every_order=every_order, parse_chost=parse_chost,
                           plain_env=plain_env, python_env=python_env, ecos_binary=ecos_binary,
                           skip_reason=_skip_reason)
