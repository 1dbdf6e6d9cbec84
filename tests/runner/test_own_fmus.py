"""A user's own FMU fills a role: a rigid body with its own variable names, built apart from this
project (plain pythonfmu, numpy; tests/runner/data/own_rigid_body.py), through `fmus.dynamics`
with a `map`, for every satellite and for one; without the map it is refused before anything runs."""
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu import read_mcap

HERE = Path(__file__).resolve().parent
PAPER = HERE.parents[1] / "scenarios" / "paper.yaml"
MAP = "{torque_B: tau, sigma_BN: mrp, omega_BN_B: rate, J: inertia, sigma0: mrp0, omega0: rate0, disturbance_B: dist, substeps: n_sub}"
SHORT = ["--set", "simulation.t_end=10", "--set", "simulation.log_every=1"]


@pytest.fixture(scope="module")
def own_fmu(build_pythonfmu):
    return build_pythonfmu(HERE / "data" / "own_rigid_body.py")


def swarm_run(*args):
    from swarm_fmu_runner.cli.swarm_run import main
    return main([str(a) for a in args])


def states(path):
    frames = read_mcap(path)
    return {k: frames[k][[f"sigma_BN[{i}]" for i in (1, 2, 3)] + [f"omega_BN_B[{i}]" for i in (1, 2, 3)]].to_numpy()
            for k in frames if k.endswith("/state")}


@pytest.fixture(scope="module")
def builtin(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("builtin") / "paper.mcap"
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT) == 0
    return states(out)


def test_own_dynamics_for_every_satellite_reproduces_the_builtin_run(own_fmu, builtin, fmu_dir, tmp_path):
    out = tmp_path / "own.mcap"
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT,
                     "--set", f"fmus={{dynamics: {{fmu: {own_fmu}, map: {MAP}}}}}") == 0
    own = states(out)
    assert own.keys() == builtin.keys() and len(own) == 4
    for k in own:
        assert own[k].shape == builtin[k].shape == (1001, 6)
        assert np.max(np.abs(own[k] - builtin[k])) <= 1e-9, k
        assert np.max(np.abs(own[k][-1] - own[k][0])) > 1e-3          # it moved: not a trivial match


def test_own_dynamics_for_one_satellite_only(own_fmu, builtin, fmu_dir, tmp_path):
    out = tmp_path / "one.mcap"
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT,
                     "--set", f"satellites.sat2.fmus={{dynamics: {{fmu: {own_fmu}, map: {MAP}}}}}") == 0
    own = states(out)
    for k in own:
        assert np.max(np.abs(own[k] - builtin[k])) <= 1e-9, k
    from swarm_fmu.mcaplog.reader import read_metadata
    assert "MyRigidBody" in read_metadata(out)["swarm_fmu"]["fmus"]


def test_without_the_map_it_is_refused_naming_torque_B_and_nothing_is_written(own_fmu, fmu_dir, tmp_path, capsys):
    out = tmp_path / "nomap.mcap"
    code = swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", "--set", f"fmus.dynamics={own_fmu}")
    err = capsys.readouterr().err
    assert code == 2
    assert "torque_B" in err and "MyRigidBody" in err and "--set" in err      # file:line:col is the --set
    assert "Traceback" not in err
    assert not list(tmp_path.iterdir())


def test_the_direct_engine_refuses_own_fmus(own_fmu, tmp_path, capsys):
    code = swarm_run(PAPER, "-o", tmp_path / "d.mcap", "--engine", "direct", "-q",
                     "--set", f"fmus={{dynamics: {{fmu: {own_fmu}, map: {MAP}}}}}")
    assert code == 2 and "direct engine" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.fixture(scope="module")
def native_fmu(tmp_path_factory):
    """NativeSatelliteDynamics.fmu compiled from its C sources with the system cc (tests/runner/data)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("build_native", HERE / "data" / "native_dynamics" / "build_native.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if mod.compiler() is None:
        pytest.skip("no C compiler on this machine")
    return mod.build_native_fmu(tmp_path_factory.mktemp("native"))


def test_a_native_c_dynamics_fmu_fills_the_role_with_the_same_result(native_fmu, builtin, fmu_dir, tmp_path):
    out = tmp_path / "native.mcap"
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT, "--set", f"fmus.dynamics={native_fmu}") == 0
    own = states(out)
    assert own.keys() == builtin.keys()
    for k in own:
        assert np.max(np.abs(own[k] - builtin[k])) <= 1e-9, k
    from swarm_fmu.mcaplog.reader import read_metadata
    assert "NativeSatelliteDynamics" in str(read_metadata(out)["swarm_fmu"]["fmus"])


@pytest.fixture(scope="module")
def own_controller(build_pythonfmu):
    return build_pythonfmu(HERE / "data" / "own_controller.py")


def test_a_controller_whose_s_depends_on_the_coordination_inputs_needs_accept_lag(own_controller, builtin,
                                                                                  fmu_dir, tmp_path, capsys):
    out = tmp_path / "ctl.mcap"
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT,
                     "--set", f"fmus.controller={own_controller}") == 2
    err = capsys.readouterr().err
    assert "depends on the coordination inputs" in err and "accept_lag" in err and not out.exists()
    assert swarm_run(PAPER, "-o", out, "--fmu-dir", fmu_dir, "-q", *SHORT,
                     "--set", f"fmus.controller={{fmu: {own_controller}, accept_lag: true}}") == 0
    own = states(out)
    # the same law, but s read before this step's coordination inputs: the run is the built-in
    # one with the previous step's K, S, Phi in s's evaluation; s itself does not use them, so
    # the two agree (the lag is only in what the master may assume, not in this FMU's values)
    for k in own:
        assert np.max(np.abs(own[k] - builtin[k])) <= 1e-9, k


def test_every_interface_problem_at_once_at_the_entry_position(own_fmu, fmu_dir, tmp_path, capsys):
    """Wrong causalities (an input mapped to an output and back), a vector mapped to a name the
    FMU lacks, an unknown extra parameter: each one problem, all in one run, exit 2."""
    scen = tmp_path / "bad.yaml"
    scen.write_text(f"extends: {PAPER}\nname: bad\nfmus:\n  dynamics:\n    fmu: {own_fmu}\n"
                    "    map: {torque_B: mrp, sigma_BN: tau, omega_BN_B: spin, J: inertia, sigma0: mrp0,"
                    " omega0: rate0, disturbance_B: dist, substeps: n_sub}\n"
                    "    parameters: {no_such_thing: 1.0}\n")
    code = swarm_run(scen, "-o", tmp_path / "x.mcap", "--fmu-dir", fmu_dir, "-q")
    err = capsys.readouterr().err
    assert code == 2
    lines = [l for l in err.splitlines() if l.startswith(str(scen))]
    assert any("'mrp[1]'" in l and "is output" in l and "needs input" in l for l in lines)
    assert any("'tau[1]'" in l and "is input" in l and "needs output" in l for l in lines)
    assert any("'spin[1..3]'" in l for l in lines)
    assert any("no_such_thing" in l for l in lines)
    assert all(":5:" in l or ":6:" in l or ":7:" in l for l in lines)       # at the entry's lines
    assert not (tmp_path / "x.mcap").exists()
