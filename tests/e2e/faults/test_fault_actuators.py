"""Actuator faults: the dynamics FMU's stuck torque and bias (slave called directly, then both
engines bit for bit), what the log shows, and Remark 3 in numbers."""
import math

import numpy as np
import pytest

from swarm_fmu.analysis import pair_angles_deg_array
from swarm_fmu.core import rigid_body
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_fmus.swarm_fmu_dynamics import SatelliteDynamics

from .conftest import SCENARIOS, outputs, trace

J = ((10.0, 0.0, 4.0), (0.0, 15.0, 0.0), (4.0, 0.0, 20.0))
U = [0.1, -0.2, 0.3]


def dynamics(**params):
    dyn = SatelliteDynamics(instance_name="d")
    by_name = {v.name: v for v in dyn.vars.values()}
    for name, x in {**{f"J[{i + 1}]": x for i, x in enumerate(v for r in J for v in r)}, **params}.items():
        by_name[name].setter(x)
    dyn.setup_experiment(0.0)
    dyn.enter_initialization_mode()
    dyn.exit_initialization_mode()
    assert dyn.invalid is None
    return dyn


def vec(dyn, vr):
    return dyn.get_real(list(range(vr, vr + 3)))


def step_with(dyn, t, u=U):
    dyn.set_real(list(range(dyn.vr_u, dyn.vr_u + 3)), u)
    applied = vec(dyn, dyn.vr_applied)
    assert dyn.do_step(t, 0.1)
    return applied


def test_stuck_from_the_first_step_starting_at_or_after_the_fail_time():
    dyn = dynamics(**{"actuator_fail_time": 0.25, "actuator_stuck_B[2]": 0.5, "torque_bias_B[1]": 0.01})
    body, s, w = rigid_body.Body.from_inertia(J), (0.0,) * 3, (0.0,) * 3
    applied = []
    for k in range(5):                                  # steps start at 0, 0.1, 0.2, 0.30000000000000004, 0.4
        a = step_with(dyn, k * 0.1)
        applied.append(a)
        s, w, _ = rigid_body.propagate(body, s, w, tuple(a), 0.1, 1)
        assert vec(dyn, dyn.vr_sigma) == list(s) and vec(dyn, dyn.vr_omega) == list(w)
    assert applied[:3] == [[0.1 + 0.01, -0.2, 0.3]] * 3      # biased while working
    assert applied[3:] == [[0.0, 0.5, 0.0]] * 2              # stuck from the step starting at 0.3 >= 0.25


def test_without_fault_parameters_the_torque_is_exactly_the_input():
    dyn = dynamics()
    assert step_with(dyn, 0.0, [-0.0, 1e-300, 5.0]) == [-0.0, 1e-300, 5.0]   # not u + 0.0
    assert math.copysign(1.0, vec(dyn, dyn.vr_applied)[0]) == -1.0


def test_applied_torque_output_follows_the_input_and_the_clock():
    dyn = dynamics(actuator_fail_time=0.15)
    dyn.set_real([dyn.vr_u], [0.7])
    assert vec(dyn, dyn.vr_applied) == [0.7, 0.0, 0.0]   # direct feedthrough of torque_B
    step_with(dyn, 0.0)
    step_with(dyn, 0.1)                                   # the FMU's time is now 0.2 >= 0.15
    dyn.set_real([dyn.vr_u], [0.7])
    assert vec(dyn, dyn.vr_applied) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("name, value, needle", [("actuator_fail_time", math.nan, "actuator_fail_time"),
                                                 ("torque_bias_B[2]", math.inf, "torque_bias_B"),
                                                 ("actuator_stuck_B[1]", math.nan, "actuator_stuck_B")])
def test_bad_fault_parameters_are_refused_by_name(name, value, needle):
    dyn = SatelliteDynamics(instance_name="d")
    by_name = {v.name: v for v in dyn.vars.values()}
    for n, x in {**{f"J[{i + 1}]": x for i, x in enumerate(v for r in J for v in r)}, name: value}.items():
        by_name[n].setter(x)
    dyn.enter_initialization_mode()
    dyn.exit_initialization_mode()
    assert needle in dyn.invalid and dyn.do_step(0.0, 0.1) is False


ALL_FAULTS = ["controller.u_max=null", "simulation.t_end=30",
              "faults.actuators=[{satellite: sat3, fail_time: 10, stuck_B: [0.1, 0, -0.1]},"
              " {satellite: sat1, bias_B: [0.05, -0.02, 0]}]",
              "faults.jitter=[{amplitude: 0.05}]", "faults.packet_loss=[{probability: 0.2}]",
              "faults.dropouts=[{to: sat2, start: 5, end: 8}]", "faults.silent=[{satellite: sat4, start: 20}]"]


def test_fmu_and_direct_engines_agree_bit_for_bit_with_every_fault_on(fmu_dir):
    sc = load_scenario(SCENARIOS / "paper.yaml", overrides=ALL_FAULTS)
    a, ta = trace(sc, "fmu", fmu_dir)
    b, tb = trace(sc, "direct")
    assert a.shape == (3001, 4 * 6 + 4 * 13 + 9)
    np.testing.assert_array_equal(a, b)
    assert ta.coord == tb.coord and ta.links == tb.links
    o = outputs(a, 4)
    np.testing.assert_array_equal(o[1000:, 2, 3:6], np.tile([0.1, 0.0, -0.1], (2001, 1)))   # stuck from t = 10
    assert not np.array_equal(o[1000:, 2, 0:3], o[1000:, 2, 3:6])                          # the command differs
    np.testing.assert_array_equal(o[:, 0, 3:6], o[:, 0, 0:3] + [0.05, -0.02, 0.0])          # unlimited: u_cmd + bias


def test_the_log_shows_the_applied_torque_and_the_command(tmp_path):
    from swarm_fmu import read_mcap
    from swarm_fmu_runner.cli.swarm_run import main
    out = tmp_path / "a.mcap"
    assert main([str(SCENARIOS / "faults-actuator.yaml"), "--engine", "direct", "-q", "-o", str(out),
                 "--set", "simulation.t_end=21"]) == 0
    st = read_mcap(out)["/sat/sat3/state"]
    before, after = st.loc[:19.95], st.loc[20.0:]
    cols = [f"torque_B[{c}]" for c in (1, 2, 3)]
    cmd = [f"torque_cmd_B[{c}]" for c in (1, 2, 3)]
    np.testing.assert_array_equal(before[cols].to_numpy(), before[cmd].to_numpy())   # no limit: applied = command
    assert (after[cols].to_numpy() == 0.0).all() and (after[cmd].abs().to_numpy() > 1e-3).any()


def run_paper(*overrides):
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.summary_sink import SummarySink
    sc = load_scenario(SCENARIOS / "faults-actuator.yaml", overrides=list(overrides))
    plant, summary = make_plant(sc, "direct"), SummarySink(sc)
    run(sc, plant, make_network(sc), [summary])
    theta_ij = pair_angles_deg_array(summary.sigma)
    return summary.theta, {p: theta_ij[:, j] for j, p in enumerate(summary.pairs)}


HEALTHY = (0, 1, 3)
TO_FAILED = ("sat1-sat3", "sat2-sat3", "sat3-sat4")
AMONG_HEALTHY = ("sat1-sat2", "sat1-sat4", "sat2-sat4")


@pytest.mark.slow
def test_remark_3_a_dead_satellite_and_the_formation():
    """sat3's actuators die at t = 20 s (faults-actuator.yaml: paper without torque limit).

    Without coordination (network: null) the others track the reference and the formation with
    sat3 is lost; with coordination they are pulled after sat3 ("perform as a whole"): they leave
    the reference but stay far closer to it; isolating sat3 (silent, neighbours see zero) gives
    the tracking back with the three healthy ones coordinated among themselves."""
    end, at_fail = -1, 2000
    lone_theta, lone_pairs = run_paper("network=null")
    coord_theta, coord_pairs = run_paper()
    iso_theta, iso_pairs = run_paper("faults.silent=[{satellite: sat3, start: 20, hold: zero}]")
    for theta in (lone_theta, iso_theta):
        assert theta[end, HEALTHY].max() < 0.01                         # measured ~0.0007 / ~0.0015 deg
        assert theta[end, 2] > 90                                       # sat3 tumbles: ~176 / ~96 deg
    for pairs in (coord_pairs, iso_pairs):
        assert all(pairs[p][at_fail] < 0.01 for p in TO_FAILED)         # together at t = 20 s
    # alone (slower: no k_i s_i damping) they are still converging at t = 20 s (~117..133 deg)
    assert all(lone_pairs[p][end] > 170 and lone_pairs[p][end] > lone_pairs[p][at_fail] + 40 for p in TO_FAILED)
    assert all(iso_pairs[p][at_fail:].max() > 150 for p in TO_FAILED)   # ~154 deg at t = 80 s
    assert all(iso_pairs[p][end] < 0.01 for p in AMONG_HEALTHY)
    # coordination on: the healthy satellites follow the dead one, away from the reference
    assert coord_theta[end, HEALTHY].min() > 10                         # ~16.7 .. 20.4 deg
    assert all(coord_pairs[p][end] < 80 for p in TO_FAILED)             # ~75 .. 79 deg, vs ~176 alone
    assert all(coord_pairs[p][end] < 5 for p in AMONG_HEALTHY)          # ~2 .. 4.6 deg: still together
