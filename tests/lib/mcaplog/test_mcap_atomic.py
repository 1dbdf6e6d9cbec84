"""Atomic output: .part while running, rename on close, failed/interrupted names, crashes."""
import subprocess
import sys
import textwrap

import pytest
from mcap.reader import make_reader

from swarm_fmu.mcaplog import McapRecorder, read_mcap, read_metadata


def parts(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def strict_message_count(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        return sum(1 for _ in reader.iter_messages())


def test_constructor_creates_folder_and_part_only(tmp_path, swarm):
    folder = tmp_path / "a" / "b"
    path = folder / "run.mcap"
    rec = McapRecorder(path, swarm.SATS, swarm.LINKS)
    assert folder.is_dir()
    assert not path.exists()
    [part] = parts(folder)
    assert part.startswith(".run.mcap.")
    rec.write_step(*swarm.step(0))
    assert rec.close() == path
    assert path.is_file() and parts(folder) == []
    assert sorted(p.name for p in folder.iterdir()) == ["run.mcap"]


def test_ok_replaces_previous_result_only_at_close(tmp_path, swarm):
    path = tmp_path / "run.mcap"
    old = swarm.record(path, steps=2).read_bytes()
    rec = McapRecorder(path, swarm.SATS, swarm.LINKS)
    for k in range(5):
        rec.write_step(*swarm.step(k))
    assert path.read_bytes() == old  # still the old result while running
    rec.close("ok")
    assert len(read_mcap(path)["/reference"]) == 5


@pytest.mark.parametrize("exc, status", [(RuntimeError("solver diverged"), "failed"),
                                         (KeyboardInterrupt(), "interrupted")])
def test_exception_in_with_keeps_good_file(tmp_path, swarm, exc, status):
    path = tmp_path / "run.mcap"
    old = swarm.record(path, steps=2).read_bytes()
    with pytest.raises(type(exc)):
        with McapRecorder(path, swarm.SATS, swarm.LINKS, chunk_size=2048) as rec:
            for k in range(3):
                rec.write_step(*swarm.step(k))
            raise exc
    assert path.read_bytes() == old
    bad = tmp_path / f"run.{status}.mcap"
    assert bad.is_file() and parts(tmp_path) == []
    assert strict_message_count(bad) == 3 * (3 + 1 + 1 + 3 + 4)
    dfs = read_mcap(bad)
    assert list(dfs["/reference"].index) == [0.0, 0.01, 0.02]
    assert dfs["/sat/sat3/state"]["omega_BN_B[2]"].iloc[2] == swarm.step(2)[1][2][1][1]
    status_md = read_metadata(bad)["swarm_fmu_status"]
    assert status_md["status"] == status and status_md["steps"] == 3
    if status == "failed":
        assert status_md["message"] == "RuntimeError: solver diverged"


def test_explicit_interrupted_with_message(tmp_path, swarm):
    path = tmp_path / "out" / "case.mcap"
    rec = McapRecorder(path, swarm.SATS, swarm.LINKS)
    rec.write_step(*swarm.step(0))
    final = rec.close("interrupted", message="SIGTERM at t=0.0")
    assert final == tmp_path / "out" / "case.interrupted.mcap"
    assert not path.exists()
    assert read_metadata(final)["swarm_fmu_status"] == {
        "status": "interrupted", "steps": 1, "t_last_ns": 0, "message": "SIGTERM at t=0.0"}


def test_close_rules(tmp_path, swarm):
    rec = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    with pytest.raises(ValueError, match="status"):
        rec.close("done")
    assert not rec.closed  # a bad status does not close
    first = rec.close()
    assert rec.close("failed") == first  # second close: no-op, same file
    assert not (tmp_path / "r.failed.mcap").exists()
    with pytest.raises(RuntimeError, match="closed"):
        rec.write_step(*swarm.step(0))


def test_zero_steps_is_a_valid_file(tmp_path, swarm):
    path = McapRecorder(tmp_path / "empty.mcap", swarm.SATS, swarm.LINKS).close()
    dfs = read_mcap(path)
    assert "/tf" in dfs and all(len(df) == 0 for df in dfs.values())
    assert read_metadata(path)["swarm_fmu_status"]["steps"] == 0


CRASH = textwrap.dedent("""
    import os, sys
    from swarm_fmu.mcaplog import McapRecorder
    sats = ["sat1", "sat2"]
    rec = McapRecorder(sys.argv[1], sats, [("sat2", "sat1")], metadata={"seed": "3"}, chunk_size=4096)
    v = [0.1, -0.0, 1e-300]
    for k in range(1000):
        rec.write_step(k * 1000, [(v, v, v, v, k / 7, v, v, v)] * 2, (v, v), [float(k)], [(0.5, 1.0, True, False)])
    os._exit(3)  # hard crash: no close, no flush of Python's buffer, no atexit
""")


def test_hard_crash_leaves_readable_part(tmp_path):
    path = tmp_path / "crash.mcap"
    proc = subprocess.run([sys.executable, "-c", CRASH, str(path)], capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    assert not path.exists()
    [part] = parts(tmp_path)
    with pytest.warns(UserWarning, match="no summary"):
        dfs = read_mcap(tmp_path / part)
    ref = dfs["/reference"]
    assert 0 < len(ref) < 1000  # complete chunks survive, the open chunk is lost
    n = len(ref)
    assert list(ref.index) == [k * 1000 / 1e9 for k in range(n)]
    assert list(dfs["/sat/sat2/state"]["theta_err_deg"]) == [k / 7 for k in range(n)]
    assert str(dfs["/sat/sat1/state"]["sigma_BN[2]"].iloc[-1]) == "-0.0"
    with pytest.warns(UserWarning):
        assert read_metadata(tmp_path / part)["swarm_fmu"] == {"seed": 3}


def test_truncated_file_reads_complete_records(tmp_path, swarm):
    path = swarm.record(tmp_path / "t.mcap", steps=60, chunk_size=2048)
    with open(path, "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    cut = chunks[3].chunk_start_offset + chunks[3].chunk_length // 2  # in the middle of chunk 4
    cut_path = tmp_path / "cut.mcap"
    cut_path.write_bytes(path.read_bytes()[:cut])
    with pytest.warns(UserWarning, match="linear scan"):
        dfs = read_mcap(cut_path)
    full = read_mcap(path)
    n = len(dfs["/reference"])
    assert 0 < n < 60
    assert dfs["/reference"].equals(full["/reference"].iloc[:n])
