"""`swarm-run SCENARIO`: run a scenario, write its MCAP log, print a summary.

Exit codes: 0 success; 2 bad scenario or usage (every problem listed, nothing written);
1 failure during the run (which FMU, at what time, with its log; the partial MCAP is kept
as <name>.failed.mcap); 130 / 143 interrupted by SIGINT / SIGTERM (<name>.interrupted.mcap,
holding every step up to the one at which the signal was noticed). An existing <name>.mcap is
only ever replaced by a successful run.
"""
# Start-up: a signal must give its exit code and one line at any moment, so nothing is
# imported before main() installs its handlers but sys (every other import is inside the
# functions); the modules imported before main runs are this package's (empty) __init__s.
from __future__ import annotations

import sys

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2      # = exits.OK, exits.FAILED, exits.USAGE


class Terminated(BaseException):
    """SIGTERM outside a run (starting, loading, printing): unwinds to main, exit 143. Not an
    Exception, so no `except Exception` on the way swallows it (SIGINT is KeyboardInterrupt)."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _parser():
    import argparse
    ap = argparse.ArgumentParser(prog="swarm-run", description="Run a swarm-fmu scenario and log it to MCAP.")
    ap.add_argument("scenario", nargs="?", help="scenario YAML file")
    ap.add_argument("--from", dest="from_log", metavar="LOG.mcap",
                    help="re-make the run recorded in LOG.mcap: its effective scenario (extends and --set"
                         " already applied) and its engine; byte-identical where the FMUs are the same")
    ap.add_argument("-o", "--output", help="MCAP file to write (default: the scenario's output.path, "
                                           "else out/<scenario name>.mcap)")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                    help="override a scenario value, e.g. --set simulation.t_end=20 (repeatable)")
    ap.add_argument("--engine", choices=("fmu", "direct"), default="fmu",
                    help="fmu: the FMUs through fmpy (default); direct: the same core in-process, no FMI")
    ap.add_argument("--processes", type=_processes_arg, default="auto", metavar="P|auto",
                    help="FMU engine: step the satellites' FMU instances in P processes (this one and P-1"
                         " workers; results bit-identical to P = 1); auto (default): 2 from 256 satellites on"
                         " 2 or more cores, where 2 were measured faster, else 1 (docs/processes.md)")
    ap.add_argument("--fmu-dir", help="where the FMUs are built and cached (default: the build cache, ~/.cache/swarm-fmu)")
    ap.add_argument("--check", action="store_true",
                    help="validate the scenario and list its links (and the satellites cut off, if the "
                         "graph is not strongly connected); run nothing, write nothing (exit 0 or 2)")
    ap.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary table")
    ap.add_argument("--workers", type=int, default=None,
                    help="sweeps: number of local Dask worker processes (default: the number of cores)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="sweeps: use this existing Dask scheduler instead")
    ap.add_argument("--run-index", type=int, action="append", metavar="K",
                    help="sweeps: make only run K (repeatable); its row goes to summary-only.csv")
    return ap


def _processes_arg(text):
    import argparse
    if text == "auto":
        return text
    try:
        p = int(text)
    except ValueError:
        p = 0
    if p < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number >= 1, or auto")
    return p


def _processes(args, scenario, engine):
    """(P, None) the processes to step the plant in, or (None, why) for a --processes that this
    run cannot honour (the direct engine, a sweep, the scenario's own FMUs, more than N)."""
    from ..plant_procs import auto_processes, refusal
    if args.processes == "auto":
        return auto_processes(scenario, engine), None
    why = refusal(scenario, engine, args.processes)
    return (args.processes, None) if why is None else (None, why)


from .check import print_check  # noqa: E402  (light: imports nothing at load)
from .summary import print_summary  # noqa: E402


def main(argv=None) -> int:
    import signal
    # the very first thing: SIGTERM unwinds like SIGINT's KeyboardInterrupt (both caught below);
    # a signal ignored when we started (a background job's SIGINT) stays ignored
    previous = signal.getsignal(signal.SIGTERM)
    if previous is not signal.SIG_IGN:
        signal.signal(signal.SIGTERM, _on_sigterm)
    _STARTED.clear()
    try:
        try:
            code = _main(argv)
        except KeyboardInterrupt:
            code = _interrupted(signal.SIGINT)
        except Terminated:
            code = _interrupted(signal.SIGTERM)
    except (KeyboardInterrupt, Terminated) as e:      # a second signal while saying so
        code = 130 if isinstance(e, KeyboardInterrupt) else 143
    if argv is None:                  # the command itself: exit now, a signal from here on too
        _exit_at_once(code)
    elif previous is not signal.SIG_IGN:
        signal.signal(signal.SIGTERM, previous)
    return code


_STARTED = []           #: set once a run (or sweep) has begun: what the interruption message says
_SAID = {2: ("interrupted by SIGINT", 130), 15: ("terminated by SIGTERM", 143)}


def _interrupted(signum) -> int:
    """One line for a signal outside a run (the run's own are said by execute); the exit code."""
    what, code = _SAID[signum]
    print(f"swarm-run: {what}" + ("" if _STARTED else " while starting; nothing was run or written"),
          file=sys.stderr)
    return code


def _held(load):
    """``load()`` with SIGINT / SIGTERM held back until it returns (then delivered): for the
    big imports, since a KeyboardInterrupt raised inside a C extension's import comes out as an
    ImportError (numpy's 'Importing the numpy C-extensions failed') or leaves the interpreter
    set to kill itself with SIGINT at exit."""
    import signal
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:                 # pragma: no cover - not POSIX
        return load()
    old = mask(signal.SIG_BLOCK, (signal.SIGINT, signal.SIGTERM))
    try:
        return load()
    finally:
        mask(signal.SIG_SETMASK, old)


def _preload():
    """What loading and running a scenario imports (see _held)."""
    import numpy  # noqa: F401
    import swarm_fmu.scenario.loader  # noqa: F401
    import swarm_fmu.mcaplog.recovery  # noqa: F401 (the writer: where the log is opened)
    import swarm_fmu.wiring.check  # noqa: F401
    from .. import assemble, exits, master, signals  # noqa: F401


def _sweep_module():
    from .. import sweep
    return sweep


def _exit_at_once(code):
    """After main, as the command: flush, run the atexit handlers, and leave with os._exit, so
    there is no shutdown in which a signal is lost (Python ignores it once its atexit handlers
    have run) or kills the process without a word (its handlers are reset late in shutdown).
    From here on SIGINT / SIGTERM exit at once, with their code and one line. If threads of
    ours still run (none should), the interpreter's own exit joins them instead."""
    import atexit
    import os
    import signal
    import threading

    def exit_now(signum, frame):
        try:
            os.write(2, f"swarm-run: {_SAID[signum][0]} while exiting\n".encode())
        finally:
            os._exit(_SAID[signum][1])

    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) is not signal.SIG_IGN:
            signal.signal(sig, exit_now)
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.current_thread()):
        return
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _main(argv) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    _held(_preload)
    from .. import exits
    if (args.scenario is None) == (args.from_log is None):
        ap.print_usage(sys.stderr)
        print("swarm-run: give a scenario file or --from LOG.mcap (one of them)", file=sys.stderr)
        return EXIT_USAGE
    if args.from_log is not None:
        return _remake(args)
    from swarm_fmu.scenario.loader import load_or_report
    scenario = load_or_report(args.scenario, args.overrides, "swarm-run")
    if scenario is None:
        return EXIT_USAGE
    out = exits.run_output(scenario, args.output) if scenario.sweep is None else None
    problem = _held(lambda: exits.check_sweep_output(scenario, args.output) if out is None   # a probe
                    else exits.check_output(out, exits.input_files(scenario)))          # file: no signal inside
    if problem is not None:          # before anything is run or built: exit 2, nothing created
        print(f"swarm-run: {problem}; nothing was run or written.", file=sys.stderr)
        return EXIT_USAGE
    if args.check:
        print_check(scenario, exits.run_output(scenario, args.output))
        return EXIT_OK
    if args.engine == "fmu" and args.fmu_dir:
        from swarm_fmu_fmus.build import ForeignFmuDir, check_fmu_dir
        try:                                 # never build over FMUs this project did not build
            check_fmu_dir(args.fmu_dir)
        except ForeignFmuDir as e:
            print(f"swarm-run: {e}", file=sys.stderr)
            return EXIT_USAGE
    processes, why = _processes(args, scenario, args.engine)
    if why is not None:
        print(f"swarm-run: {why}; nothing was run or written.", file=sys.stderr)
        return EXIT_USAGE
    _STARTED.append(True)
    if scenario.sweep is not None:           # many runs: one MCAP each plus summary.csv
        return _held(_sweep_module).run_sweep(scenario, args)
    return execute(scenario, out, engine=args.engine, fmu_dir=args.fmu_dir, quiet=args.quiet, processes=processes)


def _remake(args) -> int:
    """swarm-run --from LOG.mcap [-o OUT]: the logged run again (default output: the log's own
    name with .remade.mcap, so the original is never replaced)."""
    from pathlib import Path
    from swarm_fmu.scenario.loader import ScenarioError
    from .. import exits
    from ..assemble import LogError, from_log
    if args.overrides:
        print("swarm-run: --from re-makes a run as it was; --set does not apply (edit its effective.yaml"
              " attachment instead)", file=sys.stderr)
        return EXIT_USAGE
    try:
        scenario, engine, extra = from_log(args.from_log)
    except LogError as e:
        print(f"swarm-run: {e}", file=sys.stderr)
        return EXIT_USAGE
    except ScenarioError as e:
        for p in e.problems:
            print(p, file=sys.stderr)
        print(f"swarm-run: the scenario recorded in {args.from_log} does not load here; nothing was run",
              file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.output) if args.output else Path(args.from_log).with_suffix(".remade.mcap")
    problem = _held(lambda: exits.check_output(out, [(args.from_log, "the log being re-made"),
                                                     *exits.input_files(scenario, own_fmus_only=True)],
                                               what="the log re-made"))
    if problem is not None:
        print(f"swarm-run: {problem}; nothing was run or written.", file=sys.stderr)
        return EXIT_USAGE
    processes, why = _processes(args, scenario, engine)
    if why is not None:
        print(f"swarm-run: {why}; nothing was run or written.", file=sys.stderr)
        return EXIT_USAGE
    _STARTED.append(True)
    return execute(scenario, out, engine=engine, fmu_dir=args.fmu_dir, quiet=args.quiet, extra_meta=extra,
                   processes=processes)


def execute(scenario, out, engine="fmu", fmu_dir=None, quiet=False, extra_meta=None, processes=1) -> int:
    """Run one scenario as swarm-run does (progress bar, summary table); returns the exit code.
    ``processes`` > 1: the FMU engine's plant over that many processes (runner/plant_procs.py)."""
    from pathlib import Path
    from swarm_fmu.mcaplog.recovery import clean_stale_parts
    from swarm_fmu.wiring.check import FmuInterfaceError
    from .. import exits
    from ..assemble import SetupError, execute as execute_run
    from ..master import Progress
    from ..signals import StopOnSignal

    out = Path(out)
    for part, recovered, size in clean_stale_parts(out):   # left by a run that was killed
        if recovered is None:
            print(f"swarm-run: removed {part} ({size} bytes), the unfinished log of an earlier run into"
                  f" {out.name} that was killed", file=sys.stderr)
        else:
            print(f"swarm-run: recovered the complete log of an earlier run into {out.name} that could not"
                  f" rename it: {recovered}", file=sys.stderr)
    sim = scenario.simulation
    bar = None
    if not quiet and sys.stderr.isatty():
        import importlib
        tqdm = _held(lambda: importlib.import_module("tqdm")).tqdm
        tqdm.monitor_interval = 0      # no monitor thread: the log's process is forked (procs_policy.background_log)
        bar = tqdm(total=sim.n_steps, unit="step", desc=scenario.name, leave=False)
    progress = Progress(callback=(lambda k: bar.update(100)) if bar else None, every=100)
    try:
        with StopOnSignal() as stop:   # from here on a signal stops the run at a step boundary
            res = execute_run(scenario, out, engine, fmu_dir=fmu_dir, stop=stop, progress=progress,
                              extra_meta=extra_meta, processes=processes)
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
    if res.write_error is not None:    # disk full, I/O error, folder read-only: one line
        print(f"swarm-run: {res.message}", file=sys.stderr)
        return EXIT_FAILED if res.interrupt is None else exits.of_interrupt(res.interrupt)
    if res.status == "interrupted":    # one line: the signal, the time, the log
        print(f"swarm-run: {res.message}; run interrupted after t = {res.t_reached:g} s; partial log kept:"
              f" {res.log}", file=sys.stderr)
        return exits.of_interrupt(res.interrupt)
    if res.status != "ok":
        print(f"swarm-run: {res.message}", file=sys.stderr)
        print(f"swarm-run: run {res.status} after t = {res.t_reached:g} s; partial log kept: {res.log}",
              file=sys.stderr)
        return EXIT_FAILED
    if stop.signum is not None:        # a signal after the last step's check: the log is complete
        from ..signals import SIGNALS
        what, code = SIGNALS[stop.signum]
        print(f"swarm-run: {what} as the run ended; the log is complete: {res.log}", file=sys.stderr)
        return code
    if not quiet:
        print_summary(res.summary.table(), res.summary.tolerances, res.wall_s, sim.t_end, out, res.build_s,
                      res.built)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
