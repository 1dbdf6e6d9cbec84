"""`swarm-fmu env`, and the FMUs in hosts that are not Python, set up with exactly
`eval "$(swarm-fmu env)"` in bash: the `ecos` command-line simulator and Ecos's out-of-process
`proxyfmu`, both from the ecospy wheel.

The wheel ships both binaries without the execute bit: the tests run executable copies. `ecos`
itself needs libtbb.so.12 (the `tbb` wheel), from LD_LIBRARY_PATH; that is the tool's own need,
set for its subprocess only, not something the FMUs need.
"""
import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu_runner.cli.commands import env as env_cmd

BIN = Path(sys.executable).parent
HERE = Path(__file__).resolve().parent
HOSTS, SINGLE = HERE / "hosts.py", HERE.parents[2] / "scenarios" / "single.yaml"
SCENARIO = """<?xml version="1.0" encoding="UTF-8"?>
<ecos:Scenario xmlns:ecos="http://github.com/Ecos-platform/libecos/resources/schema/ScenarioConfig">
    <ecos:action t="0">
        <ecos:variable id="instance::torque_B[1]"><ecos:real value="0.1"/></ecos:variable>
    </ecos:action>
</ecos:Scenario>
"""


def test_env_prints_libpython_and_site_packages(capsys):
    assert env_cmd.run(None) == 0
    out = capsys.readouterr().out.splitlines()
    exports = dict(line[len("export "):].split("=", 1) for line in out if line.startswith("export "))
    lib = exports["LD_PRELOAD"].split('"')[0]
    assert Path(lib).is_file() and Path(lib).name.startswith(f"libpython{sys.version_info[0]}.{sys.version_info[1]}")
    assert exports["PYTHONPATH"].split('"')[0].split(":")[0] == sysconfig.get_paths()["purelib"]


def test_env_refuses_a_python_without_shared_libpython(monkeypatch, capsys):
    real = sysconfig.get_config_var
    monkeypatch.setattr(env_cmd.sysconfig, "get_config_var",
                        lambda name: 0 if name == "Py_ENABLE_SHARED" else real(name))
    assert env_cmd.run(None) == 1
    out, err = capsys.readouterr()
    assert out == "" and "no shared libpython" in err and "--enable-shared" in err


def _ecos_binary(name, tmp_path):
    """An executable copy of the ecospy wheel's `name` (shipped without the execute bit)."""
    if shutil.which("bash") is None:
        pytest.skip("no bash")
    try:
        env_cmd.libpython()
    except env_cmd.NoSharedLibpython as e:
        pytest.skip(f"no host that is not Python can load the FMUs with this Python: {e}")
    spec = importlib.util.find_spec("ecospy")
    if spec is None:
        pytest.skip(f"ecospy is not installed (pip install ecospy==0.7.2): no `{name}`")
    src = Path(spec.origin).parent / "binaries" / name
    if not src.is_file():
        pytest.skip(f"the ecospy wheel has no Linux `{name}` binary at {src}")
    exe = tmp_path / "bin" / name
    exe.parent.mkdir(exist_ok=True)
    shutil.copy(src, exe)
    exe.chmod(0o755)
    return exe


def _clean_env(tmp_path, *path):
    """This environment without PYTHONPATH/LD_PRELOAD (only the env lines may set them); PATH
    starts with `path` and this environment's bin (its `swarm-fmu`); TMPDIR in tmp_path (Ecos
    leaves its extracted FMUs there)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD", "PYTHONHOME")}
    env["PATH"] = os.pathsep.join([*map(str, path), str(BIN), env.get("PATH", "")])
    env["TMPDIR"] = str(tmp_path)
    return env


def _ecos_cli(tmp_path):
    exe = _ecos_binary("ecos", tmp_path)
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if not tbb.exists():
        pytest.skip(f"`ecos` needs libtbb.so.12, not in {tbb.parent} (pip install tbb)")
    (tmp_path / "torque.xml").write_text(SCENARIO)
    env = _clean_env(tmp_path)
    env["LD_LIBRARY_PATH"] = str(tbb.parent)            # the tool's own need (libtbb), not the FMUs'
    return exe, env


def _script(exe, fmu, setup):
    """bash: the setup line, then 1 s of the FMU alone in `ecos`, 0.1 N.m on torque_B[1] from t = 0."""
    return (f'{setup}\n"{exe}" simulate --path "{fmu}" --stepSize 0.01 --stopTime 1 '
            f'--scenarioConfig torque.xml --noParallel -l warn')


def test_the_ecos_cli_runs_an_fmu_with_exactly_the_env_lines(fmu_dir, tmp_path):
    exe, clean = _ecos_cli(tmp_path)
    fmu = fmu_dir / "SatelliteDynamics.fmu"
    p = subprocess.run(["bash", "-c", _script(exe, fmu, 'eval "$(swarm-fmu env)"')], cwd=tmp_path, env=clean,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    rows = (tmp_path / "SatelliteDynamics.csv").read_text().splitlines()
    head = [c.strip() for c in rows[0].split(",")]
    last = dict(zip(head, (float(c) for c in rows[-1].split(","))))
    # J = identity, 0.1 N.m about x from rest: omega_1 = 0.1 t, angle 0.05 t^2, sigma_1 = tan(angle / 4)
    t = last["time"]
    assert t == pytest.approx(0.99)
    assert last["instance::omega_BN_B[1][REAL]"] == pytest.approx(0.1 * t, abs=1e-6)      # CSV has 6 decimals
    assert last["instance::sigma_BN[1][REAL]"] == pytest.approx(math.tan(0.05 * t * t / 4), abs=1e-6)
    assert last["instance::sigma_BN[2][REAL]"] == 0.0


@pytest.mark.parametrize("preload", [False, True], ids=["nothing", "libpython-only"])
def test_the_env_lines_are_no_longer_needed(fmu_dir, tmp_path, preload):
    """The FMUs' native loader finds and loads libpython itself (recorded at build time): the host
    runs with nothing set, and a preloaded libpython changes nothing (tests/fmus/hosting has the
    whole host matrix)."""
    exe, clean = _ecos_cli(tmp_path)
    setup = f"export LD_PRELOAD={env_cmd.libpython()}" if preload else "true"
    p = subprocess.run(["bash", "-c", _script(exe, fmu_dir / "SatelliteDynamics.fmu", setup)], cwd=tmp_path,
                       env=clean, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (tmp_path / "SatelliteDynamics.csv").exists()


def test_the_closed_loop_in_three_proxyfmu_processes_equals_swarm_run(fmu_dir, ours, tmp_path):
    """Ecos's out-of-process host: each FMU in its own `proxyfmu` process (C++, not Python),
    which gets its environment from `eval "$(swarm-fmu env)"`; data flow as swarm-run's."""
    exe = _ecos_binary("proxyfmu", tmp_path)
    if not (Path(sys.prefix) / "lib" / "libtbb.so.12").exists():
        pytest.skip("ecospy needs libtbb.so.12 (pip install tbb)")
    out = tmp_path / "trace.json"
    # the wheel's own binaries folder on PATH too, so ecospy does not put it (non-executable) first
    env = _clean_env(tmp_path, exe.parent, Path(importlib.util.find_spec("ecospy").origin).parent / "binaries")
    host = f'"{sys.executable}" "{HOSTS}" ecos-proxy-gs "{fmu_dir}" "{SINGLE}" "{out}"'
    p = subprocess.run(["bash", "-c", f'eval "$(swarm-fmu env)"\n{host}'], env=env, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    x = np.array(json.loads(out.read_text())["x"])
    assert x.shape == (2000, 6)
    assert np.abs(x - ours["x"][1:]).max() <= 1e-9
