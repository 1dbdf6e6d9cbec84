"""swarm-run --from LOG.mcap re-makes a run from what its log records: a --set run of an
extends child, byte for byte."""
from pathlib import Path

import pytest

from swarm_fmu.mcaplog.reader import read_attachment

PAPER = Path(__file__).resolve().parents[2] / "scenarios" / "paper.yaml"


def swarm_run(*args):
    from swarm_fmu_runner.cli.swarm_run import main
    return main([str(a) for a in args])


@pytest.mark.parametrize("engine", ["fmu", "direct"])
def test_a_set_run_of_an_extends_child_is_remade_byte_for_byte(tmp_path, fmu_dir, engine):
    child = tmp_path / "child" / "child.yaml"
    child.parent.mkdir()
    child.write_text(f"extends: {PAPER}\nname: child\ncontroller: {{d0: 0.05}}\nsimulation: {{t_end: 3}}\n")
    first = tmp_path / "first.mcap"
    assert swarm_run(child, "-o", first, "--engine", engine, "--fmu-dir", fmu_dir, "-q",
                     "--set", "simulation.log_every=5", "--set", "satellites.sat2.omega0=[0.1, 0.2, 0.3]") == 0
    assert b"sat2" in read_attachment(first, "effective.yaml")
    child.unlink()                                     # the log alone is enough
    again = tmp_path / "again.mcap"
    assert swarm_run("--from", first, "-o", again, "--fmu-dir", fmu_dir, "-q") == 0
    assert again.read_bytes() == first.read_bytes()
    assert swarm_run("--from", first, "--fmu-dir", fmu_dir, "-q") == 0          # default: beside, never over it
    assert first.with_suffix(".remade.mcap").read_bytes() == first.read_bytes()


def test_from_a_file_that_is_not_a_run_log_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"not an mcap")
    assert swarm_run("--from", bad) == 2
    err = capsys.readouterr().err
    assert "cannot read it as an MCAP" in err and "Traceback" not in err
    assert swarm_run() == 2 and swarm_run(PAPER, "--from", bad) == 2
