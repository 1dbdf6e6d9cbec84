"""`swarm-run SCENARIO`: run a scenario, write its MCAP log, print a summary.

Exit codes: 0 success; 2 bad scenario or usage (every problem listed, nothing written);
1 failure during the run (which FMU, at what time, with its log; the partial MCAP is kept
as <name>.failed.mcap); 130 / 143 interrupted by SIGINT / SIGTERM (<name>.interrupted.mcap,
holding every step up to the one at which the signal was noticed). An existing <name>.mcap is
only ever replaced by a successful run.
"""
import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
SIGNALS = {signal.SIGINT: ("interrupted by SIGINT", 130), signal.SIGTERM: ("terminated by SIGTERM", 143)}


class Interrupted(Exception):
    """SIGINT / SIGTERM received; raised by the master's sinks between two steps."""

    def __init__(self, signum):
        self.signum = signum
        super().__init__(SIGNALS[signum][0])


class StopOnSignal:
    """While active, SIGINT and SIGTERM only set a flag; as a sink it raises Interrupted at the
    next step boundary. Raising from the handler itself would fire inside an FMU's Python code
    (the FMUs run in this interpreter), where pythonfmu turns it into fmi2Fatal. A signal that
    was ignored when the run started (e.g. SIGINT in a background job) stays ignored."""

    def __init__(self):
        self.signum, self._previous = None, {}

    def __enter__(self):
        for sig in SIGNALS:
            if signal.getsignal(sig) is not signal.SIG_IGN:
                self._previous[sig] = signal.signal(sig, self._note)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        return False

    def _note(self, signum, frame):
        self.signum = self.signum or signum

    def __call__(self, k, t, plant, network, s):
        if self.signum is not None:
            raise Interrupted(self.signum)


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


def _output_path(args, scenario) -> Path:
    if args.output:
        return Path(args.output)
    if scenario.output.path:
        return Path(scenario.output.path)
    return Path("out") / f"{scenario.name}.mcap"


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
        from .sweep import run_sweep
        return run_sweep(scenario, args)
    out = _output_path(args, scenario)
    return execute(scenario, out, engine=args.engine, fmu_dir=args.fmu_dir, quiet=args.quiet)


def execute(scenario, out: Path, engine="fmu", fmu_dir=None, quiet=False) -> int:
    """Build what the run needs, run it, finalize the log; returns the exit code."""
    with StopOnSignal() as stop:       # from here on a signal stops the run at a step boundary
        return _execute(scenario, out, engine, fmu_dir, quiet, stop)


def _execute(scenario, out: Path, engine, fmu_dir, quiet, stop) -> int:
    import swarm_fmu
    from swarm_fmu.mcaplog.writer import McapRecorder
    from .build_run import make_plant, make_network
    from .master import run, Progress
    from .sinks import McapSink, SummarySink
    from .fmi import FmuError

    sim = scenario.simulation
    t0 = time.perf_counter()
    network = make_network(scenario)     # its warnings repeat the loader's, which carry file:line
    try:
        plant = make_plant(scenario, engine, fmu_dir)
    except (FmuError, OSError, subprocess.CalledProcessError) as e:   # before any output exists
        print(f"swarm-run: could not set up the {engine} engine: {e}", file=sys.stderr)
        return EXIT_FAILED
    names = [s.name for s in scenario.satellites]
    meta = {"version": swarm_fmu.__version__, "scenario": scenario.name, "h": repr(sim.h),
            "t_end": repr(sim.t_end), "seed": str(sim.seed), "engine": engine,
            "log_every": str(sim.log_every), "substeps": str(sim.substeps)}
    attachments = [("scenario.yaml", scenario.source_text.encode("utf-8"), "application/yaml")]
    rec = McapRecorder(out, satellites=names, links=[(l.sender_name, l.receiver_name) for l in scenario.network.links],
                       metadata=meta, attachments=attachments)
    summary = SummarySink(scenario)
    sinks = [McapSink(rec, sim.log_every, sim.n_steps), summary, stop]   # stop last: step k is logged
    bar = None
    if not quiet and sys.stderr.isatty():
        from tqdm import tqdm
        bar = tqdm(total=sim.n_steps, unit="step", desc=scenario.name, leave=False)
    progress = Progress(callback=(lambda k: bar.update(100)) if bar else None, every=100)
    status, code, message = "ok", EXIT_OK, ""
    try:
        run(scenario, plant, network, sinks, progress)
    except FmuError as e:
        status, code, message = "failed", EXIT_FAILED, str(e)
    except Interrupted as e:
        status, (message, code) = "interrupted", SIGNALS[e.signum]
    except KeyboardInterrupt:          # SIGINT through a handler installed by someone else
        status, (message, code) = "interrupted", SIGNALS[signal.SIGINT]
    except Exception as e:             # a bug, not bad input: keep the log, say what happened
        status, code, message = "failed", EXIT_FAILED, f"internal error: {e!r}"
    finally:
        if bar:
            bar.close()
        try:
            final = rec.close(status, message=message) if status != "ok" else rec.close("ok")
        finally:
            plant.close()              # an instance that went fatal is left alone (fmi.Instance)
    wall = time.perf_counter() - t0
    if code != EXIT_OK:
        done = (summary.steps - 1) * sim.h if summary.steps else 0.0
        print(f"swarm-run: {message}", file=sys.stderr)
        print(f"swarm-run: run {status} after t = {done:g} s; partial log kept: {final}", file=sys.stderr)
        return code
    if not quiet:
        print_summary(summary.table(), summary.tolerances, wall, sim.t_end, out)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
