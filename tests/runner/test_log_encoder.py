"""swarm-run writes its log with the compiled step encoder where it is built (assemble.open_recorder
passes it on), from the plant's values (the FMU engine's: write_raw) or from lists (the direct
engine's: write_step), and the log is the one the Python encoder writes, byte for byte."""
from pathlib import Path

import pytest

from swarm_fmu.mcaplog import writer
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_fmus.compiled_pyx import LOG
from swarm_fmu_runner.assemble import execute

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
CASES = {"ring": ("ring-64.yaml", ["satellites.generate.count=20"], "fmu"),     # /pairs of the links
         "wheels": ("paper-wheels.yaml", [], "fmu"),                              # extra components
         "direct": ("ring-64.yaml", ["satellites.generate.count=20"], "direct")}  # its steps as lists


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_run_uses_the_compiled_encoder_and_logs_the_same_bytes(tmp_path, monkeypatch, fmu_dir, stepc, case):
    monkeypatch.setenv("SWARM_FMU_LOG_PROCESS", "0")       # the recorder in this process, to look at
    name, sets, engine = CASES[case]
    sc = load_scenario(SCENARIOS / name, sets + ["simulation.t_end=0.5", "simulation.log_every=2"])
    used, close = [], writer.McapRecorder.close

    def closing(rec, *args, **kwargs):   # which encoders each run's recorder had: write_raw's, write_step's
        used.append((rec._encoder is not None, rec._texts is not None))
        return close(rec, *args, **kwargs)
    monkeypatch.setattr(writer.McapRecorder, "close", closing)
    a = execute(sc, tmp_path / "c.mcap", engine, fmu_dir=fmu_dir)
    monkeypatch.setattr(LOG, "path", lambda cache=None: None)
    b = execute(sc, tmp_path / "py.mcap", engine, fmu_dir=fmu_dir)
    assert used == [(engine == "fmu", True), (False, False)]
    assert a.status == b.status == "ok"
    assert (tmp_path / "c.mcap").read_bytes() == (tmp_path / "py.mcap").read_bytes()


def test_a_sweeps_runs_use_it_too(tmp_path, monkeypatch, fmu_dir, stepc):
    from swarm_fmu_runner.cli.swarm_run import main
    monkeypatch.setenv("SWARM_FMU_LOG_PROCESS", "0")
    used, close = [], writer.McapRecorder.close

    def closing(rec, *args, **kwargs):
        used.append(rec._encoder is not None)
        return close(rec, *args, **kwargs)
    monkeypatch.setattr(writer.McapRecorder, "close", closing)
    assert main([str(SCENARIOS / "montecarlo.yaml"), "-q", "--workers", "0", "--fmu-dir", str(fmu_dir),
                 "-o", str(tmp_path / "sweep"), "--set", "sweep.runs=2", "--set", "simulation.t_end=0.3"]) == 0
    assert used == [True, True]
    assert len(list((tmp_path / "sweep").glob("run-*.mcap"))) == 2
