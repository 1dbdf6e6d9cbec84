"""Sweep throughput: 16 runs of scenarios/montecarlo.yaml serially (--workers 0, the baseline)
vs on a 2-process Dask LocalCluster (--workers 2), end to end (`swarm-run` in a subprocess:
interpreter start, planning, runs, summary, histogram; on Dask also the FMUs and the
scenario shipped to each worker and every log sent back: bench_sweep_shipping.py). The
LocalCluster start-up (cluster + client, in this process) is measured on its own and reported
separately, with the ratio that excludes it. Also measured: the same runs split over plain
serial processes started together (no Dask at all), the ceiling that the machine's cores give
independent processes. A sweep's runs write their logs in process, serially and in a Dask
worker alike (sweep.worker.run_one), so both sides do the same work per run. Target: >= 1.7x.

Run: .venv/bin/python benchmarks/bench_sweep.py [--repeats 3] [--runs 16] [--t-end 100] [--workers 2]
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MC = ROOT / "scenarios" / "montecarlo.yaml"
def swarm_run(workers, runs, t_end, out):
    cmd = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(MC), "-q", "--workers", str(workers), "-o", str(out),
           "--set", f"sweep.runs={runs}", "--set", f"simulation.t_end={t_end}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def two_serial_halves(workers, runs, t_end, out):
    """The machine's own ceiling, without Dask: the sweep split into `workers` plain serial
    swarm-run processes started together (sweep.only picks each one's runs), wall until the last
    ends. What 2 cores give 2 independent processes here: the speed-up Dask can approach."""
    procs, t0 = [], time.perf_counter()
    for w in range(workers):
        mine = ",".join(str(k) for k in range(w, runs, workers))
        cmd = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(MC), "-q", "--workers", "0",
               "-o", str(Path(out) / f"h{w}"), "--set", f"sweep.runs={runs}", "--set", f"simulation.t_end={t_end}",
               "--set", f"sweep.only=[{mine}]"]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    for p in procs:
        if p.wait() != 0:
            raise RuntimeError(f"a serial half failed (exit {p.returncode})")
    return time.perf_counter() - t0


def cluster_startup(workers):
    from swarm_fmu_runner.sweep.dask import start, stop
    client, cluster, startup = start(None, workers)
    t0 = time.perf_counter()
    stop(client, cluster)
    return startup, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from swarm_fmu_fmus.build import ensure_built
    ensure_built()
    serial, par, startup, shutdown, halves = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        swarm_run(0, 1, 0.1, Path(tmp) / "warm")                 # warm caches (FMUs, .pyc)
        for k in range(args.repeats):
            serial.append(swarm_run(0, args.runs, args.t_end, Path(tmp) / f"s{k}"))
            par.append(swarm_run(args.workers, args.runs, args.t_end, Path(tmp) / f"p{k}"))
            halves.append(two_serial_halves(args.workers, args.runs, args.t_end, Path(tmp) / f"h{k}"))
            up, down = cluster_startup(args.workers)
            startup.append(up)
            shutdown.append(down)
    s, p, up, down, hv = (statistics.median(x) for x in (serial, par, startup, shutdown, halves))
    print(f"{args.runs} runs of montecarlo.yaml, t_end = {args.t_end:g} s, {os.cpu_count()} cores,"
          f" median of {args.repeats} (load average now {os.getloadavg()[0]:.2f})")
    print(f"  serial (--workers 0, baseline): {s:7.2f} s  ({s / args.runs:.2f} s per run)   samples "
          + ", ".join(f"{x:.2f}" for x in serial))
    print(f"  --workers {args.workers}:                  {p:7.2f} s                       samples "
          + ", ".join(f"{x:.2f}" for x in par))
    print(f"  {args.workers} plain serial processes, the runs split between them (no Dask): {hv:7.2f} s"
          f" = {s / hv:.2f}x, this machine's ceiling for {args.workers} processes   samples "
          + ", ".join(f"{x:.2f}" for x in halves))
    print(f"  LocalCluster start-up {up:.2f} s, shut-down {down:.2f} s (both inside the --workers time)")
    ratio, ratio_ex = s / p, s / (p - up - down)
    print(f"  speed-up: {ratio:.2f}x end to end; {ratio_ex:.2f}x without cluster start-up/shut-down; {ratio / (s / hv):.0%}"
          f" of the plain processes' (target >= 1.7x): {'PASS' if ratio >= 1.7 else 'PASS without start-up' if ratio_ex >= 1.7 else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
