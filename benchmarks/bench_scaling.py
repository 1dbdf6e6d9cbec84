"""Swarm size: wall time per simulated second for N = 4, 16, 64 satellites on a ring
(scenarios/ring-64.yaml with satellites.generate.count = N), FMU engine, in this process.

Per N, the median of --repeats runs of --t-end simulated seconds of the master loop with the
sinks swarm-run uses (MCAP every log_every steps, summary every step); plant construction and
the end-of-run table are timed apart. The loop is split into: no sinks; the /pairs angles
(the pairs output.pairs selects: all N(N-1)/2 up to 16 satellites, the linked ones above;
all-pairs mode analysis.pair_angles_deg, timed by wrapping it); the rest.
Baseline: N = 4 in the same invocation; targets N = 64 <= 17x and N = 256 <= 70x N = 4 (TARGETS).

Run: .venv/bin/python benchmarks/bench_scaling.py [--repeats 3] [--t-end 2] [--sizes 4 16 64]
"""
import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RING = ROOT / "scenarios" / "ring-64.yaml"
_ORIGINAL = {}
#: N -> the most N = N may cost against N = 4 (the performance issue's; bench_vs_monolith.py
#: prints the same rows)
TARGETS = {64: 17, 256: 70}


class _Timed:
    """Wraps a function, adding up the time spent in it."""

    def __init__(self, fn):
        self.fn, self.total = fn, 0.0

    def __call__(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return self.fn(*a, **k)
        finally:
            self.total += time.perf_counter() - t0


def one(n, t_end, tmp, sinks_on=True):
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner import sinks as S, summary_sink
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant, open_recorder, start_log
    from swarm_fmu_runner.master import run
    sc = load_scenario(RING, [f"satellites.generate.count={n}", f"simulation.t_end={t_end}"])
    sim = sc.simulation
    out = Path(tmp) / f"ring{n}.mcap"
    t0 = time.perf_counter()
    started = start_log(out)             # as execute(): the log's process forked before the plant is made
    plant, net = make_plant(sc, "fmu"), make_network(sc)
    build = time.perf_counter() - t0
    rec = open_recorder(sc, out, "fmu", plant=plant, started=started)   # as swarm-run does (its own process where a core is free)
    summary = summary_sink.SummarySink(sc)
    timed = S.pair_angles_deg = _Timed(_ORIGINAL.setdefault("pairs", S.pair_angles_deg))
    sinks = [S.McapSink(rec, sim.log_every, sim.n_steps), summary] if sinks_on else []
    t0 = time.perf_counter()
    run(sc, plant, net, sinks)
    loop = time.perf_counter() - t0
    rec.close("ok")
    plant.close()
    t0 = time.perf_counter()
    if sinks_on:
        summary.table()
    table = time.perf_counter() - t0
    return {"build": build, "loop": loop / t_end, "pairs": timed.total / t_end, "table": table}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 16, 64])
    args = ap.parse_args(argv)
    med = {}
    with tempfile.TemporaryDirectory() as tmp:
        one(4, 0.1, tmp)                                    # warm-up: imports, FMU build check
        for n in args.sizes:
            full = [one(n, args.t_end, tmp) for _ in range(args.repeats)]
            bare = [one(n, args.t_end, tmp, sinks_on=False) for _ in range(args.repeats)]
            med[n] = {k: statistics.median(r[k] for r in full) for k in full[0]}
            med[n]["bare"] = statistics.median(r["loop"] for r in bare)
    base = args.sizes[0]
    print(f"ring of N satellites, FMU engine, h = 0.01 s, log_every 10, {args.t_end:g} s simulated,"
          f" median of {args.repeats}; wall seconds per simulated second")
    print(f"{'N':>4} {'loop':>8} {'no sinks':>9} {'/pairs':>8} {'pairs %':>8} {'build s':>8} "
          f"{'table s':>8} {'ratio':>7}")
    for n, m in med.items():
        print(f"{n:>4} {m['loop']:8.3f} {m['bare']:9.3f} {m['pairs']:8.3f} {100 * m['pairs'] / m['loop']:7.1f}% "
              f"{m['build']:8.2f} {m['table']:8.2f} {m['loop'] / med[base]['loop']:6.1f}x")
    for n, target in TARGETS.items():
        if n in med and base == 4:
            ratio = med[n]["loop"] / med[base]["loop"]
            print(f"N = {n} / N = 4: {ratio:.1f}x (target <= {target}x): {'PASS' if ratio <= target else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
