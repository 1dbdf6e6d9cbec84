"""A run whose FMU fails: exit 1, which instance, what time, its own log, the MCAP finalized and
readable up to that time, every other instance terminated and freed, a fatal one left alone.

The failing FMU is SwarmTestProbe (swarm_fmu_test_probe.py) added as an 11th instance to the
paper swarm (_probe_run.py runs it in a subprocess, so a crash at clean-up cannot hide).
The dynamics FMU's own failure (divergence) is tests/runner/test_runner_cli.py's.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata

HERE = Path(__file__).resolve().parent
OTHERS = ["reference"] + [f"sat{i}.{part}" for i in range(1, 5) for part in ("dynamics", "controller")]


def probe_run(probe_fmu, out, fmu_dir, mode, fail_time):
    p = subprocess.run([sys.executable, str(HERE / "_probe_run.py"), str(probe_fmu), str(out), str(fmu_dir),
                        str(mode), str(fail_time)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr                  # no crash while cleaning up
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("mode, status, log_line", [
    (0, "discard", "[error] probe: deliberate failure at t=0.5"),
    (1, "fatal", "RuntimeError('probe: deliberate exception at t=0.5')"),
])
def test_failing_fmu_is_named_with_time_and_log_and_the_rest_is_cleaned_up(
        probe_fmu, fmu_dir, tmp_path, mode, status, log_line):
    out = tmp_path / "probe.mcap"
    out.write_bytes(b"previous result")
    r = probe_run(probe_fmu, out, fmu_dir, mode, 0.5)
    assert r["code"] == 1
    err = r["stderr"]
    assert "Traceback" not in err
    assert f"FMU instance 'probe' failed in fmi2DoStep at t = 0.5 s (status {status})" in err
    assert log_line in err                               # the instance's own log, through the FMI logger
    assert "run failed after t = 0.5 s; partial log kept:" in err
    for name in OTHERS:
        assert r["calls"][name] == ["terminate", "freeInstance"], name
    assert r["calls"]["probe"] == ([] if status == "fatal" else ["terminate", "freeInstance"])
    assert out.read_bytes() == b"previous result"
    failed = tmp_path / "probe.failed.mcap"
    frames = read_mcap(failed)                           # finalized: summary, indexes, CRCs
    t = frames["/sat/sat1/state"].index.to_numpy()
    np.testing.assert_allclose(t, np.arange(51) * 0.01, rtol=0, atol=1e-12)   # every step up to t = 0.5
    assert all(len(frames[f"/sat/sat{i}/state"]) == 51 for i in range(1, 5)) and len(frames["/tf"]) == 5 * 51
    status_md = read_metadata(failed)["swarm_fmu_status"]
    assert status_md["status"] == "failed" and status_md["steps"] == 51 and status_md["t_last_ns"] == 500_000_000
    assert "FMU instance 'probe' failed" in status_md["message"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["probe.failed.mcap", "probe.mcap"]   # no .part left


def test_probe_that_does_not_fail_changes_nothing(probe_fmu, fmu_dir, tmp_path):
    r = probe_run(probe_fmu, tmp_path / "ok.mcap", fmu_dir, 0, 1e9)
    assert r["code"] == 0 and r["stderr"] == ""
    assert all(calls == ["terminate", "freeInstance"] for calls in r["calls"].values())
    assert len(read_mcap(tmp_path / "ok.mcap")["/sat/sat1/state"]) == 201
