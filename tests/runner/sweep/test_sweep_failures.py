"""A failed run is a row with its error, never the end of the sweep; Ctrl-C keeps what finished."""
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata

# h = 0.5 s diverges at t = 1 s without the torque limit (tests/runner); alpha outside (0.5, 1)
# is refused by the loader: an "invalid" row.
SWEEP = """\
runs: 3
seed: 3
grid: {simulation.h: [0.01, 0.5]}
disperse:
  - {set: controller.alpha, uniform: [0.3, 0.9]}
"""


@pytest.mark.parametrize("workers", [0, 2])
def test_failed_and_invalid_runs_are_rows(sweep_file, fmu_dir, tmp_path, swarm_run, workers):
    out = tmp_path / "out"
    rc = swarm_run(sweep_file(SWEEP, t_end=2), "--workers", workers, "-o", out, "--fmu-dir", fmu_dir, "-q")
    assert rc == 1                                               # some run failed; all were made
    df = pd.read_csv(out / "summary.csv", keep_default_na=False)
    assert list(df["index"]) == [0, 1, 2, 3, 4, 5]
    status = dict(zip(df["index"], df["status"]))
    alpha = dict(zip(df["index"], df["controller.alpha"]))
    for k in range(6):
        if not 0.5 < alpha[k] < 1:
            assert status[k] == "invalid"
        else:
            assert status[k] == ("ok" if k < 3 else "failed")
    assert {"ok", "failed", "invalid"} <= set(status.values())
    for _, r in df.iterrows():
        if r["status"] == "invalid":
            assert "controller.alpha" in r["error"] and "--set" in r["error"] and r["mcap"] == ""
            assert not list(out.glob(f"run-{r['index']:04d}*"))
        elif r["status"] == "failed":
            assert ".dynamics' failed in fmi2DoStep at t = " in r["error"] and "diverged" in r["error"]
            assert "\n" not in r["error"]
            assert r["mcap"] == f"run-{r['index']:04d}.failed.mcap" and r["settle_1deg"] == ""
            assert read_metadata(out / r["mcap"])["swarm_fmu_status"]["status"] == "failed"
            assert f"at t = {float(r['t_reached']):g} s" in r["error"]      # the last step made
        else:
            assert r["error"] == "" and float(r["final_err_deg"]) >= 0
            assert len(read_mcap(out / r["mcap"])["/sat/sat1/state"]) == 21


def _default_sigint():
    """As in a terminal: a shell that started us in the background (CI) ignores SIGINT, and an
    ignored SIGINT stays ignored in the child, as Python itself does."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_for(path, timeout=60):
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise TimeoutError(path)
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize("workers,sig,code", [(0, signal.SIGINT, 130), (2, signal.SIGINT, 130),
                                              (0, signal.SIGTERM, 143)])
def test_ctrl_c_keeps_every_finished_run_and_their_table(sweep_file, fmu_dir, tmp_path, workers, sig, code):
    out = tmp_path / "out"
    path = sweep_file("runs: 40\nseed: 1\ndisperse:\n  - attitude: uniform\n", t_end=2)
    p = subprocess.Popen([sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(path), "--workers", str(workers),
                          "-o", str(out), "--fmu-dir", str(fmu_dir), "-q"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         preexec_fn=_default_sigint)
    try:
        _wait_for(out / "run-0002.mcap")
        if sig == signal.SIGINT:
            os.killpg(p.pid, sig)                              # what Ctrl-C in a terminal does
        else:
            os.kill(p.pid, sig)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == code, err
    assert "interrupted after" in err and "Traceback" not in err
    df = pd.read_csv(out / "summary.csv", keep_default_na=False)
    assert 3 <= len(df) < 40 and (df["status"] == "ok").all()
    finished = sorted(x.name for x in out.glob("run-*.mcap") if x.name.count(".") == 1)
    late = sorted(set(finished) - set(df["mcap"]))                 # finished in a worker during shutdown
    assert set(df["mcap"]) <= set(finished) and len(late) <= workers
    assert all(f"{name} finished during the shutdown" in err for name in late)
    for name in finished:
        assert read_metadata(out / name)["swarm_fmu_status"]["status"] == "ok"
    assert not list(out.glob(".*.part"))                         # in-flight logs closed as interrupted


@pytest.mark.parametrize("sweep,message", [
    ("grid: {controller.a: [0.6, -1]}\n", "a grid point of the sweep is not a valid scenario"),
    ("disperse:\n  - {attitude: uniform, satellites: [sat9]}\n", "no satellite named sat9"),
])
def test_a_sweep_that_cannot_be_planned_runs_nothing(sweep_file, tmp_path, capsys, swarm_run, sweep, message):
    out = tmp_path / "out"
    assert swarm_run(sweep_file(sweep), "-o", out, "--workers", 0) == 2
    err = capsys.readouterr().err
    assert message in err and "nothing was run" in err
    assert not out.exists()
