"""McapRecorder.gather / write_raw (mcaplog/gathered.py): a step taken straight from a plant's
values and the network's link bytes writes the bytes write_step writes from the same step, in
both of its forms (Python for a small swarm, numpy for a large one), with every pair or a
subset, NaN, inf and -0.0 included; /pairs computed over all pairs at once
(analysis.pair_angles_deg_of) is pair_angles_deg bit for bit; a step it cannot take is refused
with a clear error and nothing written."""
import struct

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from swarm_fmu.analysis import pair_angles_deg, pair_angles_deg_of
from swarm_fmu.mcaplog import LinkColumns, McapRecorder, gathered, read_mcap
from swarm_fmu.mcaplog.writer import _pair_names


def _same(a, b):
    return all(struct.pack("<d", x) == struct.pack("<d", y) or (x != x and y != y) for x, y in zip(a, b)) \
        and len(a) == len(b)


def test_pair_angles_over_all_pairs_at_once_are_pair_angles_deg_bit_for_bit():
    rng = np.random.default_rng(3)
    shadowed = 0
    for trial in range(300):
        n = int(rng.integers(4, 30))
        S = rng.uniform(-1, 1, (n, 3)) * [1e-9, 1e-3, 0.3, 1.0, 3.0, 1e3][trial % 6]
        if trial % 4 == 0:            # a pair that relative() takes through the shadow set: den = 0
            S[2] = -S[1] / (S[1] @ S[1])
        if trial % 7 == 0:
            S[0] = [np.nan, 0.0, 0.0]
        if trial % 13 == 0:
            S[3] = [np.inf, 1.0, 0.0]
        if trial % 5 == 0:
            S[1] = S[0]
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        i, j = np.array(pairs).T
        with np.errstate(all="ignore"):
            r, b = S[i], S[j]
            den = 1.0 + (r * r).sum(1) * (b * b).sum(1) + 2.0 * (r * b).sum(1)
        shadowed += int((np.abs(den) < 1e-9).sum())
        assert _same(pair_angles_deg_of(S, i, j).tolist(), pair_angles_deg(S.tolist(), pairs)), trial
    assert shadowed >= 50             # the shadow-set branch was taken, not only the common one


def _plant(n, rng, size_extra=7):
    """A plant's values of n satellites at scattered slots; the layout gather() is told."""
    size = 22 * n + 6 + size_extra
    perm = rng.permutation(size)
    layout = [perm[22 * i:22 * (i + 1)].tolist() for i in range(n)]
    ref = perm[22 * n:22 * n + 6].tolist()
    extras = [int(perm[-1]), int(perm[-2]), int(perm[0]), int(perm[-3])]
    return size, perm, layout, ref, extras


@pytest.fixture(params=["python", "compiled"])
def encoder(request):
    """write_raw's encoder: None (gathered.py and chunk.py in Python) or the compiled one's path."""
    return None if request.param == "python" else request.getfixturevalue("stepc")


@pytest.mark.parametrize("form", ["python", "numpy", "python, numpy pairs"])
@pytest.mark.parametrize("subset", [False, True])
def test_write_raw_writes_write_steps_bytes(tmp_path, monkeypatch, form, subset, encoder):
    n = 9
    sats = tuple(f"s{k}" for k in range(n))
    links = tuple((sats[k], sats[(k + 1) % n]) for k in range(n)) + (("s0", "s5"),)
    L = len(links)
    comps = [("/sat/s0/wheels", (("h_B", 3), ("power", 1)))]
    every = [(i, j) for i in range(n) for j in range(i + 1, n)]
    idx = [p for p in every if (p[1] - p[0]) % 3 == 1] if subset else every
    names = [f"{sats[i]}-{sats[j]}" for i, j in idx] if subset else None
    monkeypatch.setattr(gathered, "NUMPY_FROM", 0 if form == "numpy" else 10**6)
    monkeypatch.setattr(gathered, "NUMPY_PAIRS_FROM", 0 if "numpy" in form else 10**6)
    rng = np.random.default_rng(7)
    size, perm, layout, ref, extras = _plant(n, rng)
    a = McapRecorder(tmp_path / "a.mcap", sats, links, components=comps, pairs=names, chunk_size=20_000)
    b = McapRecorder(tmp_path / "b.mcap", sats, links, components=comps, pairs=names, chunk_size=20_000,
                     stepc=encoder)
    b.measures_pairs(None if not subset else idx)
    b.gather(size, layout, ref, extras)
    assert b._gathered._numpy is (form == "numpy")
    assert (b._encoder is None) is (encoder is None)
    for k in range(120):
        v = (rng.random(size) * 0.8 - 0.4)
        v[perm[3]], v[perm[5]], v[perm[30]] = np.nan, -0.0, np.inf     # a state, a sigma, another
        if k % 9 == 0:               # a pair through the shadow set
            s1 = v[layout[1][:3]]
            v[layout[2][:3]] = -s1 / (s1 @ s1)
        cols = (rng.random(L), np.where(rng.random(L) < 0.3, 0.0, 1.0), rng.random(L) < 0.8,
                rng.random(L) < 0.2, rng.random(L) < 0.1, rng.random(L) < 0.1)
        vals = v.tolist()
        states = [tuple(vals[i] for i in ix) for ix in layout]
        with np.errstate(all="ignore"):
            a.write_step(k * 10_000_000, states, ([vals[i] for i in ref[:3]], [vals[i] for i in ref[3:]]),
                         pair_angles_deg([s[0:3] for s in states], idx), LinkColumns(*cols),
                         [vals[i] for i in extras])
        b.write_raw(k * 10_000_000, v.tobytes(), np.concatenate(cols[:2]).tobytes(),
                    np.concatenate(cols[2:]).astype(np.uint8).tobytes())
    a.close()
    b.close()
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    log = read_mcap(tmp_path / "b.mcap")
    assert len(log["/pairs"]) == 120 and len(log["/tf"]) == 120 * (n + 1)
    assert list(log["/pairs"].columns) == [f"{sats[i]}-{sats[j]}" for i, j in idx]


def test_a_step_write_raw_cannot_take_is_refused_and_nothing_is_written(tmp_path, swarm, encoder):
    n = 22 * len(swarm.SATS)
    layout = [range(22 * i, 22 * (i + 1)) for i in range(len(swarm.SATS))]
    links = (bytes(16 * len(swarm.LINKS)), bytes(4 * len(swarm.LINKS)))
    rec = McapRecorder(tmp_path / "x.mcap", swarm.SATS, swarm.LINKS, stepc=encoder)
    rec.write_step(*swarm.step(0))
    with pytest.raises(ValueError, match="write_raw before gather"):
        rec.write_raw(10_000_000, bytes(8 * (n + 6)), *links)
    rec.gather(n + 6, layout, range(n, n + 6))
    with pytest.raises(ValueError, match="write_raw before measures_pairs"):
        rec.write_raw(10_000_000, bytes(8 * (n + 6)), *links)
    with pytest.raises(ValueError, match="pairs=None before measures_pairs"):
        rec.write_step(*swarm.step(1)[:3], None, swarm.step(1)[4])
    with pytest.raises(ValueError, match="not the \\(i, j\\) of the 3 pairs"):
        rec.measures_pairs([(0, 1), (1, 2)])
    with pytest.raises(ValueError, match="not the \\(i, j\\) of the 3 pairs"):
        rec.measures_pairs([(0, 1), (0, 2), (2, 1)])
    rec.measures_pairs(None)          # after gather: the gather is made again with the pairs
    with pytest.raises(ValueError, match="not the 72 doubles gather declared"):
        rec.write_raw(10_000_000, bytes(8 * (n + 5)), *links)
    with pytest.raises(ValueError, match="not 16 and 4 per link"):
        rec.write_raw(10_000_000, bytes(8 * (n + 6)), bytes(16), links[1])
    with pytest.raises(TypeError, match="bytes"):
        rec.write_raw(10_000_000, [0.0] * (n + 6), *links)
    with pytest.raises(ValueError, match="non-decreasing"):
        rec.write_raw(-1, bytes(8 * (n + 6)), *links)
    with pytest.raises(ValueError, match="in the 72 values"):
        rec.gather(n + 6, layout, range(n + 1, n + 7))
    with pytest.raises(ValueError, match="22 indexes per satellite"):
        rec.gather(n + 6, layout[:2], range(n, n + 6))
    assert rec.steps == 1             # nothing written by a refused step
    rec.write_raw(10_000_000, struct.pack(f"{n + 6}d", *([0.1] * (n + 6))), *links)
    rec.write_step(*swarm.step(2)[:3], None, swarm.step(2)[4])     # pairs measured here too
    rec.close()
    pairs = read_mcap(tmp_path / "x.mcap")["/pairs"]
    assert len(pairs) == 3
    assert _same(pairs.iloc[2].tolist(), pair_angles_deg([s[0] for s in swarm.step(2)[1]]))
    assert pairs.iloc[1].tolist() == [0.0, 0.0, 0.0]      # the raw step: every sigma 0.1, 0.1, 0.1


@settings(max_examples=300, deadline=None)
@given(st.lists(st.text("ab-", min_size=1, max_size=4), min_size=1, max_size=6, unique=True), st.data())
def test_the_pairs_asked_for_are_found_by_name_as_by_filtering_every_pair(sats, data):
    """writer._pair_names from the names asked for (names with '-' in them too, and names
    that are no pair) gives the pairs, in pair order, that filtering all of them gives."""
    every = [f"{a}-{b}" for i, a in enumerate(sats) for b in sats[i + 1:]]
    named = st.sampled_from(every) if every else st.nothing()
    want = set(data.draw(st.lists(named | st.text("ab-", max_size=6), max_size=8)))
    assert _pair_names(sats, None) == tuple(every)
    assert _pair_names(sats, want) == tuple(p for p in every if p in want)
