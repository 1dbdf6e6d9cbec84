"""Fixtures for the hardening tests: the FMUs built once per session, the failing probe FMU."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
HERE = Path(__file__).resolve().parent
SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]


@pytest.fixture(scope="session")
def paper():
    return ROOT / "scenarios" / "paper.yaml"


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory):
    """SwarmTestProbe.fmu (swarm_fmu_test_probe.py), built in a subprocess (pythonfmu imports the script)."""
    out = tmp_path_factory.mktemp("probe_fmu")
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(HERE / "swarm_fmu_test_probe.py"),
                    "-d", str(out)], check=True, cwd=out, stdout=subprocess.DEVNULL)
    return out / "SwarmTestProbe.fmu"
