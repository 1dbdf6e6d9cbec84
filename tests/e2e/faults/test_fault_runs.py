"""The example fault scenarios end to end through swarm-run: what the /link topics show."""
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

from swarm_fmu import read_mcap
from swarm_fmu.scenario.loader import load_scenario

from .conftest import SCENARIOS

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]
NETWORK = SCENARIOS / "faults-network.yaml"


def swarm_run(scenario, out, *args):
    p = subprocess.run(SWARM_RUN + [str(scenario), "-q", "-o", str(out), *args], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "Traceback" not in p.stderr
    return out


def messages(path):
    with open(path, "rb") as fh:
        return [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


@pytest.mark.parametrize("name", ["faults-actuator", "faults-isolated", "faults-network"])
def test_example_scenarios_load(name):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    assert sc.faults is not None and all(s.controller.u_max is None for s in sc.satellites)
    assert not [w for w in sc.warnings if "faults" in w]


@pytest.fixture(scope="module")
def short_run(fmu_dir, tmp_path_factory):
    """faults-network.yaml over 35 s, every step logged, on both engines."""
    tmp = tmp_path_factory.mktemp("fault_runs")
    args = ["--set", "simulation.t_end=35", "--set", "simulation.log_every=1"]
    fmu = swarm_run(NETWORK, tmp / "fmu.mcap", "--fmu-dir", str(fmu_dir), *args)
    direct = swarm_run(NETWORK, tmp / "direct.mcap", "--engine", "direct", *args)
    return fmu, direct


def test_both_engines_log_the_same_messages_with_faults(short_run):
    fmu, direct = short_run
    assert messages(fmu) == messages(direct)


def test_dropout_loss_and_jitter_in_the_link_log(short_run):
    frames = read_mcap(short_run[1])
    sc = load_scenario(NETWORK, ["simulation.t_end=35"])
    nominal = sc.network.evaluate(sc.simulation.times())
    window = (frames["/link/sat2/sat1"].index >= 20.0 - 1e-9) & (frames["/link/sat2/sat1"].index < 30.0 - 1e-9)
    for col, link in enumerate(sc.network.links):
        df = frames[f"/link/{link.sender_name}/{link.receiver_name}"]
        assert len(df) == 3501
        np.testing.assert_array_equal(df["active"], (df["weight"] != 0) & ~df["lost"])
        np.testing.assert_array_equal(df["weight"], nominal["k_j"][:, col])
        assert not (df["held"] & ~df["lost"]).any()
        d, T = df["delay_s"].to_numpy(), nominal["delay"][:, col]
        free = ~df["clamped"].to_numpy()
        assert (d >= 0).all() and (np.abs(d[free] - T[free]) <= 0.05 + 1e-12).all()
        assert np.abs(d - np.maximum(T, 0)).max() > 0.04                        # the jitter is there
        p = 0.3 if (link.sender_name, link.receiver_name) == ("sat2", "sat1") else 0.05
        outside = df[~window] if p == 0.3 else df
        assert outside["lost"].mean() == pytest.approx(p, abs=0.03)
        if p == 0.3:
            inside = df[window]
            assert len(inside) == 1000 and inside["lost"].all() and not inside["held"].any()
            assert not inside["active"].any()
            after = df.loc[30.0:]
            assert after["active"].any() and after.loc[after["lost"], "held"].all()   # resumes; losses hold


@pytest.mark.slow
def test_silent_sender_and_dropout_into_a_satellite_over_the_whole_run(tmp_path):
    frames = read_mcap(swarm_run(NETWORK, tmp_path / "n.mcap", "--engine", "direct"))
    for receiver in ("sat1", "sat2", "sat3"):                  # sat4 silent from 80 s, hold: last
        df = frames[f"/link/sat4/{receiver}"]
        late = df.loc[81.5:]                                   # every delay from sat4 is < 1.5 s
        assert late["lost"].all() and late["held"].all() and not late["active"].any()
        early = df.loc[70:79.9]
        assert early["lost"].mean() < 0.15 and early["active"].any()   # before: 5 % loss only
    for sender in ("sat1", "sat2", "sat4"):                    # every link into sat3 down in [60, 65)
        df = frames[f"/link/{sender}/sat3"]
        inside = df.loc[60.0:64.95]
        assert len(inside) == 50 and inside["lost"].all() and not inside["held"].any()
