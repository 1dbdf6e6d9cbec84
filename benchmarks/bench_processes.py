"""The plant across processes: wall time per simulated second for the ring of N satellites
(scenarios/ring-64.yaml with satellites.generate.count = N), FMU engine, with 1 process (the
one-process FmuPlant) against P = 2 worker processes (plant_procs.ProcessPlant), N = 16, 64,
128, 256.

Per (N, P): the median of --repeats runs of --t-end simulated seconds of the master loop with
the sinks swarm-run uses (MCAP every log_every steps, summary every step), up to the log's close
(with the log in a process of its own: until it has written every step); the plant's start-up
(for P = 2: spawning the workers, which build their FMU instances in parallel) is timed apart.
The runs of P = 1 and P = 2 are interleaved, the order alternating (1, 2, 2, 1, 1, 2, ...), so
load from others on the machine hits both alike and neither is always the second of a pair
(here the second of two back-to-back runs was often the faster); the load average is printed
before and after.
The machine's own ceiling, so the speed-up reads against what its cores give while others use
them: in every round of the largest N, after its P = 1 and P = 2 runs, two one-process runs
started together in two pool processes (nothing shared); the round's ceiling = 2 x (its P = 1
run alone) / (the mean of the two together), and its efficiency = its speed-up / its ceiling.
Round by round, because this VM's speed drifts by tens of percent from one minute to the next.
Target: N = 256 at least 1.6x faster with P = 2 than with P = 1. Break-even: the smallest N
measured at which P = 2 is faster (plant_procs.BREAK_EVEN_N is set from it).

Run: .venv/bin/python benchmarks/bench_processes.py [--repeats 3] [--t-end 2] [--sizes 16 64 128 256]
"""
import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RING = ROOT / "scenarios" / "ring-64.yaml"


def one(n, processes, t_end, tmp):
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner import sinks as S, summary_sink
    from swarm_fmu_runner.assemble import make_plant, open_recorder, start_log
    from swarm_fmu_runner.master import run
    sc = load_scenario(RING, [f"satellites.generate.count={n}", f"simulation.t_end={t_end}"])
    sim = sc.simulation
    out = Path(tmp) / f"ring{n}-{processes}.mcap"
    t0 = time.perf_counter()
    started = start_log(out, processes)  # as execute(): the log's process forked before the plant is made
    plant, net = make_plant(sc, "fmu", processes=processes), make_network(sc)
    build = time.perf_counter() - t0
    try:
        rec = open_recorder(sc, out, "fmu", plant=plant, started=started)   # as swarm-run does
        sinks = [S.McapSink(rec, sim.log_every, sim.n_steps), summary_sink.SummarySink(sc)]
        t0 = time.perf_counter()
        run(sc, plant, net, sinks)
        rec.close("ok")                  # the log finished too (a log's own process: its backlog)
        loop = time.perf_counter() - t0
    finally:
        plant.close()
    return {"build": build, "loop": loop / t_end}


def _together(args):
    n, t_end = args
    with tempfile.TemporaryDirectory() as tmp:
        return one(n, 1, t_end, tmp)["loop"]


def rounds(n, processes, t_end, tmp, repeats):
    """Per round: the P = 1 run, the P = ``processes`` run and two P = 1 runs together (pool).
    Returns the rounds' (P = 1 result, P result, the two together's loop times)."""
    import multiprocessing as mp
    out = []
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_together, [(4, 0.1)] * 2)                 # warm the pool's imports
        for r in range(repeats):          # P = 1 first in even rounds, P first in odd ones
            if r % 2:
                p_ = one(n, processes, t_end, tmp)
                one_ = one(n, 1, t_end, tmp)
            else:
                one_, p_ = one(n, 1, t_end, tmp), one(n, processes, t_end, tmp)
            out.append((one_, p_, pool.map(_together, [(n, t_end)] * 2)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128, 256])
    ap.add_argument("--processes", type=int, default=2, help="worker processes to compare with 1")
    args = ap.parse_args(argv)
    P = args.processes
    load0 = os.getloadavg()
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        one(4, 1, 0.1, tmp)                              # warm-up: imports, the FMU build check
        one(4, P, 0.1, tmp)
        top = max(args.sizes)
        for n in args.sizes:
            runs = {1: [], P: []}
            if n == top:                                 # with the ceiling, round by round
                got = rounds(n, P, args.t_end, tmp, args.repeats)
                runs[1], runs[P] = [g[0] for g in got], [g[1] for g in got]
                speed = [a["loop"] / b["loop"] for a, b, _ in got]
                ceil = [2 * a["loop"] / statistics.mean(both) for a, _, both in got]
            else:
                for r in range(args.repeats):            # interleaved, the order alternating
                    for p in ((P, 1) if r % 2 else (1, P)):
                        runs[p].append(one(n, p, args.t_end, tmp))
            res[n] = {p: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for p, rs in runs.items()}
    load1 = os.getloadavg()
    print(f"ring of N satellites, FMU engine, h = 0.01 s, sinks on (MCAP every 10 steps, summary), "
          f"{args.t_end:g} s simulated, median of {args.repeats}, P = 1 and P = {P} interleaved; "
          f"{os.cpu_count()} cores")
    print(f"load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print(f"{'N':>4} {'P=1 s/s':>9} {f'P={P} s/s':>9} {'speed-up':>9} {'P=1 build s':>12} {f'P={P} build s':>12}")
    for n, r in res.items():
        print(f"{n:>4} {r[1]['loop']:9.3f} {r[P]['loop']:9.3f} {r[1]['loop'] / r[P]['loop']:8.2f}x "
              f"{r[1]['build']:12.2f} {r[P]['build']:12.2f}")
    faster = [n for n, r in res.items() if r[P]["loop"] < r[1]["loop"]]
    slower = [n for n, r in res.items() if r[P]["loop"] >= r[1]["loop"]]
    even = min((n for n in faster if all(m < n for m in slower)), default=None)
    print(f"break-even: P = {P} is faster from N = {even} on" if even is not None
          else f"break-even: P = {P} is not faster at any N measured")
    ratio = res[top][1]["loop"] / res[top][P]["loop"]
    eff = [a / c for a, c in zip(speed, ceil)]
    print(f"the machine's ceiling at N = {top}, round by round: two one-process runs together did "
          f"{', '.join(f'{c:.2f}x' for c in ceil)} the work of one alone (median {statistics.median(ceil):.2f}x); "
          f"P = {P} did {', '.join(f'{a:.2f}x' for a in speed)}: {', '.join(f'{e:.0%}' for e in eff)} of the "
          f"round's ceiling (median {statistics.median(eff):.0%})")
    verdict = ("PASS" if ratio >= 1.6 else "FAIL") if top == 256 else "no verdict: the target is at N = 256"
    print(f"N = {top}: {ratio:.2f}x with P = {P} (target >= 1.6x at N = 256): {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
