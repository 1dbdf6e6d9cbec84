"""BackgroundRecorder (mcaplog/background.py): the McapRecorder in a forked process of its own.

The same bytes as in process (every argument form: nested and flat states, link tuples and
LinkColumns of numpy arrays, extras, a pairs subset measured in the child); creation errors at
once, in this process; a write error in the child raised here and the log salvaged as in
process; the simulating process killed without closing: the child finishes the log as failed;
no inherited descriptor kept open; the policy that picks it (procs_policy.background_log)."""
import errno
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest
from mcap.reader import make_reader

from swarm_fmu.analysis import pair_angles_deg
from swarm_fmu.mcaplog import LinkColumns, McapRecorder, read_mcap, read_metadata
from swarm_fmu.mcaplog import recovery
from swarm_fmu.mcaplog.background import ORPHANED, BackgroundRecorder
from swarm_fmu.mcaplog.writer import McapWriteError

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork: Linux only")


def write(cls, path, steps, swarm, **kw):
    rec = cls(path, swarm.SATS, swarm.LINKS, **kw)
    for k in range(steps):
        rec.write_step(*swarm.step(k))
    return rec.close()


def crc_checked(path):
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        return sum(1 for _ in reader.iter_messages())


@pytest.mark.parametrize("chunk_size", [1 << 20, 2048])
def test_same_bytes_as_in_process(tmp_path, swarm, chunk_size):
    a = write(McapRecorder, tmp_path / "a.mcap", 300, swarm, chunk_size=chunk_size, metadata={"k": "v"},
              attachments=[("x.yaml", b"a: 1\n", "application/yaml")])
    b = write(BackgroundRecorder, tmp_path / "b.mcap", 300, swarm, chunk_size=chunk_size, metadata={"k": "v"},
              attachments=[("x.yaml", b"a: 1\n", "application/yaml")])
    assert a == tmp_path / "a.mcap" and b == tmp_path / "b.mcap"
    assert a.read_bytes() == b.read_bytes()
    assert crc_checked(b) > 300
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap", "b.mcap"]     # no .part left


def test_pairs_measured_in_the_child_and_link_columns(tmp_path, swarm):
    """The sink's form: flat states, LinkColumns of numpy arrays, extras, a pairs subset that
    the child measures (pairs=None) with the rule the in-process path uses (pair_angles_deg)."""
    sats = ("a", "b", "c", "d")
    links = (("a", "b"), ("c", "d"))
    comps = [("/sat/a/wheels", (("h_B", 3), ("power", 1)))]
    subset, idx = ["a-c", "b-d"], [(0, 2), (1, 3)]
    rng = np.random.default_rng(5)

    def steps():
        for k in range(120):
            states = [tuple((rng.random(22) * 0.4 - 0.2).tolist()) for _ in sats]
            lc = LinkColumns(rng.random(2), np.array([1.0, 0.5]), np.array([True, False]), np.array([False, True]),
                             np.array([k % 7 == 0, False]), np.array([False, k % 5 == 0]))
            yield k * 10_000_000, states, (np.array([0.1, 0.2, 0.3]), [0.0, 0.0, 0.01]), lc, rng.random(4).tolist()
    kw = dict(components=comps, pairs=subset)
    with McapRecorder(tmp_path / "a.mcap", sats, links, **kw) as rec:
        for t, st, ref, lc, ex in steps():
            rec.write_step(t, st, ref, pair_angles_deg([s[0:3] for s in st], idx), lc, ex)
    rng = np.random.default_rng(5)
    bg = BackgroundRecorder(tmp_path / "b.mcap", sats, links, **kw)
    bg.measures_pairs(idx)
    for t, st, ref, lc, ex in steps():
        bg.write_step(t, st, ref, None, lc, ex)
    bg.close()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    assert bg.pair_names == ("a-c", "b-d") and bg.steps == 120


def test_cannot_create_fails_at_once_here(tmp_path, swarm):
    with pytest.raises(McapWriteError) as e:
        BackgroundRecorder("/proc/nope/x.mcap", swarm.SATS, swarm.LINKS)
    assert e.value.doing == "creating" and e.value.kept is None
    with pytest.raises(ValueError, match="pairs"):
        BackgroundRecorder(tmp_path / "x.mcap", swarm.SATS, swarm.LINKS, pairs=["sat9-sat1"])
    assert list(tmp_path.iterdir()) == []


class Faults:
    """recovery._write failing once with ENOSPC after ``budget`` bytes, then writing again (room
    freed by the cut-back). Set before the fork: the child runs with its own copy."""

    def __init__(self, monkeypatch, budget):
        self.budget = budget
        monkeypatch.setattr(recovery, "_write", self)

    def __call__(self, fd, data):
        if self.budget is None:
            return os.write(fd, data)
        if self.budget <= 0:
            self.budget = None
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        data = data[:self.budget]
        self.budget -= len(data)
        return os.write(fd, data)


def test_write_error_in_the_child_comes_back_and_the_log_is_salvaged(tmp_path, swarm, monkeypatch):
    path = tmp_path / "run.mcap"
    inproc = tmp_path / "in" / "run.mcap"
    inproc.parent.mkdir()
    for cls, where in ((McapRecorder, inproc), (BackgroundRecorder, path)):
        Faults(monkeypatch, 40_000)
        rec = cls(where, swarm.SATS, swarm.LINKS, chunk_size=4096)
        with pytest.raises(McapWriteError) as e:
            for k in range(100_000):
                rec.write_step(*swarm.step(k))
                if cls is BackgroundRecorder:
                    time.sleep(0.0002)        # let the child keep up: the error comes back soon
        assert e.value.errno == errno.ENOSPC and e.value.doing == "writing"
        with pytest.raises(McapWriteError) as closing:
            rec.close("failed", "the run stopped")
        err = closing.value
        assert err.finalized and err.kept == where.with_name("run.failed.mcap")
        if cls is McapRecorder:
            want = (err.steps_kept, err.t_kept_ns, err.t_ns)
    assert (err.steps_kept, err.t_kept_ns, err.t_ns) == want      # the same cut as in process
    assert read_metadata(err.kept)["swarm_fmu_status"]["status"] == "failed"
    assert crc_checked(err.kept) > 0
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == ["run.failed.mcap"]


DIES = textwrap.dedent(r"""
    import os, signal, sys
    sys.path.insert(0, sys.argv[2])
    from conftest import step, SATS, LINKS
    from swarm_fmu.mcaplog.background import BackgroundRecorder
    rec = BackgroundRecorder(sys.argv[1], SATS, LINKS, chunk_size=4096)
    for k in range(int(sys.argv[3])):
        rec.write_step(*step(k))
    rec._flush()
    cut = {"whole": 0, "raw": 1 << 31, "marshal": 0}[sys.argv[4]] | 1000
    if sys.argv[4] != "whole":     # killed half-way through writing a frame
        os.write(rec._w, cut.to_bytes(4, "little") + bytes(10))
    print(rec._pid, flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


@pytest.mark.parametrize("cut", ["whole", "raw", "marshal"])
def test_the_simulating_process_killed_the_child_finishes_the_log(tmp_path, cut):
    """Killed between frames, or in the middle of a raw or a marshal frame: the child finishes
    the log with every whole step it received."""
    here = os.path.dirname(__file__)
    path = tmp_path / "run.mcap"
    p = subprocess.run([sys.executable, "-c", DIES, str(path), here, "500", cut], capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    child = int(p.stdout.strip())
    failed = path.with_name("run.failed.mcap")
    deadline = time.monotonic() + 30
    while not failed.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    while os.path.exists(f"/proc/{child}") and time.monotonic() < deadline:   # until it exits
        time.sleep(0.02)
    st = read_metadata(failed)["swarm_fmu_status"]
    assert st["status"] == "failed" and st["message"] == ORPHANED
    assert int(st["steps"]) == 500 and len(read_mcap(failed)["/sat/sat1/state"]) == 500
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.failed.mcap"]


def test_the_child_holds_no_other_descriptor(tmp_path, swarm):
    """A pipe opened before the fork: its reader sees EOF once this side closes its write end
    (a child keeping a copy would hide it; e.g. plant_procs' workers watch such pipes)."""
    r, w = os.pipe()
    rec = BackgroundRecorder(tmp_path / "x.mcap", swarm.SATS, swarm.LINKS)
    try:
        os.close(w)
        ready = []
        t = threading.Thread(target=lambda: ready.append(os.read(r, 1)), daemon=True)
        t.start()
        t.join(10)
        assert ready == [b""]
    finally:
        os.close(r)
        rec.close()


def test_a_refused_step_comes_back_and_the_log_ends_failed(tmp_path, swarm):
    rec = BackgroundRecorder(tmp_path / "r.mcap", swarm.SATS, swarm.LINKS)
    for k in range(3):
        rec.write_step(*swarm.step(k))
    t, states, ref, pairs, links = swarm.step(3)
    rec.write_step(t, states[:2], ref, pairs, links)          # a satellite short: McapRecorder's ValueError
    deadline = time.monotonic() + 30
    with pytest.raises(McapWriteError, match="refused the step at t_ns = 30000000"):
        k = 4
        while time.monotonic() < deadline:   # checked after each batch sent; the answer comes within moments
            rec.write_step(*swarm.step(k))
            k += 1
            time.sleep(0.001)
    final = rec.close("ok")
    assert final == tmp_path / "r.failed.mcap"
    st = read_metadata(final)["swarm_fmu_status"]
    assert st["status"] == "failed" and "refused the step" in st["message"] and st["steps"] == 3


def test_numpy_scalars_and_ints_make_the_same_bytes(tmp_path, swarm):
    """Frames carry plain values only (marshal): numpy scalars, ints and numpy arrays anywhere in a
    step are made plain with the conversions McapRecorder applies, so the bytes do not change."""
    def step(k):
        t, states, ref, pairs, links = swarm.step(k)
        states = [tuple(np.float64(x) if j % 2 else x for j, x in enumerate(
            [*st[0], *st[1], *st[2], *st[3], st[4], *st[5], *st[6], *st[7]])) for st in states]
        states[0] = tuple(int(x) if x == int(x) and abs(x) < 1e15 else x for x in states[0])
        return np.int64(t), states, (np.array(ref[0]), [np.float64(v) for v in ref[1]]), np.array(pairs), links
    for cls, name in ((McapRecorder, "a.mcap"), (BackgroundRecorder, "b.mcap")):
        rec = cls(tmp_path / name, swarm.SATS, swarm.LINKS)
        for k in range(50):
            t, st, ref, pairs, links = step(k)
            rec.write_step(int(t) if cls is McapRecorder else t, st, ref, pairs, links)
        rec.close()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()



def _raw_frames(rng, size, perm, steps=150):
    """Raw frames (t, values, link floats, link flags) of a 3-satellite plant whose values lie
    at ``perm`` (any order, scattered), NaN and -0.0 included; and the same steps as
    write_step's arguments (LinkColumns)."""
    import struct
    out = []
    for k in range(steps):
        v = (rng.random(size) * 0.6 - 0.3).tolist()
        v[perm[0]], v[perm[1]] = float("nan"), -0.0
        lost = [k % 7 == 0, False, k % 3 == 0]
        cols = ([0.1 * k, 0.2, 0.0], [1.0, 0.5, 0.0], [True, False, k % 2 == 0], [False, True, False], lost,
                [False, k % 5 == 0, False])
        raw = (struct.pack(f"{size}d", *v), np.array([*cols[0], *cols[1]], dtype=float).tobytes(),
               np.array([x for c in cols[2:] for x in c], dtype=bool).tobytes())
        out.append((k * 10_000_000, v, LinkColumns(*cols), raw))
    return out


def test_steps_gathered_in_the_child_from_the_values_make_the_same_bytes(tmp_path):
    """write_raw: the step gathered in the child from one bytes copy of a plant's values
    (gather's layout: any order, slots shared and scattered) and the links' native bytes (the
    sink's form: Network.link_bytes), NaN and -0.0 included: the bytes McapRecorder writes from
    the same values given one by one to write_step."""
    sats, links = ("a", "b", "c"), (("a", "b"), ("b", "c"), ("c", "a"))
    comps = [("/sat/a/wheels", (("h_B", 3), ("power", 1)))]
    rng = np.random.default_rng(11)
    size = 90
    perm = rng.permutation(size)
    layout = [perm[22 * i:22 * (i + 1)].tolist() for i in range(3)]
    ref, extras = perm[66:72].tolist(), [int(perm[72]), int(perm[3]), 5, int(perm[89])]
    frames = _raw_frames(rng, size, perm)
    kw = dict(components=comps)
    with McapRecorder(tmp_path / "a.mcap", sats, links, **kw) as rec:
        for t, v, lc, _ in frames:
            states = [tuple(v[i] for i in ix) for ix in layout]
            rec.write_step(t, states, ([v[i] for i in ref[:3]], [v[i] for i in ref[3:]]),
                           pair_angles_deg([s[0:3] for s in states]), lc, [v[i] for i in extras])
    raw = BackgroundRecorder(tmp_path / "c.mcap", sats, links, **kw)
    raw.measures_pairs(None)
    raw.gather(size, layout, ref, extras)
    for t, _, _, frame in frames:
        raw.write_raw(t, *frame)
    raw.close()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "c.mcap").read_bytes()
    assert raw.steps == 150
    with pytest.raises(RuntimeError, match="closed"):
        raw.write_raw(0, b"", b"", b"")


def test_values_before_gather_or_of_the_wrong_size_end_the_log_failed(tmp_path, swarm):
    n = 22 * len(swarm.SATS)
    for case, want in (("no-gather", "write_raw before gather"), ("short", "not the 72 doubles gather declared")):
        raw = BackgroundRecorder(tmp_path / f"{case}-raw.mcap", swarm.SATS, swarm.LINKS)
        raw.measures_pairs(None)
        for k in range(2):
            raw.write_step(*swarm.step(k))
        if case == "short":          # the values too short
            raw.gather(n + 6, [range(22 * i, 22 * (i + 1)) for i in range(len(swarm.SATS))], range(n, n + 6))
        raw.write_raw(20_000_000, bytes(8 * 5), bytes(16 * len(swarm.LINKS)), bytes(4 * len(swarm.LINKS)))
        assert raw.close("ok") == tmp_path / f"{case}-raw.failed.mcap"
        st = read_metadata(tmp_path / f"{case}-raw.failed.mcap")["swarm_fmu_status"]
        assert st["status"] == "failed" and want in st["message"] and st["steps"] == 2, st
    raw = BackgroundRecorder(tmp_path / "links-raw.mcap", swarm.SATS, swarm.LINKS)   # links' bytes cut wrong
    raw.measures_pairs(None)
    raw.gather(n + 6, [range(22 * i, 22 * (i + 1)) for i in range(len(swarm.SATS))], range(n, n + 6))
    raw.write_raw(0, bytes(8 * (n + 6)), bytes(16 * len(swarm.LINKS)), bytes(4 * len(swarm.LINKS)))
    raw.write_raw(10_000_000, bytes(8 * (n + 6)), bytes(16), bytes(5))
    assert raw.close("ok") == tmp_path / "links-raw.failed.mcap"
    st = read_metadata(tmp_path / "links-raw.failed.mcap")["swarm_fmu_status"]
    assert st["status"] == "failed" and "not 16 and 4 per link" in st["message"] and st["steps"] == 1, st
    raw = BackgroundRecorder(tmp_path / "gather-raw.mcap", swarm.SATS, swarm.LINKS)  # a gather that cannot fit
    raw.measures_pairs(None)
    raw.write_step(*swarm.step(0))
    raw.gather(n, [range(22 * i, 22 * (i + 1)) for i in range(len(swarm.SATS))], range(n, n + 6))
    raw.write_raw(10_000_000, bytes(8 * n), bytes(16 * len(swarm.LINKS)), bytes(4 * len(swarm.LINKS)))
    assert raw.close("ok") == tmp_path / "gather-raw.failed.mcap"
    st = read_metadata(tmp_path / "gather-raw.failed.mcap")["swarm_fmu_status"]
    assert st["status"] == "failed" and "'gather' message" in st["message"] and st["steps"] == 1, st
    rec = BackgroundRecorder(tmp_path / "c.mcap", swarm.SATS, swarm.LINKS)
    with pytest.raises(TypeError, match="bytes"):
        rec.write_raw(0, b"", [0.0], b"")
    rec.close()
