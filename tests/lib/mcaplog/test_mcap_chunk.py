"""The recorder's fast paths against the slow, obvious ones: a step's messages appended to the
open chunk at once and the chunk ended by chunk.OpenChunk give the same file, byte for byte, as
mcap's add_message one by one and Writer.flush; and the JSON text of every float (orjson) reads
back as exactly the same float."""
import functools
import json
import math
import random
import struct

import pytest
from mcap.reader import make_reader

from swarm_fmu.mcaplog import McapRecorder, chunk, read_mcap


def _record(path, swarm, steps, **kw):
    with McapRecorder(path, swarm.SATS, swarm.LINKS, metadata={"k": "v"}, **kw) as rec:
        for k in range(steps):
            rec.write_step(*swarm.step(k))
    return path.read_bytes()


@pytest.mark.parametrize("chunk_size", [1 << 20, 4096, 1])
def test_the_step_append_and_chunk_end_write_the_bytes_mcaps_writer_writes(tmp_path, swarm, monkeypatch, chunk_size):
    fast = _record(tmp_path / "fast.mcap", swarm, 300, chunk_size=chunk_size, zstd_level=3)
    level1 = _record(tmp_path / "level1.mcap", swarm, 300, chunk_size=chunk_size)
    with monkeypatch.context() as m:                           # add_message one by one, Writer.flush
        m.setattr(chunk, "OpenChunk", functools.partial(chunk.OpenChunk, fast=False))
        slow = _record(tmp_path / "slow.mcap", swarm, 300, chunk_size=chunk_size)
    assert fast == slow                                        # zstd level 3 is the Writer's
    for name in ("fast", "level1"):                            # the indexes lead to every message
        with open(tmp_path / f"{name}.mcap", "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            assert summary.statistics.message_count == 300 * (3 + 1 + 1 + 3 + 4)
            assert len(summary.chunk_indexes) >= (1 if chunk_size > 4096 else 2)
            got = [(c.topic, m.log_time, m.sequence, m.data) for _, c, m in reader.iter_messages()]
        assert len(got) == summary.statistics.message_count
        if name == "fast":
            want = got
    assert got == want                                         # level 1: the same messages


def test_the_fast_paths_are_the_ones_in_use(tmp_path, swarm):
    with McapRecorder(tmp_path / "x.mcap", swarm.SATS, swarm.LINKS) as rec:
        assert rec._chunk.fast and rec._append == rec._chunk._append and rec._finish_chunk == rec._chunk._finish


def _bits(x):
    return struct.pack("<d", x)


AWKWARD = [0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, 2.225073858507201e-308,
           1.7976931348623157e308, -1.7976931348623157e308, 1e16, 1e-7, 1.5e-5, 0.1, 1 / 3, 1e21, 1e22,
           123456789012345680.0, 9007199254740993.0, 4.35, 100.0, -2.5e-310]


def test_every_float_reads_back_bit_for_bit_and_non_finite_ones_are_null(tmp_path, swarm):
    rnd = random.Random(15)
    pool = AWKWARD + [struct.unpack("<d", struct.pack("<Q", rnd.getrandbits(64)))[0] for _ in range(4000)]
    finite = [x for x in pool if math.isfinite(x)]
    values = finite + [math.nan, math.inf, -math.inf]
    t, states, reference, pairs, links = swarm.step(0)
    per_step = 3 * 3 + 1 + 3 * 3            # a state's omega, sigma_BR, omega_BR, theta, torque_cmd, torque, s
    path = tmp_path / "f.mcap"
    written = []
    with McapRecorder(path, swarm.SATS, swarm.LINKS) as rec:
        for k in range(0, len(values), per_step * 3):
            chunk_vals = (values[k:k + per_step * 3] + [0.5] * per_step * 3)[:per_step * 3]
            written.append(chunk_vals)
            it = iter(chunk_vals)
            st = [(s[0], [next(it) for _ in range(3)], [next(it) for _ in range(3)], [next(it) for _ in range(3)],
                   next(it), [next(it) for _ in range(3)], [next(it) for _ in range(3)], [next(it) for _ in range(3)])
                  for s in states]
            rec.write_step(k, st, reference, pairs, links)
    fields = ["omega_BN_B", "sigma_BR", "omega_BR_B", "theta_err_deg", "torque_cmd_B", "torque_B", "s"]
    got = []
    with open(path, "rb") as fh:
        msgs = {}
        for _, channel, message in make_reader(fh).iter_messages():
            msgs.setdefault(message.log_time, {})[channel.topic] = json.loads(message.data)
    for t_ns in sorted(msgs):
        for name in swarm.SATS:
            m = msgs[t_ns][f"/sat/{name}/state"]
            for f in fields:
                got += m[f] if isinstance(m[f], list) else [m[f]]
    flat = [v for vals in written for v in vals]
    assert len(got) == len(flat)
    for want, have in zip(flat, got):
        if math.isfinite(want):
            assert type(have) is float and _bits(have) == _bits(want), (want, have)
        else:
            assert have is None                            # nan, inf, -inf: JSON null, as before
    frames = read_mcap(path)                               # and the reader's frames agree
    col = frames["/sat/sat1/state"]["theta_err_deg"].tolist()
    thetas = [vals[9] for vals in written]
    assert [_bits(x) for x in col if not math.isnan(x)] == [_bits(x) for x in thetas if math.isfinite(x)]


def test_the_text_is_json_numbers_that_python_reads_as_the_same_floats(tmp_path, swarm):
    from orjson import dumps
    for x in AWKWARD:
        text = dumps([x])[1:-1].decode()
        assert json.loads(text) == float(repr(x)) and _bits(json.loads(text)) == _bits(x), (x, text)
        assert text.replace("-", "").replace(".", "").replace("e", "").replace("+", "").isdigit()


def test_flat_states_and_link_columns_write_the_same_file_as_the_classic_form(tmp_path, swarm):
    import numpy as np
    from swarm_fmu.mcaplog import LinkColumns

    def flat(st):
        sig, om, sbr, obr, th, tc, tq, s = st
        return (*sig, *om, *sbr, *obr, th, *tc, *tq, *s)

    with McapRecorder(tmp_path / "a.mcap", swarm.SATS, swarm.LINKS) as a, \
            McapRecorder(tmp_path / "b.mcap", swarm.SATS, swarm.LINKS) as b:
        for k in range(40):
            t, states, ref, pairs, links = swarm.step(k)
            a.write_step(t, states, ref, pairs, links)
            cols = [np.array(c) for c in zip(*links)]
            b.write_step(t, [flat(st) for st in states], ref, pairs,
                         LinkColumns(*cols, np.zeros(len(links), bool), [False] * len(links)))
        with pytest.raises(ValueError):                        # columns of different lengths
            b.write_step(t, [flat(st) for st in states], ref, pairs, LinkColumns(*cols[:3], cols[3][:1], [], []))
        with pytest.raises(ValueError):                        # a flat state of the wrong length
            b.write_step(t, [flat(st)[:21] for st in states], ref, pairs, links)
        assert a.steps == b.steps == 40
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
