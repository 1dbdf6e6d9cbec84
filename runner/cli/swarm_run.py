"""`swarm-run SCENARIO`: run a scenario, write its MCAP log, print a summary.

Exit codes: 0 success; 2 bad scenario or usage (every problem listed, nothing written);
1 failure during the run (which FMU, at what time, with its log; the partial MCAP is kept
as <name>.failed.mcap); 130 / 143 interrupted by SIGINT / SIGTERM (<name>.interrupted.mcap,
holding every step up to the one at which the signal was noticed). An existing <name>.mcap is
only ever replaced by a successful run.
"""
import argparse
import sys
from pathlib import Path

from .. import exits

EXIT_OK, EXIT_FAILED, EXIT_USAGE = exits.OK, exits.FAILED, exits.USAGE


def _parser():
    ap = argparse.ArgumentParser(prog="swarm-run", description="Run a swarm-fmu scenario and log it to MCAP.")
    ap.add_argument("scenario", help="scenario YAML file")
    ap.add_argument("-o", "--output", help="MCAP file to write (default: the scenario's output.path, "
                                           "else out/<scenario name>.mcap)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                    help="override a scenario value, e.g. --set simulation.t_end=20 (repeatable)")
    ap.add_argument("--engine", choices=("fmu", "direct"), default="fmu",
                    help="fmu: the FMUs through fmpy (default); direct: the same core in-process, no FMI")
    ap.add_argument("--fmu-dir", help="where the FMUs are built and cached (default: the build cache, ~/.cache/swarm-fmu)")
    ap.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary table")
    ap.add_argument("--workers", type=int, default=None,
                    help="sweeps: number of local Dask worker processes (default: the number of cores)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="sweeps: use this existing Dask scheduler instead")
    ap.add_argument("--run-index", type=int, action="append", metavar="K",
                    help="sweeps: make only run K (repeatable); its row goes to summary-only.csv")
    return ap


def _fmt_time(x):
    return "not settled" if x is None else f"{x:.2f} s"


def print_summary(rows, tolerances, wall, sim_time, out):
    head = ["", *[f"settle {tol:g} deg" for tol in tolerances], "final deg", "peak |u| N.m", "saturated"]
    body = []
    for r in rows:
        sat = "" if r["saturated_share"] != r["saturated_share"] else f"{100 * r['saturated_share']:.1f} %"
        peak = "" if r["peak_torque"] != r["peak_torque"] else f"{r['peak_torque']:.3g}"
        body.append([r["name"], *[_fmt_time(x) for x in r["settling"]], f"{r['final_deg']:.3g}", peak, sat])
    widths = [max(len(str(row[i])) for row in [head] + body) for i in range(len(head))]
    for row in [head] + body:
        print("  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(row, widths))))
    print(f"wall time {wall:.2f} s for {sim_time:g} s simulated (real-time factor {sim_time / wall:.1f}x); log: {out}")


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from swarm_fmu.scenario.loader import load_or_report
    scenario = load_or_report(args.scenario, args.overrides, "swarm-run")
    if scenario is None:
        return EXIT_USAGE
    if scenario.sweep is not None:           # many runs: one MCAP each plus summary.csv
        from ..sweep import run_sweep
        return run_sweep(scenario, args)
    out = exits.run_output(scenario, args.output)
    return execute(scenario, out, engine=args.engine, fmu_dir=args.fmu_dir, quiet=args.quiet)


def execute(scenario, out: Path, engine="fmu", fmu_dir=None, quiet=False) -> int:
    """Run one scenario as swarm-run does (progress bar, summary table); returns the exit code."""
    from swarm_fmu.wiring.check import FmuInterfaceError
    from ..assemble import SetupError, execute as execute_run
    from ..master import Progress
    from ..signals import StopOnSignal

    sim = scenario.simulation
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=sim.n_steps, unit="step", desc=scenario.name, leave=False)
    progress = Progress(callback=(lambda k: bar.update(100)) if bar else None, every=100)
    try:
        with StopOnSignal() as stop:   # from here on a signal stops the run at a step boundary
            res = execute_run(scenario, out, engine, fmu_dir=fmu_dir, stop=stop, progress=progress)
    except FmuInterfaceError as e:     # the scenario's own FMUs do not fit: nothing written
        for p in e.problems:
            print(p, file=sys.stderr)
        print(f"swarm-run: {len(e.problems)} problem(s) with the scenario's FMUs; nothing was run or written.",
              file=sys.stderr)
        return EXIT_USAGE
    except SetupError as e:            # before any output exists
        print(f"swarm-run: could not set up the {engine} engine: {e}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if bar:
            bar.close()
    if res.status != "ok":
        code = EXIT_FAILED if res.interrupt is None else exits.of_interrupt(res.interrupt)
        print(f"swarm-run: {res.message}", file=sys.stderr)
        print(f"swarm-run: run {res.status} after t = {res.t_reached:g} s; partial log kept: {res.log}",
              file=sys.stderr)
        return code
    if not quiet:
        print_summary(res.summary.table(), res.summary.tolerances, res.wall_s, sim.t_end, out)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
