"""swarm-fmu build / validate as a user calls them."""
from swarm_fmu_runner.cli.swarm_fmu import main


def test_build_then_validate_is_clean(tmp_path, capsys):
    from swarm_fmu_fmus import compiled_pyx
    assert main(["build", "-o", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == [
        "AttitudeController.fmu", "AttitudeReference.fmu", "ReactionWheels.fmu", "SatelliteDynamics.fmu"]
    out = capsys.readouterr().out
    for ext in compiled_pyx.ALL:                                      # (None: Cython or cc missing here)
        path = ext.path()
        assert (f"built {ext.what} in C: {path}" in out) if path else ext.what not in out
    assert main(["validate", str(tmp_path)]) == 0
    assert capsys.readouterr().out.count("no problems found") == 4


def test_validate_reports_a_broken_file_without_a_traceback(tmp_path, capsys):
    bad = tmp_path / "Broken.fmu"
    bad.write_bytes(b"not a zip")
    assert main(["validate", str(bad)]) == 1
    out = capsys.readouterr().out
    assert "Broken.fmu: 1 problem(s)" in out and "not a zip" in out


def test_validate_an_empty_folder_is_a_usage_error(tmp_path):
    assert main(["validate", str(tmp_path)]) == 2
