"""Write errors while logging (a fault-injecting writer: ENOSPC, EIO, EROFS, EPERM at every
stage), .part files left by killed runs, and the pre-run path probe. The same faults on real
file systems (a full tmpfs, a folder made immutable) are tests/e2e/hardening/test_hard_output_faults.py."""
import errno
import os
import subprocess
import sys
import textwrap

import pytest
from mcap.reader import make_reader

from swarm_fmu.mcaplog import read_mcap, read_metadata
from swarm_fmu.mcaplog import recovery as W
from swarm_fmu.mcaplog.writer import McapRecorder, McapWriteError, clean_stale_parts, probe_path


def names(folder):
    return sorted(p.name for p in folder.iterdir())


def strict(path):
    """Messages of a complete MCAP, read through its summary with every CRC checked."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        n = sum(1 for _ in reader.iter_messages())
        assert n == summary.statistics.message_count
        return summary, n


class Faults:
    """Replaces recovery._write: after ``budget`` more bytes every write fails with ``code``
    (a partial write first, as a full disk does), until ``heal()``."""

    def __init__(self, monkeypatch, code=errno.ENOSPC):
        self.code, self.budget, self.failures = code, None, 0
        monkeypatch.setattr(W, "_write", self)

    def __call__(self, fd, data):
        if self.budget is not None:
            if self.budget <= 0:
                self.failures += 1
                raise OSError(self.code, os.strerror(self.code))
            data = data[:self.budget]
            self.budget -= len(data)
        return os.write(fd, data)

    def fail_after(self, nbytes):
        self.budget = nbytes

    def heal(self):
        self.budget = None


MSGS_PER_STEP = 3 + 1 + 1 + 3 + 4     # states, /reference, /pairs, links, /tf


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EIO, errno.EROFS])
def test_error_in_a_chunk_keeps_every_complete_chunk_as_failed_mcap(tmp_path, swarm, monkeypatch, code):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"previous good log")
    faults = Faults(monkeypatch, code)
    rec = McapRecorder(path, swarm.SATS, swarm.LINKS, chunk_size=4096)
    k = 0
    while rec._good[1] < 10:                      # a few complete chunks
        rec.write_step(*swarm.step(k))
        k += 1
    good_steps = rec._good[1]
    faults.fail_after(1000)                       # the next chunk gets 1000 bytes, then ENOSPC
    with pytest.raises(McapWriteError) as e:
        while True:
            rec.write_step(*swarm.step(k))
            k += 1
    err = e.value
    assert err.errno == code and err.doing == "writing" and err.file == rec.part_path
    assert err.t_ns == (k) * swarm.H_NS            # the step whose chunk failed
    with pytest.raises(McapWriteError):           # writing on is refused with the same error
        rec.write_step(*swarm.step(k + 1))
    if code != errno.EROFS:
        faults.heal()          # the cut-back freed the failed chunk's bytes (EROFS: writes still fail)
    with pytest.raises(McapWriteError) as e2:
        rec.close("ok")
    kept = tmp_path / "run.failed.mcap"
    assert e2.value is err and err.kept == kept and err.steps_kept == good_steps
    assert names(tmp_path) == ["run.failed.mcap", "run.mcap"]        # no .part
    assert path.read_bytes() == b"previous good log"
    if code == errno.EROFS:    # no summary could be written: the cut-back file, whole chunks only
        assert not err.finalized and os.path.getsize(kept) == rec._good[0]
        with pytest.warns(UserWarning):
            assert len(read_mcap(kept)["/reference"]) == good_steps
        return
    assert err.finalized
    summary, n = strict(kept)
    assert n == good_steps * MSGS_PER_STEP                            # whole steps only
    assert list(read_mcap(kept)["/reference"].index) == [j * 0.01 for j in range(good_steps)]
    st = read_metadata(kept)["swarm_fmu_status"]
    assert st["status"] == "failed" and st["steps"] == good_steps
    assert st["t_last_ns"] == (good_steps - 1) * swarm.H_NS and os.strerror(code) in st["message"]


def test_disk_full_until_the_end_still_finishes_after_cutting_back(tmp_path, swarm, monkeypatch):
    """The cut-back frees the failed chunk's bytes; the summary is written in their place."""
    faults = Faults(monkeypatch)
    rec = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS, chunk_size=4096)
    for k in range(40):
        rec.write_step(*swarm.step(k))
    size_ok = rec._good[0]
    faults.fail_after(0)
    with pytest.raises(McapWriteError) as e:
        rec.close("ok")                           # the last chunk does not fit
    err = e.value
    assert err.doing == "finishing" and err.kept == tmp_path / "r.failed.mcap"
    assert not err.finalized                      # no byte left at all: kept unindexed, cut back
    assert names(tmp_path) == ["r.failed.mcap"]
    assert os.path.getsize(err.kept) == size_ok
    with pytest.warns(UserWarning):
        dfs = read_mcap(err.kept)                 # a linear scan reads every complete chunk
    assert len(dfs["/reference"]) == err.steps_kept > 0


def test_fsync_error_at_close_is_a_failed_log(tmp_path, swarm, monkeypatch):
    rec = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS, chunk_size=4096)
    for k in range(30):
        rec.write_step(*swarm.step(k))
    calls = []

    def fsync(fd):
        calls.append(fd)
        if len(calls) == 1:
            raise OSError(errno.EIO, "Input/output error")
    monkeypatch.setattr(W.os, "fsync", fsync)
    with pytest.raises(McapWriteError) as e:
        rec.close("ok")
    assert e.value.errno == errno.EIO and e.value.finalized
    assert names(tmp_path) == ["r.failed.mcap"]
    strict(tmp_path / "r.failed.mcap")


def test_rename_refused_keeps_the_complete_part_and_the_next_recorder_recovers_it(tmp_path, swarm, monkeypatch):
    """A folder made immutable mid-run: nothing can be renamed or removed in it; the complete
    log stays as its .part (named in the error) and the next recorder for the path recovers it."""
    rec = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    for k in range(5):
        rec.write_step(*swarm.step(k))

    def refuse(a, b):
        raise PermissionError(errno.EPERM, "Operation not permitted")
    with monkeypatch.context() as m:
        m.setattr(W.os, "replace", refuse)
        with pytest.raises(McapWriteError) as e:
            rec.close("ok")
    err = e.value
    assert err.doing == "renaming" and err.errno == errno.EPERM
    assert err.kept == rec.part_path and err.finalized and err.steps_kept == 5
    assert names(tmp_path) == [rec.part_path.name]
    again = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    assert [(a, b) for a, b, _ in again.stale_parts] == [(rec.part_path, tmp_path / "r.recovered.mcap")]
    again.close()
    assert names(tmp_path) == ["r.mcap", "r.recovered.mcap"]
    assert read_metadata(tmp_path / "r.recovered.mcap")["swarm_fmu_status"]["status"] == "ok"
    assert len(read_mcap(tmp_path / "r.recovered.mcap")["/reference"]) == 5


def test_creating_the_part_fails_cleanly(tmp_path, swarm):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(McapWriteError) as e:
        McapRecorder(blocker / "r.mcap", swarm.SATS, swarm.LINKS)
    assert e.value.doing == "creating" and e.value.kept is None
    assert names(tmp_path) == ["file"]


KILLED = textwrap.dedent("""
    import os, sys
    from swarm_fmu.mcaplog import McapRecorder
    rec = McapRecorder(sys.argv[1], ["a", "b"], [("b", "a")], chunk_size=4096)
    v = [0.1, -0.0, 1e-300]
    for k in range(300):
        rec.write_step(k * 1000, [(v, v, v, v, 1.0, v, v, v)] * 2, (v, v), [1.0], [(0.5, 1.0, True, False)])
    os.kill(os.getpid(), 9)
""")


def test_a_part_left_by_a_killed_run_is_removed_by_the_next_one(tmp_path, swarm):
    path = tmp_path / "k.mcap"
    p = subprocess.run([sys.executable, "-c", KILLED, str(path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == -9, p.stderr
    [part] = [n for n in names(tmp_path) if n.endswith(".part")]
    rec = McapRecorder(path, swarm.SATS, swarm.LINKS)
    assert [(a.name, b) for a, b, _ in rec.stale_parts] == [(part, None)] and rec.stale_parts[0][2] > 0
    rec.close()
    assert names(tmp_path) == ["k.mcap"]


def test_a_live_recorders_part_is_left_alone(tmp_path, swarm):
    first = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    assert clean_stale_parts(tmp_path / "r.mcap") == []          # it holds its flock
    second = McapRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    assert second.stale_parts == [] and first.part_path.exists()
    first.write_step(*swarm.step(0))
    assert first.close() == tmp_path / "r.mcap"
    second.close("failed")
    assert names(tmp_path) == ["r.failed.mcap", "r.mcap"]


def test_probe_refuses_what_cannot_hold_the_log_and_creates_nothing(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("x")
    before = names(tmp_path)
    with pytest.raises(IsADirectoryError):
        probe_path(tmp_path / "d")
    with pytest.raises(NotADirectoryError):
        probe_path(tmp_path / "f" / "r.mcap")
    with pytest.raises(OSError, match="too long"):
        probe_path(tmp_path / ("x" * 250 + ".mcap"))
    if os.path.exists("/dev/null"):
        with pytest.raises(OSError, match="not a regular file"):
            probe_path("/dev/null")
    if os.path.isdir("/proc/self"):
        with pytest.raises(OSError, match="cannot create a file in /proc"):
            probe_path("/proc/x.mcap")
    probe_path(tmp_path / "new" / "deeper" / "r.mcap")          # folders that a run would make
    probe_path(tmp_path / "f")                                    # an existing file is replaced
    assert names(tmp_path) == before
