"""What a busy second core costs a single-threaded loop on this machine: the context of every
two-core ratio here (--processes, the Dask sweep, the log in a process of its own).

The paper's master loop (FMU engine, 100 s, the summary sink, no log), this process pinned to
one core, alone and with a busy loop (a Python `while True: pass`, touching no memory) pinned to
another, in alternated pairs (which goes first alternates). Printed: each pair's slowdown, their
median, and how many pairs the busy core slowed by more than 20 %.

On a machine whose cores are its own, the busy loop costs a few percent at most. On this 2-core
VM (2026-12-25, three invocations of 16 pairs) it slowed the loop by more than 20 % in 6, 2
and 5 pairs (by 64-68 %, 24-48 % and 20-79 %), and the other pairs were within 10 %; the reverse,
a pair faster by more than 20 % with the busy core, came once in the 48. So the host at times
runs the two virtual CPUs on shared hardware (two threads of one core, say): then no
two-process run can get near 2x, and a ratio measured across such moments spreads with them.
No target: a measurement of the machine.

    python benchmarks/bench_machine.py [--pairs 16]
"""
import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"
SLOWED = 0.20                   #: a pair counted as slowed by the busy core above this


def spinner(cpu: int) -> subprocess.Popen:
    """A busy loop pinned to ``cpu``, in a process of its own."""
    code = f"import os\nos.sched_setaffinity(0, {{{cpu}}})\nwhile True:\n    pass\n"
    return subprocess.Popen([sys.executable, "-c", code])


def loop_seconds(sc) -> float:
    from swarm_fmu_runner.assemble import make_network, make_plant
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.summary_sink import SummarySink
    plant, net = make_plant(sc, "fmu"), make_network(sc)
    try:
        t0 = time.perf_counter()
        run(sc, plant, net, [SummarySink(sc, keep_series=False)])
        return time.perf_counter() - t0
    finally:
        plant.close()


def pairs(n: int, here: int, other: int) -> list[float]:
    """n pairs' slowdowns (busy / alone - 1), this process on core ``here``, the busy loop on ``other``."""
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(PAPER, [])
    os.sched_setaffinity(0, {here})
    loop_seconds(sc)                                          # warm-up: the FMUs built, caches
    out = []
    for i in range(n):
        got = {}
        for busy in ((True, False) if i % 2 == 0 else (False, True)):
            p = spinner(other) if busy else None
            try:
                if p is not None:
                    time.sleep(0.05)                          # the busy loop running before the run starts
                got[busy] = loop_seconds(sc)
            finally:
                if p is not None:
                    p.kill()
                    p.wait()
        out.append(got[True] / got[False] - 1)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=16)
    args = ap.parse_args(argv)
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        print(f"one usable core ({cpus}): nothing to measure")
        return 0
    got = pairs(args.pairs, cpus[0], cpus[1])
    slowed, faster = [x for x in got if x > SLOWED], [x for x in got if x < -SLOWED]
    print(f"the paper's master loop on core {cpus[0]}, a busy loop on core {cpus[1]}, {len(got)} alternated pairs")
    print("slowdown of each pair (%): " + ", ".join(f"{100 * x:.0f}" for x in sorted(got)))
    print(f"median {100 * statistics.median(got):.1f} %; slowed by more than {100 * SLOWED:.0f} %: "
          f"{len(slowed)} of {len(got)} pairs" + (f" (their median {100 * statistics.median(slowed):.0f} %)" if slowed else "")
          + f"; faster with the busy core by more than {100 * SLOWED:.0f} % (the machine's own swings): {len(faster)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
