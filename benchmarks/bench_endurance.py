"""Endurance: 1,000 short runs (montecarlo.yaml, t_end = 0.1 s) through ONE Dask worker process,
which keeps its FMU instances in its pool (fmi2Reset between runs). Reports the worker's
resident memory (RSS) along the way, its growth (target <= 100 MB, and no crash), and the pool's
counters. Baseline, same invocation: --baseline runs (default 200) with fresh FMU instances per
run (what FmuPlant does), in a new worker: the memory growth per run of both, and their ratio.

Run: .venv/bin/python benchmarks/bench_endurance.py [--runs 1000] [--baseline 200] [--chunk 100]
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MC = ROOT / "scenarios" / "montecarlo.yaml"


def worker_rss():
    import psutil
    return psutil.Process().memory_info().rss


def pool_counters():
    from swarm_fmu_runner.sweep import worker as sweep_worker
    return [(p.created, p.reused, p.dropped) for p in sweep_worker._POOLS.values()]


def tasks(n, out, pool):
    from swarm_fmu.scenario import load_scenario
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.sweep import plan_sweep, tasks_for
    sc = load_scenario(MC, [f"sweep.runs={n}", "simulation.t_end=0.1", "simulation.log_every=1"])
    planner, plans = plan_sweep(sc)
    ts = tasks_for(sc, planner, plans, Path(out), "fmu", ensure_built())
    for t in ts:
        t["pool"] = pool
    return ts


def endure(n, chunk, out, pool):
    """(rss samples [(runs done, bytes)], statuses, pool counters, wall s) for n runs on 1 worker."""
    from swarm_fmu_runner.sweep.dask import start, stop
    from swarm_fmu_runner.sweep.worker import run_one
    todo = tasks(n, out, pool)
    client, cluster, _ = start(None, 1)
    samples, statuses = [], []
    t0 = time.perf_counter()
    try:
        (addr,) = client.nthreads()
        samples.append((0, client.run(worker_rss)[addr]))
        for c in range(0, n, chunk):
            futs = client.map(run_one, todo[c:c + chunk], pure=False)
            statuses += [r["status"] for r in client.gather(futs)]
            samples.append((len(statuses), client.run(worker_rss)[addr]))
        counters = client.run(pool_counters)[addr]
    finally:
        stop(client, cluster)
    return samples, statuses, counters, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--baseline", type=int, default=200)
    ap.add_argument("--chunk", type=int, default=100)
    args = ap.parse_args(argv)
    mb = 1 / 2 ** 20
    with tempfile.TemporaryDirectory() as tmp:
        base, bst, _, bwall = endure(args.baseline, args.chunk, Path(tmp) / "fresh", pool=False)
        pooled, st, counters, wall = endure(args.runs, args.chunk, Path(tmp) / "pooled", pool=True)
    ok = sum(s == "ok" for s in st)
    print(f"{args.runs} runs (t_end 0.1 s, h 0.01 s) through one Dask worker in {wall:.1f} s "
          f"({1e3 * wall / args.runs:.0f} ms per run): {ok} ok, {len(st) - ok} not ok, no crash"
          if len(st) == args.runs else "worker crashed")
    print("  worker RSS (MB) after N runs: " + ", ".join(f"{k}: {r * mb:.1f}" for k, r in pooled))
    warm = pooled[1][1]
    growth, growth_warm = (pooled[-1][1] - pooled[0][1]) * mb, (pooled[-1][1] - warm) * mb
    print(f"  growth {growth:.1f} MB from the idle worker, {growth_warm:.1f} MB after the first {pooled[1][0]} runs"
          f" (target <= 100 MB): {'PASS' if growth <= 100 else 'FAIL'}")
    print(f"  pool (created, reused, dropped): {counters}")
    per_pooled = (pooled[-1][1] - warm) / max(pooled[-1][0] - pooled[1][0], 1) / 1024
    per_fresh = (base[-1][1] - base[1][1]) / max(base[-1][0] - base[1][0], 1) / 1024
    print(f"  baseline, fresh instances per run: {args.baseline} runs in {bwall:.1f} s, RSS (MB) "
          + ", ".join(f"{k}: {r * mb:.1f}" for k, r in base) + f"; {sum(s == 'ok' for s in bst)} ok")
    print(f"  growth per run after warm-up: pooled {per_pooled:.1f} KB, fresh {per_fresh:.1f} KB"
          f" (fresh / pooled = {per_fresh / per_pooled if per_pooled > 0 else float('inf'):.0f}x);"
          f" mean run time pooled {1e3 * wall / args.runs:.0f} ms, fresh {1e3 * bwall / args.baseline:.0f} ms")
    return 0 if len(st) == args.runs and growth <= 100 else 1


if __name__ == "__main__":
    sys.exit(main())
