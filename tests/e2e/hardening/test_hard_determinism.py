"""Determinism: the same scenario and seed give byte-identical MCAP message data.

The file carries no wall-clock time either (metadata: version, scenario, h, t_end, seed, engine,
...; status: steps, t_last_ns; attachment times 0), so two runs of the same scenario are the same
file, byte for byte; across engines only the `engine` metadata differs.
"""
import subprocess
import sys

from mcap.reader import make_reader

from swarm_fmu.mcaplog.reader import read_metadata

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]


def messages(path):
    with open(path, "rb") as fh:
        return [(ch.topic, m.log_time, m.publish_time, m.sequence, m.data)
                for _, ch, m in make_reader(fh).iter_messages(log_time_order=False)]


def swarm_run(paper, out, *args):
    p = subprocess.run(SWARM_RUN + [str(paper), "-q", "-o", str(out), "--set", "simulation.t_end=3", *args],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return out


def test_same_scenario_and_seed_give_identical_messages_and_files(paper, fmu_dir, tmp_path):
    fmu = ["--fmu-dir", str(fmu_dir)]
    a = swarm_run(paper, tmp_path / "a.mcap", *fmu)
    b = swarm_run(paper, tmp_path / "b.mcap", *fmu)
    ma, mb = messages(a), messages(b)
    assert len(ma) == 31 * (4 + 1 + 1 + 12 + 5)          # 31 logged steps x (states, ref, pairs, links, tf)
    assert ma == mb
    assert a.read_bytes() == b.read_bytes()              # no wall time anywhere in the file
    meta = read_metadata(a)
    assert set(meta["swarm_fmu"]) == {"version", "scenario", "h", "t_end", "seed", "engine", "log_every", "substeps",
                                     "overrides", "fmus"}
    assert set(meta["swarm_fmu_status"]) == {"status", "steps", "t_last_ns"}

    d = swarm_run(paper, tmp_path / "d.mcap", "--engine", "direct")
    assert messages(d) == ma                             # the engines agree bit for bit
    assert read_metadata(d)["swarm_fmu"] == {**meta["swarm_fmu"], "engine": "direct", "fmus": {}}   # no FMU


def test_random_faults_are_reproducible_from_the_seed(paper, fmu_dir, tmp_path):
    faults = ["--set", "controller.u_max=null", "--set", "faults.packet_loss=[{probability: 0.3}]",
              "--set", "faults.jitter=[{amplitude: 0.2}]", "--engine", "direct"]
    a = messages(swarm_run(paper, tmp_path / "a.mcap", *faults))
    b = messages(swarm_run(paper, tmp_path / "b.mcap", *faults))
    c = messages(swarm_run(paper, tmp_path / "c.mcap", *faults, "--set", "simulation.seed=1"))
    assert a == b
    links = [x for x in a if x[0].startswith("/link/")]
    assert links != [x for x in c if x[0].startswith("/link/")]
    assert sum(b'"lost":true' in x[4] for x in links) > 0.2 * len(links)
