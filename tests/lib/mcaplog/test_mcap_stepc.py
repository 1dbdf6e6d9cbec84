"""The log's compiled step encoder (mcaplog/stepc.pyx) against the Python it replaces
(gathered.py, template.py, chunk.py): the same file byte for byte, from write_raw and from
write_step, for a large swarm too (whose
Python path is numpy), names that need escaping, special floats, flags other than 0 and 1 and
chunks ended at many steps, any layout of up to 7 satellites with any floats (hypothesis), and
a disk that fills mid-run (the same .failed.mcap); a build that cannot be loaded falls back to Python with one line;
a layout the Encoder cannot take is refused."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from swarm_fmu import extension
from swarm_fmu.mcaplog import LinkColumns, McapRecorder, gathered, read_mcap
from swarm_fmu.mcaplog import template
from swarm_fmu.mcaplog.template import pieces


def _write(path, sats, links, steps, stepc, pairs=None, idx=None, comps=(), chunk_size=1 << 16, form="raw"):
    """Write ``steps`` (values, link floats, link flags) by write_raw, or (``form`` "step") the same
    steps as lists by write_step; the recorder closed. True if it had the compiled encoder."""
    n, L = len(sats), len(links)
    size = 22 * n + 6 + sum(k for _, f in comps for _, k in f)
    rec = McapRecorder(path, sats, links, pairs=pairs, components=comps, chunk_size=chunk_size, stepc=stepc)
    rec.measures_pairs(idx)
    rec.gather(size, [range(22 * i, 22 * (i + 1)) for i in range(n)], range(22 * n, 22 * n + 6),
               range(22 * n + 6, size))
    used = (rec._encoder if form == "raw" else rec._texts) is not None
    for k, (values, link_floats, link_flags) in enumerate(steps):
        t = k * 10_000_000 + 7
        if form == "raw":
            rec.write_raw(t, values, link_floats, link_flags)
            continue
        v = np.frombuffer(values).tolist()
        lf, fl = np.frombuffer(link_floats).tolist(), [bool(b) for b in link_flags]
        cols = LinkColumns(lf[:L], lf[L:], fl[:L], fl[L:2 * L], fl[2 * L:3 * L], fl[3 * L:])
        rec.write_step(t, [v[22 * i:22 * (i + 1)] for i in range(n)], (v[22 * n:22 * n + 3], v[22 * n + 3:22 * n + 6]),
                       None, cols, v[22 * n + 6:])
    rec.close()
    return used


def _steps(rng, n, L, count, size):
    out = []
    for k in range(count):
        v = rng.uniform(-1, 1, size) * [1e-300, 1e-5, 0.3, 1.0, 7.0, 1e200][k % 6]
        v[3], v[5], v[40 % size] = np.nan, -0.0, np.inf
        if k % 4 == 0 and n > 2:                  # sat2's sigma the shadow of sat1's: den = 0
            s1 = v[22:25]
            with np.errstate(all="ignore"):
                v[44:47] = -s1 / (s1 @ s1)
        flags = rng.integers(0, 3, 4 * L).astype(np.uint8)      # 2: true, as bool() reads it
        out.append((v.tobytes(), rng.uniform(0, 3, 2 * L).tobytes(), flags.tobytes()))
    return out


@pytest.mark.parametrize("n, links", [(1, "none"), (5, "all"), (130, "ring")])
def test_compiled_records_are_the_python_ones_byte_for_byte(tmp_path, stepc, n, links):
    sats = tuple(f"sat{k}" for k in range(n))
    lk = {"none": (), "all": tuple((a, b) for a in sats for b in sats if a != b),
          "ring": tuple((sats[k], sats[(k + 1) % n]) for k in range(n))}[links]
    comps = [("/sat/sat0/wheels", (("h_B", 3), ("power", 1)))]
    rng = np.random.default_rng(n)
    steps = _steps(rng, n, len(lk), 60, 22 * n + 10)
    assert not _write(tmp_path / "py.mcap", sats, lk, steps, None, comps=comps, chunk_size=30_000)
    assert _write(tmp_path / "c.mcap", sats, lk, steps, stepc, comps=comps, chunk_size=30_000)
    data = (tmp_path / "c.mcap").read_bytes()
    assert data == (tmp_path / "py.mcap").read_bytes()
    assert _write(tmp_path / "c-step.mcap", sats, lk, steps, stepc, comps=comps, chunk_size=30_000, form="step")
    assert (tmp_path / "c-step.mcap").read_bytes() == data
    log = read_mcap(tmp_path / "c.mcap")
    assert len(log[f"/sat/sat{n - 1}/state"]) == 60 and len(log["/tf"]) == 60 * (n + 1)
    if n == 130:                                  # many chunks, and numpy on the Python side
        assert data.count(b"zstd") > 10


def test_names_that_need_escaping_and_a_pair_subset(tmp_path, stepc):
    sats = ("a%s", 'b"%%', "c\\d", "é%d")
    lk = (("a%s", 'b"%%'), ("é%d", "c\\d"))
    idx = [(0, 1), (2, 3)]
    names = [f"{sats[i]}-{sats[j]}" for i, j in idx]
    steps = _steps(np.random.default_rng(1), 4, 2, 30, 22 * 4 + 6)
    _write(tmp_path / "py.mcap", sats, lk, steps, None, names, idx)
    assert _write(tmp_path / "c.mcap", sats, lk, steps, stepc, names, idx)
    assert (tmp_path / "c.mcap").read_bytes() == (tmp_path / "py.mcap").read_bytes()
    assert list(read_mcap(tmp_path / "c.mcap")["/pairs"].columns) == names


def test_template_pieces_put_back_are_the_template(tmp_path):
    rec = McapRecorder(tmp_path / "x.mcap", ("p%s", "q%%x"), (("p%s", "q%%x"),))
    tmpl = rec._template
    rec.close()
    values = [b"<%d>" % k for k in range(tmpl.count(b"%s") - tmpl.count(b"%%s"))]
    it = iter(values)
    rebuilt = b"\n".join(b"".join(p + (next(it) if k < len(ps) - 1 else b"") for k, p in enumerate(ps))
                         for ps in pieces(tmpl))
    assert rebuilt == tmpl % tuple(values)
    with pytest.raises(ValueError, match="%d is not %s"):
        pieces(b"a%db")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=40).map(lambda b: bytes(b"as%x\n"[c % 5] for c in b)))
def test_template_pieces_split_fast_as_byte_by_byte(text):
    """pieces' one split per line (lines without %%) gives the byte-by-byte reading's pieces, and
    refuses what it refuses."""
    def slow(t):
        return [template._line_pieces(line) for line in t.split(b"\n")]
    try:
        want = slow(text)
    except ValueError as e:
        with pytest.raises(ValueError) as got:
            pieces(text)
        assert str(got.value) == str(e)
    else:
        assert pieces(text) == want and (text % tuple(b"" for _ in range(sum(len(p) - 1 for p in want)))
                                         == b"\n".join(b"".join(p) for p in want))


def test_a_build_that_cannot_be_loaded_falls_back_to_python_with_one_line(tmp_path, capsys, swarm):
    bad = tmp_path / "stepc.cpython-311-x86_64-linux-gnu.so"
    bad.write_bytes(b"not an ELF file")
    n = len(swarm.SATS)
    rec = McapRecorder(tmp_path / "x.mcap", swarm.SATS, swarm.LINKS, stepc=bad)
    McapRecorder(tmp_path / "y.mcap", swarm.SATS, swarm.LINKS, stepc=bad).close()   # said once
    rec.measures_pairs(None)
    rec.gather(22 * n + 6, [range(22 * i, 22 * (i + 1)) for i in range(n)], range(22 * n, 22 * n + 6))
    assert rec._encoder is None
    rec.write_raw(0, bytes(8 * (22 * n + 6)), bytes(16 * len(swarm.LINKS)), bytes(4 * len(swarm.LINKS)))
    rec.close()
    err = capsys.readouterr().err
    assert err.count("could not be loaded") == 1 and "writing the log in Python" in err
    assert len(read_mcap(tmp_path / "x.mcap")["/pairs"]) == 1
    extension._LOADED.pop(str(bad))


def test_a_layout_the_encoder_cannot_take_is_refused(stepc):
    mod = gathered.load_stepc(stepc)
    good = dict(size=28, take=list(range(28)), pi=[], pj=[], sigmas=[0, 22], n_links=0, extras=[],
                cut=(28, 28, 28, 36), slots=list(range(36)), messages=[[b"{"] + [b","] * 35 + [b"}"]],
                channels=[1], pair_one=None, degrees=57.29577951308232)
    mod.Encoder(**good)
    for change, why in [(dict(take=list(range(1, 29))), "index out of range"),
                        (dict(sigmas=[0, 26]), "index out of range"),
                        (dict(cut=(28, 28, 28, 40)), "cut does not fit"),
                        (dict(slots=[0] * 35 + [38]), "slot out of range"),
                        (dict(messages=[[b"{", b"}"]]), "pieces do not fit"),
                        (dict(channels=[1, 2]), "one channel per message")]:
        with pytest.raises(ValueError, match=why):
            mod.Encoder(**{**good, **change})
    enc = mod.Encoder(**good)
    with pytest.raises(ValueError, match="not the 28 doubles"):
        enc.records(0, 0, bytes(8 * 27), b"", b"", 0)
    with pytest.raises(ValueError, match="made for a layout"):
        enc.text_records(0, 0, b"[1]", 0)
    texts = mod.text_encoder([[b"{", b",", b"}"]], [1])          # two values
    assert texts.text_records(5, 0, b"[1.5,true]", 0)[0][31:] == b"{1.5,true}"
    for bad, why in [(b"[1.5]", "fewer values"), (b"[1,2,3]", "more values"), (b"1,2", "not a JSON array")]:
        with pytest.raises(ValueError, match=why):
            texts.text_records(5, 0, bad, 0)
    with pytest.raises(ValueError, match="made for texts"):
        texts.records(0, 0, b"", b"", b"", 0)



@st.composite
def _layouts(draw):
    """A swarm of 1-7 satellites, any links, any pair subset, 0-2 components, a chunk size."""
    n = draw(st.integers(1, 7))
    sats = tuple(f"s{k}" for k in range(n))
    every = [(a, b) for a in sats for b in sats if a != b]
    links = tuple(draw(st.lists(st.sampled_from(every), unique=True, max_size=12))) if every else ()
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    idx = sorted(draw(st.lists(st.sampled_from(pairs), unique=True))) if pairs and draw(st.booleans()) else None
    comps = [(f"/sat/{sats[c]}/extra{c}", tuple((f"f{k}", draw(st.sampled_from([1, 3]))) for k in range(draw(st.integers(1, 3)))))
             for c in range(draw(st.integers(0, min(2, n))))]
    return sats, links, idx, comps, draw(st.sampled_from([2_000, 50_000, 1 << 20]))


_FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, -0.0, 1e-320, 5e-324])


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(layout=_layouts(), data=st.data())
def test_any_layout_and_any_floats_give_the_python_bytes(tmp_path_factory, stepc, layout, data):
    sats, links, idx, comps, chunk_size = layout
    n, L = len(sats), len(links)
    size = 22 * n + 6 + sum(k for _, f in comps for _, k in f)
    names = None if idx is None else [f"{sats[i]}-{sats[j]}" for i, j in idx]
    steps = []
    for _ in range(data.draw(st.integers(1, 12))):
        v = np.array(data.draw(st.lists(_FLOATS, min_size=size, max_size=size)))
        lf = np.array(data.draw(st.lists(_FLOATS, min_size=2 * L, max_size=2 * L)))
        flags = bytes(data.draw(st.lists(st.integers(0, 255), min_size=4 * L, max_size=4 * L)))
        steps.append((v.tobytes(), lf.tobytes(), flags))
    folder = tmp_path_factory.mktemp("any")
    with np.errstate(all="ignore"):
        _write(folder / "py.mcap", sats, links, steps, None, names, idx, comps, chunk_size)
        for form in ("raw", "step"):               # write_raw's and write_step's records in C
            assert _write(folder / f"c-{form}.mcap", sats, links, steps, stepc, names, idx, comps, chunk_size, form)
            assert (folder / f"c-{form}.mcap").read_bytes() == (folder / "py.mcap").read_bytes(), form


def test_a_disk_that_fills_mid_run_leaves_the_same_failed_log_with_either_encoder(tmp_path, stepc, monkeypatch):
    import errno
    import os

    from swarm_fmu.mcaplog import read_metadata, recovery
    from swarm_fmu.mcaplog.writer import McapWriteError
    n, sats = 3, ("a", "b", "c")
    links = (("a", "b"), ("b", "c"), ("c", "a"))
    steps = _steps(np.random.default_rng(5), n, 3, 80, 22 * n + 6)
    budget = [None]

    def write(fd, data):                      # after the budget, the disk is full
        if budget[0] is not None:
            if budget[0] <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            data = data[:budget[0]]
            budget[0] -= len(data)
        return os.write(fd, data)
    monkeypatch.setattr(recovery, "_write", write)
    got = {}
    for name, enc in (("py", None), ("c", stepc)):
        budget[0] = None
        rec = McapRecorder(tmp_path / f"{name}.mcap", sats, links, chunk_size=6000, stepc=enc)
        rec.measures_pairs(None)
        rec.gather(22 * n + 6, [range(22 * i, 22 * (i + 1)) for i in range(n)], range(22 * n, 22 * n + 6))
        assert (rec._encoder is None) is (enc is None)
        with pytest.raises(McapWriteError) as e:
            for k, step in enumerate(steps):
                if k == 40:
                    budget[0] = 3000              # the next chunk gets 3000 bytes, then ENOSPC
                rec.write_raw(k * 10_000_000, *step)
        budget[0] = None                          # the cut-back frees the failed chunk's bytes
        with pytest.raises(McapWriteError) as e2:
            rec.close("ok")
        assert e2.value is e.value and e.value.finalized
        got[name] = (e.value.t_ns, e.value.steps_kept, (tmp_path / f"{name}.failed.mcap").read_bytes())
    assert got["c"] == got["py"]
    assert 0 < got["c"][1] < 80
    assert read_metadata(tmp_path / "c.failed.mcap")["swarm_fmu_status"]["status"] == "failed"
