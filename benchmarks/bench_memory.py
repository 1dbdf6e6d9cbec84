"""Peak memory of a run as t_end grows: flat in t_end is the target.

    .venv/bin/python benchmarks/bench_memory.py [--long | --1e7 | --t-end T] [--blocks]

Runs ``swarm-run scenarios/paper.yaml --engine direct -q --set simulation.log_every=1000`` at
t_end = 100, 1000, 10^4 s (h = 0.01 s: 10^4 .. 10^6 steps; ``--long`` adds 10^5 s, the 10^7-step
run, about 25 minutes; ``--1e7`` runs that case alone: N = 4, h = 0.01 s, t_end = 10^5 s,
log_every 1000, --engine direct, without the network-alone column, whose tracemalloc makes it an
hour more; ``--t-end T`` one chosen t_end) and prints the child's peak RSS (``os.wait4``'s rusage) against the
target (<= 150 MB at any t_end). Beside it, per t_end:

- the network block alone, driven by a loop as the master drives it (push, coordination_rows,
  link_state/link_faults every 1000 steps), its peak traced memory (tracemalloc) -- the part
  that used to grow with t_end (whole-grid tables and history);
- what runner/summary_sink.py's SummarySink allocates as the runs make it (keep_series=False: a
  block of 4096 steps, the last 10 s for the floors, O(N + pairs) accumulators; counted from
  its arrays, not measured): constant in t_end but for the floor window.

``--blocks`` measures the network block's cost per block size instead (network.BLOCK_STEPS).
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper.yaml"
TARGET_MB = 150.0
T_ENDS = (100, 1000, 10_000)

NETWORK_ALONE = textwrap.dedent("""
    import sys, time, tracemalloc
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    sc = load_scenario(sys.argv[1], [f"simulation.t_end={sys.argv[2]}", "simulation.log_every=1000"])
    block = int(sys.argv[3]) if len(sys.argv) > 3 else None
    s = [[0.1, -0.2, 0.3]] * len(sc.satellites)
    traced = sys.argv[4] == "1" if len(sys.argv) > 4 else True
    if traced:
        tracemalloc.start()
    t0 = time.perf_counter()
    net = make_network(sc) if block is None else make_network(sc, block=block)
    t1 = time.perf_counter()
    push, rows, state, faults = net.push, net.coordination_rows, net.link_state, net.link_faults
    for k in range(sc.simulation.n_steps + 1):
        push(k, s)
        rows(k)
        if k % 1000 == 0:
            state(k), faults(k)
    t2 = time.perf_counter()
    peak = tracemalloc.get_traced_memory()[1] if traced else 0
    print(peak, t1 - t0, t2 - t1, sc.simulation.n_steps + 1)
""")


def swarm_run() -> str:
    exe = Path(sys.executable).with_name("swarm-run")
    return str(exe) if exe.exists() else "swarm-run"


#: Forks and execs its arguments and prints the child's peak RSS (kB) and exit code. Linux counts
#: in a child's ru_maxrss the memory of the process it was forked from (kept across exec), so a
#: child of a big benchmark process would report the benchmark's size: the child is forked from
#: this small process instead.
_MEASURE = """
import os, sys
pid = os.fork()
if pid == 0:
    os.execvp(sys.argv[1], sys.argv[1:])
_, status, usage = os.wait4(pid, 0)
print(usage.ru_maxrss, os.waitstatus_to_exitcode(status))
"""


def run_peak_rss(t_end: float, out: Path) -> tuple[float, float, int]:
    """(peak RSS MB, wall s, exit code) of one direct-engine run."""
    cmd = [swarm_run(), str(SCENARIO), "--engine", "direct", "-q", "--set", f"simulation.t_end={t_end}",
           "--set", "simulation.log_every=1000", "-o", str(out)]
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", _MEASURE, *cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
    wall = time.perf_counter() - t0
    maxrss_kb, code = (int(x) for x in p.stdout.split()[-2:])
    if code != 0:
        print(f"  swarm-run exited {code}: {p.stderr.strip()[-500:]}")
    return maxrss_kb / 1024.0, wall, code    # ru_maxrss: kB on Linux


def network_alone(t_end: float, block: int | None = None, traced: bool = True):
    """(peak traced MB, construction s, loop µs per step) of the network block alone."""
    args = [sys.executable, "-c", NETWORK_ALONE, str(SCENARIO), str(t_end)]
    if block is not None:
        args += [str(block), "1" if traced else "0"]
    out = subprocess.run(args, capture_output=True, text=True, check=True).stdout.split()
    peak, make_s, loop_s, steps = float(out[0]), float(out[1]), float(out[2]), int(out[3])
    return peak / 1e6, make_s, loop_s / steps * 1e6


def summary_sink_mb(t_end: float) -> float:
    """MB of the per-step arrays runner/summary_sink.py's SummarySink allocates at this t_end."""
    sys.path.insert(0, str(ROOT))
    from runner.summary_sink import SummarySink
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(SCENARIO, [f"simulation.t_end={t_end}"])
    sink = SummarySink(sc, keep_series=False)          # as execute() makes it
    nbytes = sum(a.nbytes for a in vars(sink).values() if hasattr(a, "nbytes"))
    del sink
    return nbytes / 1e6


def memory(t_ends, network: bool = True) -> bool:
    print(f"paper.yaml, swarm-run --engine direct -q, log_every 1000, h = 0.01 s; target: peak RSS <= {TARGET_MB:.0f} MB")
    print(f"{'t_end s':>8} {'steps':>9} {'peak RSS MB':>12} {'wall s':>8} {'network MB':>11} "
          f"{'SummarySink MB':>15}  result")
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        for t_end in t_ends:
            rss, wall, rc = run_peak_rss(t_end, Path(tmp) / f"paper-{t_end}.mcap")
            net_mb = network_alone(t_end)[0] if network else float("nan")
            sink = summary_sink_mb(t_end)
            passed = rc == 0 and rss <= TARGET_MB
            ok &= passed
            print(f"{t_end:>8} {round(t_end / 0.01):>9} {rss:>12.1f} {wall:>8.1f} {net_mb:>11.1f} {sink:>15.1f}  "
                  f"{'PASS' if passed else 'FAIL'}", flush=True)
    print("network MB: the network block alone, peak traced (tracemalloc); SummarySink MB: its per-step "
          "arrays at that t_end (runner/summary_sink.py, online: a block and the accumulators)")
    return ok


def blocks() -> bool:
    from swarm_fmu.network.block import BLOCK_STEPS
    print(f"network block alone, paper.yaml, t_end 1000 s (10^5 steps); BLOCK_STEPS = {BLOCK_STEPS}")
    print(f"{'block':>7} {'peak traced MB':>15} {'make s':>8} {'loop µs/step':>13}")
    for b in (1024, 2048, 4096, 8192, 16384, 100_001):
        peak = network_alone(1000, b)[0]
        runs = [network_alone(1000, b, traced=False) for _ in range(3)]
        make_s = min(r[1] for r in runs)
        loop = min(r[2] for r in runs)
        print(f"{b:>7} {peak:>15.1f} {make_s:>8.3f} {loop:>13.2f}", flush=True)
    return True


if __name__ == "__main__":
    if "--blocks" in sys.argv:
        ok = blocks()
    elif "--1e7" in sys.argv:              # the 10^7-step run alone (about 25 minutes)
        ok = memory((100_000,), network=False)
    elif "--t-end" in sys.argv:
        ok = memory((float(sys.argv[sys.argv.index("--t-end") + 1]),))
    else:
        ok = memory(T_ENDS + ((100_000,) if "--long" in sys.argv else ()))
    sys.exit(0 if ok else 1)
