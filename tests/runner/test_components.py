"""Extra components: the reaction wheels of scenarios/paper-wheels.yaml between each controller and
its body, logged under the satellite; a direct-feedthrough loop among FMUs is refused before the run."""
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu import read_mcap

SCEN = Path(__file__).resolve().parents[2] / "scenarios"
V3 = lambda n: [f"{n}[{k}]" for k in (1, 2, 3)]


def swarm_run(*args):
    from swarm_fmu_runner.cli.swarm_run import main
    return main([str(a) for a in args])


@pytest.fixture(scope="module")
def wheels_run(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("wheels") / "w.mcap"
    assert swarm_run(SCEN / "paper-wheels.yaml", "-o", out, "--fmu-dir", fmu_dir, "-q",
                     "--set", "simulation.t_end=20", "--set", "simulation.log_every=1") == 0
    return read_mcap(out)


def test_the_wheels_are_logged_under_each_satellite_and_stay_within_their_limits(wheels_run):
    for sat in ("sat1", "sat2", "sat3", "sat4"):
        w = wheels_run[f"/sat/{sat}/wheels"]
        h = w[V3("h_B")].to_numpy()
        assert np.max(np.abs(h)) <= 4.0 + 1e-12                      # h_max of paper-wheels.yaml
        assert np.max(np.abs(w[V3("h_dot_B")].to_numpy())) <= 1.0 + 1e-12   # tau_max
        # the body gets what the wheels give it: -(h_dot + omega x h), not the controller's command
        st = wheels_run[f"/sat/{sat}/state"]
        np.testing.assert_array_equal(st[V3("torque_B")].to_numpy(), w[V3("torque_B")].to_numpy())
        om = st[V3("omega_BN_B")].to_numpy()
        np.testing.assert_allclose(w[V3("torque_B")].to_numpy()[(w["saturation[1]"] > 0).to_numpy()],
                                   -(w[V3("h_dot_B")].to_numpy() + np.cross(om, h))[(w["saturation[1]"] > 0).to_numpy()][:, :],
                                   atol=1e-12)
        assert np.any(w[["saturation[1]", "saturation[2]", "saturation[3]"]].to_numpy() > 0)   # the limits act


def test_wheels_whose_limits_never_act_leave_the_run_as_it_was(fmu_dir, tmp_path):
    """With limits far away the wheels hand the body exactly the command (on a wheel no limit
    acts on, torque_B is the command itself): the run is the unlimited one, bit for bit."""
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    common = ["--fmu-dir", fmu_dir, "-q", "--set", "simulation.t_end=8", "--set", "controller.u_max=null"]
    assert swarm_run(SCEN / "paper.yaml", "-o", a, *common) == 0
    assert swarm_run(SCEN / "paper-wheels.yaml", "-o", b, *common, "--set", "components.wheels.parameters.h_max=1e6",
                     "--set", "components.wheels.parameters.tau_max=1e6") == 0
    fa, fb = read_mcap(a), read_mcap(b)
    th_a = fa["/sat/sat1/state"]["theta_err_deg"].to_numpy()
    th_b = fb["/sat/sat1/state"]["theta_err_deg"].to_numpy()
    assert th_a[-1] < 0.01                                            # it settles
    np.testing.assert_array_equal(th_a, th_b)


def test_a_feedthrough_loop_among_fmus_is_refused_before_anything_is_written(fmu_dir, tmp_path, capsys):
    out = tmp_path / "loop.mcap"
    code = swarm_run(SCEN / "paper-wheels.yaml", "-o", out, "--fmu-dir", fmu_dir, "-q",
                     "--set", "components.wheels.connections=[{from: wheels.torque_B, to: wheels.torque_cmd_B},"
                              " {from: wheels.torque_B, to: dynamics.torque_B}, {from: dynamics.omega_BN_B, to: wheels.omega_BN_B}]")
    err = capsys.readouterr().err
    assert code == 2, err
    assert "cycle" in err and "wheels.torque_B" in err and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.iterdir())
