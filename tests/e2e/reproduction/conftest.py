"""Shared fixtures of the reproduction tests: full 100 s runs on the direct engine, each run once."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
SCEN = ROOT / "scenarios"


@pytest.fixture(scope="session")
def run_result():
    """run_case(name) memoised per session: the golden runs are 100 s of simulated time each."""
    from swarm_fmu_runner.assemble import run_case
    cache = {}

    def get(name, *overrides):
        key = (name, overrides)
        if key not in cache:
            cache[key] = run_case(SCEN / f"{name}.yaml", overrides, engine="direct")
        return cache[key]
    return get


@pytest.fixture(scope="session")
def tiny_mcap(tmp_path_factory):
    """Scenario 1 over 2 s, logged as swarm-run logs it (every 10th step)."""
    from swarm_fmu_runner.reproduce.cases import TOLERANCES
    from swarm_fmu_runner.assemble import run_case
    out = tmp_path_factory.mktemp("tiny") / "tiny.mcap"
    result = run_case(SCEN / "paper.yaml", ["simulation.t_end=2"], out=out, engine="direct", tolerances=TOLERANCES)
    assert result["status"] == "ok"
    return out, result
