"""Shared runs for the interop tests: the FMUs built once, swarm-run's results on the one-satellite
scenario and on a short paper run, and the other hosts (tests/e2e/interop/hosts.py, in subprocesses).

Test modules are imported with --import-mode=importlib, so helpers are handed out as fixtures.
"""
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
SINGLE = ROOT / "scenarios" / "single.yaml"
PAPER = ROOT / "scenarios" / "paper.yaml"
SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]
V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]


def swarm_run(args, cwd=None):
    return subprocess.run(SWARM_RUN + [str(a) for a in args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture(scope="session")
def ours(fmu_dir, tmp_path_factory):
    """swarm-run on scenarios/single.yaml (20 s, h = 0.01, every step logged): t, x = [sigma, omega],
    sigma_RN and theta_err_deg per step, from its MCAP."""
    from swarm_fmu import read_mcap
    out = tmp_path_factory.mktemp("single") / "single.mcap"
    p = swarm_run([SINGLE, "--fmu-dir", fmu_dir, "-o", out, "-q"])
    assert p.returncode == 0, p.stderr
    frames = read_mcap(out)
    st, ref = frames["/sat/sat1/state"], frames["/reference"]
    return {"t": st.index.to_numpy(), "x": st[V3("sigma_BN") + V3("omega_BN_B")].to_numpy(),
            "sigma_RN": ref[V3("sigma_RN")].to_numpy(), "theta": st["theta_err_deg"].to_numpy(),
            "path": out}


def _skip_reason(host):
    """Why a host cannot run here, or None."""
    if host == "libcosim" and importlib.util.find_spec("libcosimpy") is None:
        return "libcosimpy is not installed (pip install libcosimpy==0.0.6)"
    if host.startswith("ecos"):
        if importlib.util.find_spec("ecospy") is None:
            return "ecospy is not installed (pip install ecospy==0.7.2)"
        if not (Path(sys.prefix) / "lib" / "libtbb.so.12").exists():
            return f"ecospy's libecosc.so needs libtbb.so.12, not in {sys.prefix}/lib (pip install tbb)"
    return None


@pytest.fixture(scope="session")
def host_run(fmu_dir, tmp_path_factory):
    """host_run(name) -> {"t", "x"} at t_1..t_n from tests/e2e/interop/hosts.py, run once per host."""
    cache = {}

    def run(host):
        if host not in cache:
            reason = _skip_reason(host)
            if reason:
                pytest.skip(reason)
            out = tmp_path_factory.mktemp(host) / "trace.json"
            env = {**os.environ, "TMPDIR": str(out.parent)}      # where the tools extract the FMUs
            p = subprocess.run([sys.executable, str(HERE / "hosts.py"), host, str(fmu_dir), str(SINGLE), str(out)],
                               capture_output=True, text=True, timeout=300, env=env,
                               cwd=out.parent)                  # proxyfmu writes logs/ into the cwd
            assert p.returncode == 0, f"{host} exited with {p.returncode}:\n{p.stderr[-3000:]}"
            d = json.loads(out.read_text())
            cache[host] = {"t": np.array(d["t"]), "x": np.array(d["x"])}
        return cache[host]
    return run


@pytest.fixture(scope="session")
def paper_run(fmu_dir, tmp_path_factory):
    """A short, unsaturated paper run that settles (every step logged): (mcap path, stdout)."""
    out = tmp_path_factory.mktemp("paper") / "paper.mcap"
    p = swarm_run([PAPER, "--fmu-dir", fmu_dir, "-o", out, "--set", "controller.u_max=null",
                   "--set", "simulation.t_end=8", "--set", "simulation.log_every=1"])
    assert p.returncode == 0, p.stderr
    return out, p.stdout


@pytest.fixture(scope="session")
def failed_run(fmu_dir, tmp_path_factory):
    """The paper run that diverges and fails at t = 1 s: the <stem>.failed.mcap it leaves."""
    folder = tmp_path_factory.mktemp("failed")
    p = swarm_run([PAPER, "--fmu-dir", fmu_dir, "-o", folder / "div.mcap", "--set", "simulation.h=0.5",
                   "--set", "controller.u_max=null", "--set", "simulation.t_end=50"])
    assert p.returncode == 1, p.stderr
    assert not (folder / "div.mcap").exists()
    return folder / "div.failed.mcap"
