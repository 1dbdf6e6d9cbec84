"""The exported paper scenario (first 20 s, u_max = null) under fmpy's own SSP master,
fmpy.ssp.simulation.simulate_ssp, with swarm_fmu.ssp.fmpy_arguments (docs/ssp-export.md, "fmpy").

fmpy applies no ssd:ParameterBinding and sets no String: the parameters go in as the
parameter_set argument, the manifold as the controller's Integer manifold_kind. fmpy's master is
a Jacobi master like libcosim's, without the initial exchange (every connector starts at 0.0):
its result is libcosim's within the documented one-step lag once converged (t >= 10 s), not in
the transient (the zero start: 41 deg there, the "no initial exchange" row of the doc's table).
"""
import importlib.util

import numpy as np
import pytest

from swarm_fmu.ssp import fmpy_arguments, fmpy_parameters
from swarm_fmu.ssp.compare import attitude_gap_deg, rate_gap, state_record, tracking_error_deg
from swarm_fmu.ssp.read import read_ssp

# the windows and tolerances of test_ssp_tools.py (the documented lag: 3x its measured effect)
TRANSIENT, CONVERGED = slice(0, 1000), slice(1000, None)       # rows t < 10 s, t >= 10 s
CONVERGED_DEG = CONVERGED_RATE = 1e-2
TRACKING_DEG = 5e-3
needs_libcosim = pytest.mark.skipif(importlib.util.find_spec("libcosimpy") is None,
                                    reason="needs pip install libcosimpy==0.0.6")


def _columns(result, wiring):
    return np.column_stack([result[f"{el}.{var}"] for el, var in state_record(wiring)])


@pytest.fixture(scope="module")
def fmpy_run(archive):
    """fmpy's simulate_ssp over the archive: rows labelled t_0 .. t_{N-1}, holding t_1 .. t_N."""
    from fmpy.ssp.simulation import simulate_ssp
    result = simulate_ssp(str(archive), **fmpy_arguments(archive))
    return result, _columns(result, read_ssp(archive)[0])


def test_fmpy_parameters_are_every_ssv_value_typed_and_no_string(archive, paper20):
    wiring, _ = read_ssp(archive)
    ps = fmpy_parameters(archive)
    want = [(f"{c.name}.{n}", v) for c in wiring.components for n, v in c.parameters]
    assert [(p.name, p.value) for p in ps.parameters] == want
    assert len(want) == 13 + 4 * 19 + 4 * 18
    kinds = {p.type for p in ps.parameters}
    assert kinds == {"Real", "Integer", "Boolean"}                     # no String: fmpy sets none
    by = {p.name: p for p in ps.parameters}
    sat = paper20.satellites[0].name
    assert by[f"{sat}_controller.limit_torque"].value is False           # a bool, not "false"
    assert by[f"{sat}_controller.manifold_kind"].value == 1              # fsm
    args = fmpy_arguments(archive)
    assert args["step_size"] == paper20.simulation.h
    assert args["stop_time"] == pytest.approx(paper20.simulation.t_end - paper20.simulation.h / 2)


def test_without_the_parameter_set_fmpy_runs_the_fmus_start_values(archive):
    # the bug the helper fixes: simulate_ssp ignores the archive's parameter bindings
    from fmpy.ssp.simulation import simulate_ssp
    result = simulate_ssp(str(archive), stop_time=0.095, step_size=0.01)
    x = _columns(result, read_ssp(archive)[0])
    assert np.all(x[:, :-3] == 0.0)                                     # every satellite state 0


def test_fmpy_applies_the_parameters(fmpy_run, paper20):
    result, x = fmpy_run
    assert x.shape == (2000, 27)                                          # exactly N steps
    assert result["time"][-1] == pytest.approx(20.0 - 0.01)
    first = np.array([v for s in paper20.satellites for v in (*s.sigma0, *s.omega0)])
    assert np.max(np.abs(x[0, :-3] - first)) < 0.02                       # one step from x_0
    assert not np.any(x[0, :-3] == 0.0)


@pytest.mark.slow
@needs_libcosim
def test_fmpy_result_is_libcosims_within_the_one_step_lag(fmpy_run, tool_run):
    _, x = fmpy_run
    lc, _ = tool_run("libcosim")
    assert lc.shape == x.shape
    assert np.max(np.abs(x[:, -3:] - lc[:, -3:])) < 1e-12               # the reference: no inputs, no lag
    # measured: 4.5e-3 deg and 5.0e-3 rad/s from 10 s on; 41 deg in the transient (zero start)
    assert attitude_gap_deg(x, lc, CONVERGED) <= CONVERGED_DEG
    assert rate_gap(x, lc, CONVERGED) <= CONVERGED_RATE
    assert max(tracking_error_deg(x)) <= TRACKING_DEG
    assert 10.0 < attitude_gap_deg(x, lc, TRANSIENT) < 100.0


def test_fmpy_result_agrees_with_swarm_run_once_converged(fmpy_run, swarm_run):
    _, x = fmpy_run
    ours = swarm_run[1:]
    assert attitude_gap_deg(x, ours, CONVERGED) <= CONVERGED_DEG
    assert rate_gap(x, ours, CONVERGED) <= CONVERGED_RATE


# ---- the controller's manifold as an Integer ------------------------------------------------

@pytest.fixture(scope="module")
def controller(fmu_dir, tmp_path_factory):
    """The controller FMU, extracted once (one copy of its binary in this process)."""
    from fmpy import extract
    from swarm_fmu_runner.fmi import Fmu
    return Fmu(extract(str(fmu_dir / "AttitudeController.fmu"), str(tmp_path_factory.mktemp("ctl"))))


def _torque(controller, **params):
    """The controller's torque_cmd_B for one fixed state, with these parameters; and its log."""
    from swarm_fmu.wiring import CTL_STATE_IN, V3
    from swarm_fmu_runner.fmi import FmuError, Instance
    inst = Instance(controller, "ctl")
    try:
        inst.setup(0.0)
        inst.set_parameters({"limit_torque": False, **params})
        try:
            inst.exit_initialization()
        except FmuError:
            return None, list(inst.log)
        inst.real_writer(CTL_STATE_IN)([0.2, -0.1, 0.3, 0.01, 0.02, -0.03] + [0.0] * 9)
        return tuple(inst.real_reader(V3("torque_cmd_B"))()), list(inst.log)
    finally:
        inst.terminate_and_free()


def test_manifold_kind_selects_the_manifold_the_string_also_can(controller):
    by_kind = {k: _torque(controller, manifold_kind=k)[0] for k in (1, 2, 3)}
    by_name = {k: _torque(controller, manifold=name)[0] for k, name in ((1, "fsm"), (2, "lsm"), (3, "tsm"))}
    assert by_kind == by_name                                            # the String still works
    assert len(set(by_kind.values())) == 3                               # three different laws
    assert _torque(controller)[0] == by_kind[1]                          # neither set: fsm
    assert _torque(controller, manifold_kind=2, manifold="lsm")[0] == by_kind[2]


def test_a_manifold_kind_and_string_that_disagree_are_refused(controller):
    torque, log = _torque(controller, manifold_kind=2, manifold="tsm")
    assert any("manifold_kind = 2 (lsm) and manifold = 'tsm' disagree" in m for m in log)
