import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper.yaml"
PAPER20 = ["simulation.t_end=20", "controller.u_max=null"]


@pytest.fixture(scope="session")
def paper20():
    from swarm_fmu.scenario.loader import load_scenario
    return load_scenario(PAPER, overrides=PAPER20)


@pytest.fixture(scope="session")
def archive(paper20, fmu_dir, tmp_path_factory):
    from swarm_fmu_runner.ssp_export import export_ssp
    return export_ssp(paper20, tmp_path_factory.mktemp("ssp") / "paper20.ssp", fmu_dir=fmu_dir).path


def _swarm_run(scenario, wrap_network=None):
    """swarm-run's trajectory: its master (swarm_fmu_runner.master.run) on the direct engine,
    bit-identical to the FMU engine; rows t_0 .. t_N in the state_record() columns."""
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    rows = []

    def sink(k, t, plant, network, s):
        rows.append([v for x in plant.x for v in x] + list(plant.ref[:3]))
    network = make_network(scenario)
    plant = make_plant(scenario, "direct")
    try:
        run(scenario, plant, wrap_network(network) if wrap_network else network, [sink])
    finally:
        plant.close()
    return np.array(rows)


@pytest.fixture(scope="session")
def swarm_run(paper20):
    return _swarm_run(paper20)


@pytest.fixture(scope="session")
def run_swarm():
    """run_swarm(scenario, wrap_network=None): swarm-run's trajectory of any scenario."""
    return _swarm_run


@pytest.fixture(scope="session")
def run_master():
    """run_master(archive, coupling, n_steps): our fmpy master over an archive."""
    return _master_run


def _master_run(archive, coupling, n_steps):
    """Our fmpy master over the archive: rows t_0 .. t_N in the state_record() columns."""
    from swarm_fmu.ssp.compare import state_record
    from swarm_fmu_runner.ssp_master import SspMaster
    m = SspMaster(archive, coupling)
    try:
        return m.run(n_steps, state_record(m.wiring))
    finally:
        m.close()


@pytest.fixture(scope="session")
def jacobi(archive, paper20):
    """Our fmpy master over the archive, coupled like libcosim and Ecos (one-step lag)."""
    return _master_run(archive, "jacobi", paper20.simulation.n_steps)


@pytest.fixture(scope="session")
def ordered(archive, paper20):
    """Our fmpy master over the archive, coupled in dependency order (no lag)."""
    return _master_run(archive, "ordered", paper20.simulation.n_steps)


@pytest.fixture(scope="session")
def tool_run(archive, paper20, tmp_path_factory):
    """tool_run(name) -> (rows t_1 .. t_N, parameters read back): `python -m swarm_fmu_runner.ssp_tools`
    in a subprocess, once per tool per session."""
    cache = {}

    def get(tool):
        if tool not in cache:
            out = tmp_path_factory.mktemp(tool) / f"{tool}.npz"
            cmd = [sys.executable, "-m", "swarm_fmu_runner.ssp_tools", tool, str(archive),
                   str(paper20.simulation.n_steps), str(out)]
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"{tool} run failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
            with np.load(out) as z:
                cache[tool] = z["x"], [str(p) for p in z["params"]]
        return cache[tool]
    return get
