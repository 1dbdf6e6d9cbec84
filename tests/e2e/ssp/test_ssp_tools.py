"""The exported paper scenario (first 20 s, u_max = null) in libcosim and Ecos, against swarm-run.

Both tools load the archive as SSP (CosimExecution.from_ssp_file, EcosSimulation(ssp_path=...))
and step it as fixed-step Jacobi masters: outputs are read after doStep, so every
direct-feedthrough path gains one step of lag. How the tolerances follow from that:

1. Our own fmpy master over the same archive, coupled the same way (SspMaster "jacobi"),
   reproduces each tool to JACOBI_TOL (measured 7e-15 libcosim, 5e-15 Ecos: their clocks,
   integer nanoseconds and summed floats, against k*h in the reference's cos(t/P)). A parameter
   not applied or a connection missing would move the transient by degrees.
2. The same master coupled in dependency order ("ordered": no lag) is bit-identical to
   swarm-run: the archive is swarm-run's system, and all of the tools' difference from
   swarm-run is the coupling lag.
3. The lag itself, measured with the Jacobi emulation: it moves the unlimited-torque transient
   by up to 40 deg (the first step has no torque, then the torque comes one step late); from
   10 s on both runs have converged and their body frames differ by 3.0e-3 deg, their rates by
   3.3e-3 rad/s. CONVERGED_DEG / CONVERGED_RATE are those numbers times 3.
docs/ssp-export.md has the table.
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu.ssp.compare import attitude_gap_deg, rate_gap, tracking_error_deg

DATA = Path(__file__).parent / "data"
JACOBI_TOL = 1e-9              # tool vs our Jacobi emulation: every state, every step
TRANSIENT = slice(0, 1000)     # rows t < 10 s
CONVERGED = slice(1000, None)  # rows t >= 10 s
CONVERGED_DEG = 1e-2           # body frames, tool vs swarm-run, t >= 10 s (lag measured: 3.0e-3)
CONVERGED_RATE = 1e-2          # rad/s, same window (lag measured: 3.3e-3)
TRACKING_DEG = 5e-3            # theta_e at 20 s, every satellite (swarm-run <= 1.5e-3, Jacobi <= 1.7e-3)


def _tool(name, module, pin):
    missing = importlib.util.find_spec(module) is None
    return pytest.param(name, marks=[pytest.mark.slow,
                                     pytest.mark.skipif(missing, reason=f"needs pip install {pin}")])


TOOLS = [_tool("libcosim", "libcosimpy", "libcosimpy==0.0.6"), _tool("ecos", "ecospy", "ecospy==0.7.2 tbb")]


@pytest.mark.parametrize("tool", TOOLS)
def test_tool_applies_every_ssv_parameter_value(tool, tool_run, archive):
    from swarm_fmu.ssp.read import read_ssp
    wiring, _ = read_ssp(archive)
    _, got = tool_run(tool)
    want = [str(v) for c in wiring.components for _, v in c.parameters]
    assert len(want) == 13 + 4 * 19 + 4 * 18        # reference, dynamics, controllers
    assert got == want


@pytest.mark.parametrize("tool", TOOLS)
def test_tool_run_is_our_jacobi_emulation(tool, tool_run, jacobi):
    x, _ = tool_run(tool)
    assert x.shape == (2000, 27)
    assert np.max(np.abs(x - jacobi[1:])) <= JACOBI_TOL


@pytest.mark.parametrize("tool", TOOLS)
def test_tool_run_agrees_with_swarm_run_once_converged(tool, tool_run, swarm_run):
    x, _ = tool_run(tool)
    ours = swarm_run[1:]
    assert attitude_gap_deg(x, ours, CONVERGED) <= CONVERGED_DEG
    assert rate_gap(x, ours, CONVERGED) <= CONVERGED_RATE
    assert max(tracking_error_deg(x)) <= TRACKING_DEG
    assert np.max(np.abs(x[:, -3:] - ours[:, -3:])) < 1e-12     # the reference has no inputs: no lag


def test_ordered_master_over_the_archive_is_bit_identical_to_swarm_run(ordered, swarm_run):
    assert ordered.shape == swarm_run.shape == (2001, 27)
    assert np.array_equal(ordered, swarm_run)


def test_the_jacobi_lag_moves_the_transient_not_the_converged_tracking(jacobi, swarm_run):
    # the numbers of docs/ssp-export.md, as orders of magnitude (a regression guard)
    assert 0.5 < attitude_gap_deg(jacobi, swarm_run, TRANSIENT) < 10.0
    assert 1e-3 < attitude_gap_deg(jacobi, swarm_run, CONVERGED) < CONVERGED_DEG
    assert 1e-3 < rate_gap(jacobi, swarm_run, CONVERGED) < CONVERGED_RATE
    assert max(tracking_error_deg(swarm_run)) <= TRACKING_DEG


class LinkLag:
    """The network receiving every s one step late: sample k of the history is s(t_{k-1})."""

    def __init__(self, network):
        self.network, self.previous = network, None

    def push(self, k, s):
        self.network.push(k, s if self.previous is None else self.previous)
        self.previous = [tuple(v) for v in s]

    def coordination_rows(self, k):
        return self.network.coordination_rows(k)


def test_one_extra_step_of_delay_on_every_link_alone(paper20, swarm_run, run_swarm):
    lagged = run_swarm(paper20, LinkLag)
    # measured: 0.58 deg in the transient; 1.4e-3 deg and 1.9e-3 rad/s once converged
    assert 0.1 < attitude_gap_deg(lagged, swarm_run, TRANSIENT) < 5.0
    assert 2e-4 < attitude_gap_deg(lagged, swarm_run, CONVERGED) < CONVERGED_DEG
    assert rate_gap(lagged, swarm_run, CONVERGED) < CONVERGED_RATE


def test_zero_delay_link_through_the_network_fmu_is_bit_identical_to_swarm_run(
        fmu_dir, tmp_path, run_swarm, run_master):
    # two satellites, names quoted in the network FMU, one zero-delay link: s_j(t_k) of the same
    # step reaches the receiver through the network FMU's direct feedthrough
    from swarm_fmu_runner.ssp_export import export_ssp
    sc = load_scenario(DATA / "pair_hyphen.yaml")
    archive = export_ssp(sc, tmp_path / "pair.ssp", fmu_dir=fmu_dir).path
    assert np.array_equal(run_master(archive, "ordered", sc.simulation.n_steps), run_swarm(sc))


def test_link_and_actuator_faults_go_into_the_archive_and_give_swarm_runs_result(
        fmu_dir, tmp_path, run_swarm, run_master):
    # packet loss, jitter, a drop-out, a silent sender (rebuilt by the network FMU from the same
    # seed) and an actuator bias (a dynamics parameter)
    from swarm_fmu_runner.ssp_export import export_ssp
    sc = load_scenario(DATA / "trio_faults.yaml")
    archive = export_ssp(sc, tmp_path / "trio.ssp", fmu_dir=fmu_dir).path
    ours = run_swarm(sc)
    assert np.array_equal(run_master(archive, "ordered", sc.simulation.n_steps), ours)
    assert not np.array_equal(ours, run_swarm(load_scenario(DATA / "trio_faults.yaml", overrides=["faults=null"])))


def test_ssp_tools_help_and_bad_usage_need_no_tool_and_print_no_traceback():
    import subprocess
    import sys
    cmd = [sys.executable, "-m", "swarm_fmu_runner.ssp_tools"]
    p = subprocess.run(cmd + ["--help"], capture_output=True, text=True)
    assert p.returncode == 0 and "libcosim" in p.stdout and "log_output_level" in p.stdout
    for bad in ([], ["nosuchtool", "a.ssp", "1", "o.npz"], ["libcosim", "a.ssp", "many", "o.npz"]):
        p = subprocess.run(cmd + bad, capture_output=True, text=True)
        assert p.returncode == 2 and "usage:" in p.stderr and "Traceback" not in p.stderr
