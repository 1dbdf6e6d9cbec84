"""The paper scenario end to end: `swarm-run scenarios/paper.yaml` (FMU load, 100 s at h = 0.01 s,
MCAP written), FMU engine vs direct engine in the same run, and the share of MCAP logging.

Run: .venv/bin/python benchmarks/bench_paper.py [--repeats N]
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"


def wall_swarm_run(engine, out, repeats):
    cmd = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(PAPER), "-q", "--engine", engine, "-o", str(out)]
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def logging_share(repeats):
    """Loop time with and without the MCAP sink, in this process, FMU engine."""
    from swarm_fmu.mcaplog import McapRecorder
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.sinks import McapSink
    sc = load_scenario(PAPER)
    sim = sc.simulation
    with_log, without = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            for sinks_on, bucket in ((True, with_log), (False, without)):
                plant, net = make_plant(sc, "fmu"), make_network(sc)
                rec = McapRecorder(Path(tmp) / f"x{i}.mcap", satellites=[s.name for s in sc.satellites],
                                   links=[(l.sender_name, l.receiver_name) for l in sc.network.links])
                sinks = [McapSink(rec, sim.log_every, sim.n_steps)] if sinks_on else []
                t0 = time.perf_counter()
                run(sc, plant, net, sinks)
                rec.close("ok")
                bucket.append(time.perf_counter() - t0)
                plant.close()
    a, b = statistics.median(with_log), statistics.median(without)
    return a, b


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = wall_swarm_run("fmu", Path(tmp) / "f.mcap", args.repeats)
        direct = wall_swarm_run("direct", Path(tmp) / "d.mcap", args.repeats)
    loop_log, loop_nolog = logging_share(args.repeats)
    print(f"paper scenario, 100 s at h = 0.01 s (10,000 steps), median of {args.repeats}")
    print(f"  swarm-run --engine direct   {direct:6.2f} s   (baseline)")
    print(f"  swarm-run (FMU engine)      {fmu:6.2f} s   ratio {fmu / direct:.2f}x   (target <= 2.0 s, <= 1.3x)")
    print(f"  master loop with MCAP       {loop_log:6.2f} s")
    print(f"  master loop without MCAP    {loop_nolog:6.2f} s   logging share {100 * (loop_log - loop_nolog) / loop_log:.1f} %"
          f"   (target <= 10 %)")


if __name__ == "__main__":
    main()
