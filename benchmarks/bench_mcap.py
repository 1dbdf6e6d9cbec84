"""Cost per message of McapRecorder.write_step, against raw json.dumps + Writer.add_message,
and the choices inside it measured against their alternatives.

    .venv/bin/python benchmarks/bench_mcap.py [--sats 4] [--links all|ring] [--steps 2000] [--numpy]
                                              [--inputs random|paper] [--runs 5]

Prints the median over --runs runs (interleaved) of µs/message for McapRecorder and for the
baseline (the same messages built as dicts, json.dumps'ed and added with mcap's
Writer.add_message), their ratio, and the two floors: float repr alone and Writer.add_message
alone. Then, per logged step (µs, medians, interleaved):
  * the encoder: a step's values to its messages' bytes with the one %-template, the floats'
    text by repr (%r, the encoder before issue 15), by the standard library's json.dumps of
    the values, or by orjson.dumps of them (the recorder's);
  * the messages into a chunk and the chunk written (zstd level 3 both): Writer.add_message one
    by one and Writer.flush, or chunk.OpenChunk (the recorder's);
  * the whole write_step (file size too) at zstd level 1 and 3 and chunks of 256 KiB, 1 MiB and
    4 MiB;
  * the two forms in which McapSink hands a step over (the same bytes): the lists it built before
    (flat states, LinkColumns, /pairs measured in the sink) into write_step, against the plant's
    values and the network's link bytes into write_raw (CPU time; close included); and both with
    the compiled step encoder (mcaplog/stepc.pyx, built here if it is not), the same bytes.
Inputs: random full-precision floats (default), or --inputs paper: what McapSink hands the
recorder over scenarios/paper.yaml's first 20 s (direct engine, every log_every steps).
"""
import argparse
import json
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from swarm_fmu.mcaplog import McapRecorder, chunk  # noqa: E402
from swarm_fmu.mcaplog import schemas as S  # noqa: E402
from swarm_fmu.mcaplog.tf import mrp_to_quat_xyzw  # noqa: E402


def make_inputs(n_sats, links, steps, use_numpy):
    rnd = random.Random(1)
    vec = (lambda: [rnd.uniform(-1, 1) for _ in range(3)])
    n_pairs = n_sats * (n_sats - 1) // 2
    out = []
    for _ in range(steps):
        states = [(vec(), vec(), vec(), vec(), rnd.uniform(0, 180), vec(), vec(), vec())
                  for _ in range(n_sats)]
        ref = (vec(), vec())
        pairs = [rnd.uniform(0, 180) for _ in range(n_pairs)]
        lk = [(rnd.uniform(0, 2), rnd.choice([0.0, 4.0, rnd.random()]), rnd.random() < 0.8, False)
              for _ in links]
        if use_numpy:
            import numpy as np
            states = [tuple(np.array(v) if isinstance(v, list) else np.float64(v) for v in st)
                      for st in states]
            ref = tuple(np.array(v) for v in ref)
            pairs = np.array(pairs)
        out.append((states, ref, pairs, lk))
    return out


def run_recorder(folder, sats, links, inputs, h_ns):
    rec = McapRecorder(folder / "bench.mcap", sats, links, metadata={"bench": "1"})
    t0 = time.perf_counter()
    for k, (states, ref, pairs, lk) in enumerate(inputs):
        rec.write_step(k * h_ns, states, ref, pairs, lk)
    dt = time.perf_counter() - t0
    rec.close()
    return dt


def run_baseline(folder, sats, links, inputs, h_ns):
    pair_names = [f"{a}-{b}" for i, a in enumerate(sats) for b in sats[i + 1:]]
    with open(folder / "baseline.mcap", "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        c_state = [w.register_channel(f"/sat/{s}/state", "json", sid) for s in sats]
        c_ref = w.register_channel("/reference", "json", sid)
        c_pairs = w.register_channel("/pairs", "json", sid)
        c_link = [w.register_channel(f"/link/{a}/{b}", "json", sid) for a, b in links]
        c_tf = w.register_channel("/tf", "json", sid)
        xyz = [(3.0 * (k + 1), 0.0, 0.0) for k in range(len(sats))] + [(0.0, 0.0, 0.0)]
        frames = list(sats) + ["reference"]
        dumps, add = json.dumps, w.add_message
        t0 = time.perf_counter()
        for k, (states, ref, pairs, lk) in enumerate(inputs):
            t = k * h_ns
            if not isinstance(pairs, list):  # numpy inputs: what a plain json.dumps user must do
                states = [tuple(v.tolist() for v in st) for st in states]
                ref, pairs = (ref[0].tolist(), ref[1].tolist()), pairs.tolist()
            for cid, st in zip(c_state, states):
                msg = dict(zip(S.STATE_FIELDS, (st[0], st[1], st[2], st[3], st[4], st[5], st[6], st[7])))
                add(cid, t, dumps(msg).encode(), t)
            add(c_ref, t, dumps({"sigma_RN": ref[0], "omega_RN_R": ref[1]}).encode(), t)
            add(c_pairs, t, dumps({"theta_ij_deg": dict(zip(pair_names, pairs))}).encode(), t)
            for cid, (d, wt, a, c) in zip(c_link, lk):
                add(cid, t, dumps({"delay_s": d, "weight": wt, "active": a, "clamped": c}).encode(), t)
            sec, nsec = divmod(t, 1_000_000_000)
            sigmas = [st[0] for st in states] + [ref[0]]
            for name, pos, sg in zip(frames, xyz, sigmas):
                x, y, z, qw = mrp_to_quat_xyzw(*sg)
                msg = {"timestamp": {"sec": sec, "nsec": nsec}, "parent_frame_id": "world",
                       "child_frame_id": name, "translation": {"x": pos[0], "y": pos[1], "z": pos[2]},
                       "rotation": {"x": x, "y": y, "z": z, "w": qw}}
                add(c_tf, t, dumps(msg).encode(), t)
        dt = time.perf_counter() - t0
        w.finish()
    return dt


def add_only(folder, n_msgs, size=330):
    """Writer.add_message alone, on pre-built payloads of about one message's size."""
    payloads = [json.dumps([random.random() for _ in range(size // 20)]).encode() for _ in range(1000)]
    with open(folder / "add.mcap", "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start()
        cid = w.register_channel("/x", "json", w.register_schema("x", "jsonschema", b"{}"))
        add = w.add_message
        t0 = time.perf_counter()
        for k in range(n_msgs):
            add(cid, k, payloads[k % 1000], k)
        dt = time.perf_counter() - t0
        w.finish()
    return dt


def repr_floor(inputs, n_sats):
    floats = []
    for states, ref, pairs, lk in inputs:
        for st in states:
            for v in st:
                floats.extend(v) if hasattr(v, "__len__") else floats.append(v)
        floats.extend(ref[0]), floats.extend(ref[1]), floats.extend(pairs)
        for d, w, _, _ in lk:
            floats += (d, w)
        floats.extend([0.123456789012345678] * 4 * (n_sats + 1))  # quaternions
    floats = [float(x) for x in floats]
    t0 = time.perf_counter()
    list(map(float.__repr__, floats))
    return time.perf_counter() - t0


def paper_inputs(t_end=20.0):
    """(sats, links, steps) as McapSink hands them to write_step over paper.yaml's first t_end s."""
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.sinks import McapSink
    sc = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "paper.yaml",
                       [f"simulation.t_end={t_end}"])
    sats = [s.name for s in sc.satellites]
    links = [(lk.sender_name, lk.receiver_name) for lk in sc.network.links]
    got = []

    class Capture:
        satellites, pair_names = sats, [f"{a}-{b}" for i, a in enumerate(sats) for b in sats[i + 1:]]

        def write_step(self, t_ns, states, ref, pairs, lk, extras=()):
            # the classic form (vectors, per-link tuples) that the baseline below takes too
            states = [(st[0:3], st[3:6], st[6:9], st[9:12], st[12], st[13:16], st[16:19], st[19:22])
                      for st in states]
            got.append((states, ref, list(pairs), list(zip(*(list(c) for c in lk[:4])))))
    run(sc, make_plant(sc, "direct"), make_network(sc),
        [McapSink(Capture(), sc.simulation.log_every, sc.simulation.n_steps)])
    return sats, links, got


def _old_template(rec, values):
    """The recorder's step template as it was before orjson: %r for every float, the links'
    booleans as the strings true/false (%s), the /tf stamps as %d."""
    parts = rec._template.decode().split("%s")
    kinds = ["%r" if type(v) is float else "%d" if type(v) is int and type(v) is not bool else "%s" for v in values]
    return "".join(p + k for p, k in zip(parts, kinds + [""]))


def choices(folder, sats, links, inputs, runs):
    """µs per logged step of the encoders, of the two ways into the chunk, and of write_step at
    zstd levels and chunk sizes (with the file's size)."""
    import orjson
    h_ns = 10_000_000
    rec = McapRecorder(folder / "values.mcap", sats, links)
    values = [rec._values(k * h_ns, *inp, ()) for k, inp in enumerate(inputs)]
    old = _old_template(rec, values[0])
    tmpl = rec._template
    null = type("Null", (), {"__repr__": lambda self: "null"})()

    def enc_repr(vals):                # the encoder before issue 15 (nulls for non-finite floats)
        total = sum(v for v in vals if type(v) is float)
        args = [("true" if v else "false") if type(v) is bool else v for v in vals]
        if total - total != 0.0:
            args = [null if type(x) is float and x - x != 0.0 else x for x in args]
        return (old % tuple(args)).encode()

    def enc_json(vals):                # the standard library (nan/inf would be NaN/Infinity: not JSON)
        return tmpl % tuple(json.dumps(vals, separators=(",", ":")).encode()[1:-1].split(b","))

    def enc_orjson(vals):
        return tmpl % tuple(orjson.dumps(vals)[1:-1].split(b","))

    encoders = {"repr %r template": enc_repr, "json.dumps + split": enc_json, "orjson.dumps + split": enc_orjson}
    for fn in encoders.values():       # all give the same floats
        assert [json.loads(x) for x in fn(values[1]).split(b"\n")] == \
               [json.loads(x) for x in enc_orjson(values[1]).split(b"\n")]
    datas = [enc_orjson(v).split(b"\n") for v in values]
    rec.close()
    n = len(inputs)

    def timed(fn):
        t0 = time.perf_counter()
        fn()
        return (time.perf_counter() - t0) / n * 1e6

    def into_chunk(fast):
        with open(folder / "chunk.mcap", "wb") as fh:
            w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 62)
            w.start()
            sid = w.register_schema("x", "jsonschema", b"{}")
            cids = [w.register_channel(f"/c{i}", "json", sid) for i in range(len(datas[0]))]
            ch = chunk.OpenChunk(w, cids, fast=fast)
            dt = timed(lambda: [ch.append(k * h_ns, d, k) for k, d in enumerate(datas)] and ch.finish())
            w.finish()
        return dt

    def whole(level, size):
        rec = McapRecorder(folder / f"w{level}_{size}.mcap", sats, links, chunk_size=size, zstd_level=level)
        t0 = time.perf_counter()
        for k, inp in enumerate(inputs):
            rec.write_step(k * h_ns, *inp)
        rec._finish_chunk()            # the last chunk's compression too (close adds fsyncs)
        dt = (time.perf_counter() - t0) / n * 1e6
        rec.close()
        return dt, (folder / f"w{level}_{size}.mcap").stat().st_size

    got = {}
    grid = [(lv, sz) for sz in (1 << 18, 1 << 20, 1 << 22) for lv in (1, 3)]
    for _ in range(runs):              # interleaved
        for name, fn in encoders.items():
            got.setdefault(name, []).append(timed(lambda: [fn(v) for v in values]))
        for name, fast in (("Writer.add_message each", False), ("chunk.OpenChunk", True)):
            got.setdefault(name, []).append(into_chunk(fast))
        for lv, sz in grid:
            dt, size = whole(lv, sz)
            got.setdefault((lv, sz), []).append(dt)
            got[("size", lv, sz)] = size
    med = {k: statistics.median(v) for k, v in got.items() if not (isinstance(k, tuple) and k[0] == "size")}
    per = len(datas[0])
    print(f"per logged step ({per} messages), µs, medians of {runs}, interleaved:")
    print("  encoder (the step's values -> its messages' bytes):")
    for name in encoders:
        print(f"    {name:28s} {med[name]:7.1f}   ({med[name] / med['orjson.dumps + split']:.2f}x orjson)")
    print("  the messages into a chunk, and the chunk written (zstd level 3):")
    for name in ("Writer.add_message each", "chunk.OpenChunk"):
        print(f"    {name:28s} {med[name]:7.1f}")
    print("  write_step, whole (encoder, chunk, compression), and the file:")
    for lv, sz in grid:
        print(f"    zstd level {lv}, chunks of {sz >> 10:5d} KiB  {med[(lv, sz)]:7.1f}   "
              f"{got[('size', lv, sz)] / 1e6:6.2f} MB")


def sink_forms(folder, sats, links, inputs, runs):
    """µs per logged step (CPU time, medians of ``runs``, interleaved) of the two forms in which
    McapSink hands a step over, with the same bytes in the log (asserted): the lists it built
    before (flat states, LinkColumns, /pairs measured in the sink with analysis.pair_angles_deg)
    into write_step, and the plant's values and the network's link bytes into write_raw. /pairs:
    every pair up to 16 satellites, else the linked ones (as output.pairs does by default)."""
    import struct
    from swarm_fmu.analysis import pair_angles_deg
    from swarm_fmu.mcaplog import LinkColumns
    n, L = len(sats), len(links)
    size = 22 * n + 6
    # /pairs: every pair up to 16 satellites, else the linked pairs (output.pairs' default, "links")
    idx = None if n <= 16 else sorted({tuple(sorted((sats.index(a), sats.index(b)))) for a, b in links})
    names = None if idx is None else [f"{sats[i]}-{sats[j]}" for i, j in idx]
    frames = []
    for states, ref, _, lk in inputs:
        flat = [v for st in states for part in st for v in (part if hasattr(part, "__len__") else (part,))]
        flat += [*ref[0], *ref[1]]
        cols = [[float(x[0]) for x in lk], [float(x[1]) for x in lk], [bool(x[2]) for x in lk],
                [bool(x[3]) for x in lk], [False] * L, [False] * L]
        raw = (struct.pack(f"{size}d", *flat), struct.pack(f"{2 * L}d", *cols[0], *cols[1]),
               bytes([int(b) for c in cols[2:] for b in c]))
        frames.append((flat, cols, raw))
    layout = [range(22 * i, 22 * (i + 1)) for i in range(n)]

    def classic(path, stepc=None):
        rec = McapRecorder(path, sats, links, pairs=names, stepc=stepc)
        t0 = time.process_time()
        for k, (flat, cols, _) in enumerate(frames):
            states = [flat[22 * i:22 * (i + 1)] for i in range(n)]
            rec.write_step(k * 10_000_000, states, (flat[22 * n:22 * n + 3], flat[22 * n + 3:]),
                           pair_angles_deg([st[0:3] for st in states], idx), LinkColumns(*cols))
        rec.close()
        return (time.process_time() - t0) / len(frames) * 1e6

    def raw(path, stepc=None):
        rec = McapRecorder(path, sats, links, pairs=names, stepc=stepc)
        rec.measures_pairs(idx)
        rec.gather(size, layout, range(22 * n, size))
        assert (rec._encoder is not None) is (stepc is not None)
        t0 = time.process_time()
        for k, (_, _, fr) in enumerate(frames):
            rec.write_raw(k * 10_000_000, *fr)
        rec.close()
        return (time.process_time() - t0) / len(frames) * 1e6

    from swarm_fmu_fmus.compiled_pyx import LOG
    stepc = LOG.build()
    forms = {"write_step (lists, pairs in the sink)": lambda: classic(folder / "classic.mcap"),
             "write_raw (values and link bytes)": lambda: raw(folder / "raw.mcap")}
    if stepc is not None:
        forms["write_step, compiled encoder (stepc)"] = lambda: classic(folder / "stepc-step.mcap", str(stepc))
        forms["write_raw, compiled encoder (stepc)"] = lambda: raw(folder / "stepc.mcap", str(stepc))
    got = {name: [] for name in forms}
    for _ in range(runs):
        for name, fn in forms.items():
            got[name].append(fn())
    assert (folder / "classic.mcap").read_bytes() == (folder / "raw.mcap").read_bytes()
    if stepc is not None:
        assert (folder / "stepc.mcap").read_bytes() == (folder / "raw.mcap").read_bytes()
        assert (folder / "stepc-step.mcap").read_bytes() == (folder / "raw.mcap").read_bytes()
    med = {k: statistics.median(v) for k, v in got.items()}
    base = med["write_step (lists, pairs in the sink)"]
    print(f"the sink's step into the log, whole (pairs, encoder, chunk, close), µs per logged step of CPU time,"
          f" medians of {runs}, interleaved; the same bytes:")
    for name, m in med.items():
        print(f"    {name:40s} {m:9.1f}   ({m / base:.2f}x write_step)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sats", type=int, default=4)
    ap.add_argument("--links", choices=["all", "ring"], default="all")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--numpy", action="store_true", help="pass numpy arrays instead of lists")
    ap.add_argument("--inputs", choices=["random", "paper"], default="random")
    args = ap.parse_args()

    if args.inputs == "paper":
        sats, links, inputs = paper_inputs()
    else:
        sats = [f"sat{k + 1}" for k in range(args.sats)]
        if args.links == "all":
            links = [(a, b) for a in sats for b in sats if a != b]
        else:
            links = [(sats[k], sats[(k + 1) % len(sats)]) for k in range(len(sats))]
        inputs = make_inputs(len(sats), links, args.steps, args.numpy)
    per_step = len(sats) + 1 + 1 + len(links) + len(sats) + 1
    n_msgs = per_step * len(inputs)

    ours, base = [], []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for _ in range(args.runs):
            ours.append(run_recorder(folder, sats, links, inputs, 10_000_000) / n_msgs * 1e6)
            base.append(run_baseline(folder, sats, links, inputs, 10_000_000) / n_msgs * 1e6)
        size = (folder / "bench.mcap").stat().st_size
        adds = statistics.median(add_only(folder, n_msgs) for _ in range(3)) / n_msgs * 1e6
    floor = repr_floor(inputs, len(sats)) / n_msgs * 1e6
    m_ours, m_base = statistics.median(ours), statistics.median(base)
    print(f"{len(sats)} satellites, {len(links)} links: {per_step} messages/step, {len(inputs)} steps, "
          f"{'numpy' if args.numpy else 'list'} inputs, {size / 1e6:.2f} MB")
    print(f"McapRecorder.write_step : {m_ours:6.2f} us/message (median of {args.runs}; "
          f"runs {', '.join(f'{x:.2f}' for x in ours)})")
    print(f"baseline json.dumps+add : {m_base:6.2f} us/message")
    print(f"ratio recorder/baseline : {m_ours / m_base:6.3f}")
    print(f"float repr alone        : {floor:6.2f} us/message (lower bound for exact JSON floats)")
    print(f"Writer.add_message alone: {adds:6.2f} us/message (pre-built payloads, zstd chunks)")
    print()
    with tempfile.TemporaryDirectory() as tmp:
        choices(Path(tmp), sats, links, inputs, args.runs)
        print()
        sink_forms(Path(tmp), sats, links, inputs, args.runs)


if __name__ == "__main__":
    main()
