"""swarm-run end to end: outputs, summary, exit codes, and what is (not) written on errors."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata, read_attachment
from swarm_fmu_runner.cli.swarm_run import main

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]


def test_run_writes_the_log_and_prints_the_summary(paper, fmu_dir, tmp_path, capsys):
    out = tmp_path / "run.mcap"
    rc = main([str(paper), "--set", "simulation.t_end=1", "--fmu-dir", str(fmu_dir), "-o", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "settle 0.01 deg" in text and "sat1-sat2" in text and "real-time factor" in text
    frames = read_mcap(out)
    assert {"/sat/sat1/state", "/reference", "/pairs", "/link/sat2/sat1", "/tf"} <= set(frames)
    st = frames["/sat/sat1/state"]
    assert len(st) == 11 and st.index[-1] == pytest.approx(1.0)            # log_every 10 at h = 0.01
    assert st["theta_err_deg"].iloc[0] == pytest.approx(143.95, abs=0.05)    # 216 deg the long way -> 144
    meta = read_metadata(out)["swarm_fmu"]
    assert meta["engine"] == "fmu" and meta["scenario"] == "paper" and meta["h"] == 0.01
    assert meta["t_end"] == 1.0 and meta["substeps"] == 1 and meta["overrides"] == ["simulation.t_end=1"]
    assert read_attachment(out, "scenario.yaml") == paper.read_bytes()


def test_bad_scenario_lists_every_problem_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = Path(__file__).resolve().parents[2].joinpath("scenarios", "paper.yaml").read_text()
    text = text.replace("  a: 0.6", "  a: -0.6").replace("  alpha: 5/7", "  alpha: 1.5")
    bad.write_text(text)
    out = tmp_path / "out.mcap"
    out.write_bytes(b"previous result")
    p = subprocess.run(SWARM_RUN + [str(bad), "-o", str(out)], capture_output=True, text=True)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [l for l in p.stderr.splitlines() if l.startswith(str(bad))]
    assert any(":controller.a:" in l.replace(" ", "") or "controller.a" in l for l in lines)
    assert any("controller.alpha" in l for l in lines)
    assert all(l.split(":")[1].isdigit() for l in lines)                    # file:line:...
    assert out.read_bytes() == b"previous result"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.yaml", "out.mcap"]


def test_unknown_override_is_a_usage_error(paper, tmp_path):
    p = subprocess.run(SWARM_RUN + [str(paper), "--set", "simulation.t_edn=3", "-o", str(tmp_path / "x.mcap")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "t_edn" in p.stderr and "Traceback" not in p.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("engine", ["fmu", "direct"])
def test_failure_mid_run_names_the_instance_and_time_and_keeps_a_valid_log(paper, fmu_dir, tmp_path, engine):
    out = tmp_path / "div.mcap"
    out.write_bytes(b"previous result")
    p = subprocess.run(SWARM_RUN + [str(paper), "--engine", engine, "--fmu-dir", str(fmu_dir),
                                    "--set", "simulation.h=0.5", "--set", "controller.u_max=null",
                                    "--set", "simulation.t_end=50", "--set", "simulation.log_every=1",
                                    "-o", str(out)], capture_output=True, text=True)
    assert p.returncode == 1
    assert "Traceback" not in p.stderr
    assert "'sat1.dynamics'" in p.stderr and "t = 1 s" in p.stderr and "non-finite" in p.stderr
    assert out.read_bytes() == b"previous result"
    failed = tmp_path / "div.failed.mcap"
    frames = read_mcap(failed)
    assert list(frames["/sat/sat1/state"].index) == [0.0, 0.5, 1.0]         # every step up to the failure
    assert read_metadata(failed)["swarm_fmu_status"]["status"] == "failed"


def test_fmu_dir_with_fmus_it_did_not_build_is_refused_and_left_alone(tmp_path, capsys):
    foreign = tmp_path / "theirs"
    foreign.mkdir()
    (foreign / "SatelliteDynamics.fmu").write_bytes(b"a user's own FMU")
    paper = Path(__file__).resolve().parents[2] / "scenarios" / "paper.yaml"
    code = main([str(paper), "--fmu-dir", str(foreign), "-q", "-o", str(tmp_path / "x.mcap")])
    err = capsys.readouterr().err
    assert code == 2 and "did not build" in err and "Traceback" not in err
    assert (foreign / "SatelliteDynamics.fmu").read_bytes() == b"a user's own FMU"
    assert sorted(p.name for p in foreign.iterdir()) == ["SatelliteDynamics.fmu"]
    assert not (tmp_path / "x.mcap").exists()


def test_a_first_run_says_how_long_the_build_took_and_keeps_it_out_of_the_wall_time(paper, tmp_path, capsys):
    import re
    fmus = tmp_path / "fmus"                       # empty: this run builds the FMUs into it
    args = [str(paper), "--set", "simulation.t_end=1", "--fmu-dir", str(fmus)]
    assert main(args + ["-o", str(tmp_path / "a.mcap")]) == 0
    text = capsys.readouterr().out
    m = re.search(r"wall time ([\d.]+) s .*\nbefore the run: built the FMUs and the compiled core in ([\d.]+) s", text)
    assert m, text[-600:]
    wall, build = map(float, m.groups())
    assert build > wall                            # seconds of building, not in the 1 s run's wall time
    assert main(args + ["-o", str(tmp_path / "b.mcap")]) == 0       # built now: nothing to say
    text = capsys.readouterr().out
    assert "real-time factor" in text and "before the run" not in text
