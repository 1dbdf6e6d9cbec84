"""Wall time of `swarm-fmu plot` on a 64-satellite run (scenarios/ring-64.yaml): budget 10 s.

    .venv/bin/python benchmarks/bench_plot.py [--mcap RUN.mcap] [--repeat 3] [--budget 10]

Runs ring-64 once on the direct engine into a temporary folder (not timed; skipped with
--mcap), then times the whole `swarm-fmu plot RUN.mcap -o DIR` command in a fresh process
(interpreter start, imports, reading the MCAP, every figure: theta_e, theta_ij with its 2,016
pairs, torque, network) `--repeat` times. Prints each wall time, the best and the median, and
exits 1 if the best is above the budget. Above 8 satellites the figures draw envelopes
(swarm_fmu.plots), which is what keeps this within budget; one panel per pair took > 120 s.
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mcap", help="an existing ring-64 run (default: run scenarios/ring-64.yaml first)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=float, default=10.0, help="seconds (default 10)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        mcap = Path(args.mcap) if args.mcap else tmp / "ring-64.mcap"
        if not args.mcap:
            t0 = time.perf_counter()
            subprocess.run([str(BIN / "swarm-run"), str(ROOT / "scenarios" / "ring-64.yaml"), "--engine", "direct",
                            "-o", str(mcap)], check=True, stdout=subprocess.DEVNULL)
            print(f"ring-64 run (not timed): {time.perf_counter() - t0:.1f} s")
        walls = []
        for k in range(args.repeat):
            out = tmp / f"figs{k}"
            t0 = time.perf_counter()
            subprocess.run([str(BIN / "swarm-fmu"), "plot", str(mcap), "-o", str(out)], check=True,
                           stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - t0)
            print(f"swarm-fmu plot ring-64, run {k + 1}: {walls[-1]:.2f} s ({len(list(out.iterdir()))} figures)")
        best = min(walls)
        print(f"best {best:.2f} s, median {statistics.median(walls):.2f} s, budget {args.budget:g} s: "
              + ("ok" if best <= args.budget else "OVER BUDGET"))
        return 0 if best <= args.budget else 1


if __name__ == "__main__":
    sys.exit(main())
