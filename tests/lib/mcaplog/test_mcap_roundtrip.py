"""Write known values, read them back with read_mcap: bit-exact."""
import json
import math
import struct
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader

import swarm_fmu
from swarm_fmu.mcaplog import McapRecorder, read_mcap
from swarm_fmu.mcaplog import reader as reader_module

STATE_VECS = ("sigma_BN", "omega_BN_B", "sigma_BR", "omega_BR_B")
STATE_VECS2 = ("torque_cmd_B", "torque_B", "s")


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def assert_same(actual, expected):
    """Bit-for-bit equality (tells -0.0 from 0.0); any nan matches nan."""
    a, e = float(actual), float(expected)
    if math.isnan(e):
        assert math.isnan(a)
    else:
        assert bits(a) == bits(e), (a, e)


@pytest.fixture
def written(tmp_path, swarm):
    return swarm.record(tmp_path / "run.mcap", steps=5), 5


def test_topics_and_index(written, swarm):
    path, n = written
    dfs = read_mcap(path)
    expected = ({f"/sat/{s}/state" for s in swarm.SATS} | {"/reference", "/pairs", "/tf"}
                | {f"/link/{a}/{b}" for a, b in swarm.LINKS})
    assert set(dfs) == expected
    for topic, df in dfs.items():
        assert df.index.name == "t"
        assert df.index.dtype == np.float64
        rows = n * (len(swarm.SATS) + 1) if topic == "/tf" else n
        assert len(df) == rows
    assert list(dfs["/reference"].index) == [k * swarm.H_NS / 1e9 for k in range(n)]


def test_state_values_exact(written, swarm):
    path, n = written
    dfs = read_mcap(path)
    for k in range(n):
        _, states, _, _, _ = swarm.step(k)
        for name, st in zip(swarm.SATS, states):
            row = dfs[f"/sat/{name}/state"].iloc[k]
            for field, vec in zip(STATE_VECS, st[:4]):
                for i in range(3):
                    assert_same(row[f"{field}[{i + 1}]"], vec[i])
            assert_same(row["theta_err_deg"], st[4])
            for field, vec in zip(STATE_VECS2, st[5:]):
                for i in range(3):
                    assert_same(row[f"{field}[{i + 1}]"], vec[i])
    cols = list(dfs["/sat/sat1/state"].columns)
    assert cols[:3] == ["sigma_BN[1]", "sigma_BN[2]", "sigma_BN[3]"]
    assert "theta_err_deg" in cols and cols[-1] == "s[3]" and len(cols) == 22


def test_awkward_floats_survive(written, swarm):
    path, n = written
    df = read_mcap(path)["/sat/sat2/state"]
    values = {bits(v) for v in df.to_numpy(dtype=float).ravel()}
    for x in (0.1, 1e-300, -0.0, 5e-324, 1.7976931348623157e308, -2.5e-310, 0.30000000000000004):
        assert bits(x) in values, x
    written_values = set()
    for k in range(n):
        st = swarm.step(k)[1][1]
        written_values |= {bits(x) for v in st for x in (v if isinstance(v, list) else [v])}
    assert values == written_values  # e.g. no -0.0 turned into 0.0


def test_reference_pairs_links(written, swarm):
    path, n = written
    dfs = read_mcap(path)
    assert list(dfs["/pairs"].columns) == ["sat1-sat2", "sat1-sat3", "sat2-sat3"]
    for k in range(n):
        _, _, ref, pairs, links = swarm.step(k)
        r = dfs["/reference"].iloc[k]
        for i in range(3):
            assert_same(r[f"sigma_RN[{i + 1}]"], ref[0][i])
            assert_same(r[f"omega_RN_R[{i + 1}]"], ref[1][i])
        for name, v in zip(dfs["/pairs"].columns, pairs):
            assert_same(dfs["/pairs"].iloc[k][name], v)
        for (a, b), (d, w, active, clamped) in zip(swarm.LINKS, links):
            row = dfs[f"/link/{a}/{b}"].iloc[k]
            assert_same(row["delay_s"], d)
            assert_same(row["weight"], w)
            assert bool(row["active"]) == active
            assert bool(row["clamped"]) == clamped
    link = dfs["/link/sat3/sat1"]
    assert link["active"].dtype == bool and link["clamped"].dtype == bool
    assert link["clamped"].all() and not dfs["/link/sat2/sat1"]["clamped"].any()


def test_pair_names_property(tmp_path):
    rec = McapRecorder(tmp_path / "x.mcap", ["a", "b", "c", "d"])
    assert rec.pair_names == ("a-b", "a-c", "a-d", "b-c", "b-d", "c-d")
    rec.close()


def test_numpy_and_int_inputs_match_floats(tmp_path, swarm):
    """numpy arrays, np.float32 and ints are written as the same exact doubles."""
    t, states, ref, pairs, links = swarm.step(2)
    np_states = [tuple(np.array(v) if isinstance(v, list) else np.float64(v) for v in st) for st in states]
    np_states[0] = (np_states[0][0],) + (np.array([1, 2, 3]),) + np_states[0][2:]  # ints
    np_states[1] = (np_states[1][0],) + (np.array([0.1, 0.2, 0.3], dtype=np.float32),) + np_states[1][2:]
    with McapRecorder(tmp_path / "np.mcap", swarm.SATS, swarm.LINKS) as rec:
        rec.write_step(np.int64(t), np_states, tuple(np.array(v) for v in ref), np.array(pairs),
                       [(np.float64(d), np.float64(w), np.bool_(a), np.bool_(c)) for d, w, a, c in links])
    df = read_mcap(tmp_path / "np.mcap")
    s1 = df["/sat/sat1/state"].iloc[0]
    assert [s1[f"omega_BN_B[{i}]"] for i in (1, 2, 3)] == [1.0, 2.0, 3.0]
    s2 = df["/sat/sat2/state"].iloc[0]
    assert_same(s2["omega_BN_B[1]"], float(np.float32(0.1)))  # 0.10000000149011612
    assert_same(s2["theta_err_deg"], states[1][4])
    assert bool(df["/link/sat2/sat1"]["active"].iloc[0]) == links[0][2]


def test_non_finite_written_as_null(tmp_path, swarm):
    t, states, ref, pairs, links = swarm.step(0)
    st = list(states[0])
    st[1] = [math.nan, math.inf, -math.inf]
    states[0] = tuple(st)
    pairs[2] = math.nan
    with McapRecorder(tmp_path / "nan.mcap", swarm.SATS, swarm.LINKS) as rec:
        rec.write_step(t, states, ref, pairs, links)
    with open(tmp_path / "nan.mcap", "rb") as fh:
        for _, channel, msg in make_reader(fh).iter_messages(topics=["/sat/sat1/state", "/pairs"]):
            def refuse(token):
                raise AssertionError(f"non-JSON token {token} in {channel.topic}")
            decoded = json.loads(msg.data, parse_constant=refuse)
            if channel.topic == "/pairs":
                assert decoded["theta_ij_deg"]["sat2-sat3"] is None
            else:
                assert decoded["omega_BN_B"] == [None, None, None]
                assert decoded["sigma_BR"] == states[0][2]  # the rest is untouched
    df = read_mcap(tmp_path / "nan.mcap")
    assert df["/sat/sat1/state"][["omega_BN_B[1]", "omega_BN_B[2]", "omega_BN_B[3]"]].isna().all(axis=None)
    assert math.isnan(df["/pairs"]["sat2-sat3"].iloc[0])
    assert_same(df["/pairs"]["sat1-sat2"].iloc[0], pairs[0])


def test_names_needing_escapes(tmp_path):
    sats = ['a%d"x', "b\\y", "c\u00e9"]
    with McapRecorder(tmp_path / "esc.mcap", sats, [(sats[0], sats[1])]) as rec:
        v = [0.5, 0.25, 0.125]
        rec.write_step(7, [(v, v, v, v, 1.0, v, v, v)] * 3, (v, v), [1.0, 2.0, 3.0], [(0.0, 1.0, True, False)])
    dfs = read_mcap(tmp_path / "esc.mcap")
    assert list(dfs["/pairs"].columns) == [f"{sats[0]}-{sats[1]}", f"{sats[0]}-{sats[2]}", f"{sats[1]}-{sats[2]}"]
    assert list(dfs["/tf"]["child_frame_id"]) == sats + ["reference"]
    assert f"/link/{sats[0]}/{sats[1]}" in dfs


def test_bad_input_writes_nothing_for_that_step(tmp_path, swarm):
    path = tmp_path / "bad.mcap"
    with McapRecorder(path, swarm.SATS, swarm.LINKS) as rec:
        rec.write_step(*swarm.step(0))
        t, states, ref, pairs, links = swarm.step(1)
        short = [tuple([st[0][:2]] + list(st[1:])) for st in states]
        with pytest.raises(ValueError, match="3 components"):
            rec.write_step(t, short, ref, pairs, links)
        with pytest.raises(ValueError, match="expected 3 states"):
            rec.write_step(t, states[:2], ref, pairs, links)
        with pytest.raises(ValueError, match="pairs"):
            rec.write_step(t, states, ref, pairs[:2], links)
        with pytest.raises(TypeError):
            rec.write_step(0.01, states, ref, pairs, links)  # time must be integer ns
        rec.write_step(*swarm.step(1))
        with pytest.raises(ValueError, match="non-decreasing"):
            rec.write_step(*swarm.step(0))
        assert rec.steps == 2
    dfs = read_mcap(path)
    assert all(len(df) == 2 for topic, df in dfs.items() if topic != "/tf")


def test_invalid_names_rejected_before_any_file(tmp_path):
    target = tmp_path / "new" / "x.mcap"
    for sats, links in ((["a", "a"], []), (["a", "b/c"], []), (["world"], []), (["a", "b"], [("a", "z")]),
                        (["a", "b"], [("a", "a")]), ([], [])):
        with pytest.raises(ValueError):
            McapRecorder(target, sats, links)
    assert not (tmp_path / "new").exists()


def test_deterministic_bytes(tmp_path, swarm):
    a = swarm.record(tmp_path / "a.mcap", steps=3, metadata={"seed": "1"})
    b = swarm.record(tmp_path / "b.mcap", steps=3, metadata={"seed": "1"})
    assert a.read_bytes() == b.read_bytes()


def test_lazy_top_level_import():
    assert swarm_fmu.read_mcap is reader_module.read_mcap
    code = ("import sys, swarm_fmu, swarm_fmu.mcaplog; from swarm_fmu.mcaplog import McapRecorder; "
            "print('pandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
