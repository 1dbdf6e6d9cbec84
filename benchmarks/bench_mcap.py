"""Cost per message of McapRecorder.write_step, against raw json.dumps + Writer.add_message.

    .venv/bin/python benchmarks/bench_mcap.py [--sats 4] [--links all|ring] [--steps 2000] [--numpy]

Prints the median over 5 runs of µs/message for McapRecorder and for the baseline (the same
messages built as dicts, json.dumps'ed and added with mcap's Writer.add_message), their ratio,
and the two floors: float repr alone and Writer.add_message alone. Input values are random full-precision
floats, generated before timing.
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
from swarm_fmu.mcaplog import McapRecorder  # noqa: E402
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sats", type=int, default=4)
    ap.add_argument("--links", choices=["all", "ring"], default="all")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--numpy", action="store_true", help="pass numpy arrays instead of lists")
    args = ap.parse_args()

    sats = [f"sat{k + 1}" for k in range(args.sats)]
    if args.links == "all":
        links = [(a, b) for a in sats for b in sats if a != b]
    else:
        links = [(sats[k], sats[(k + 1) % len(sats)]) for k in range(len(sats))]
    inputs = make_inputs(len(sats), links, args.steps, args.numpy)
    per_step = len(sats) + 1 + 1 + len(links) + len(sats) + 1
    n_msgs = per_step * args.steps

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
    print(f"{len(sats)} satellites, {len(links)} links: {per_step} messages/step, {args.steps} steps, "
          f"{'numpy' if args.numpy else 'list'} inputs, {size / 1e6:.2f} MB")
    print(f"McapRecorder.write_step : {m_ours:6.2f} us/message (median of {args.runs}; "
          f"runs {', '.join(f'{x:.2f}' for x in ours)})")
    print(f"baseline json.dumps+add : {m_base:6.2f} us/message")
    print(f"ratio recorder/baseline : {m_ours / m_base:6.3f}")
    print(f"float repr alone        : {floor:6.2f} us/message (lower bound for exact JSON floats)")
    print(f"Writer.add_message alone: {adds:6.2f} us/message (pre-built payloads, zstd chunks)")


if __name__ == "__main__":
    main()
