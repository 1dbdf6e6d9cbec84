"""`swarm-run SWEEP.yaml`: every run of a scenario's `sweep` section, serially or on Dask.

- ``--workers 0``: in this process, one run after the other (the reference).
- ``--workers N`` (default: the number of cores): a ``dask.distributed.LocalCluster`` of N
  worker processes (one thread each); ``--scheduler ADDRESS``: an existing Dask cluster. Its
  workers need the project installed and nothing else of this machine: the FMUs and the
  scenario are shipped to them (sweep.ship), and every log comes back here (docs/clusters.md).
- A single run (``--run-index K``, or ``--set sweep.only=K``) always runs in-process.

Output (default ``out/<name>/``, or ``sweep.output``, or ``-o FOLDER``, made absolute here
before anything is sent; or an fsspec URL such as ``memory://...``, ``file:///...``,
``s3://bucket/prefix``, which the workers write to directly): ``run-<k>.mcap`` per run
(``.failed.mcap`` / ``.interrupted.mcap`` when it did not finish), ``summary.csv`` (and
``summary.parquet`` with pyarrow), one row per run, and ``settling-times.png``. With
``only``/``--run-index`` the table is ``summary-only.csv``, so the full one is kept. A failed
run is a row with its error; Ctrl-C / SIGTERM keeps every finished run and the table of what
finished. Only logs that are there are listed: a run whose log did not arrive is ``lost``.
Exit codes: 0 all runs ok, 1 some run failed or was lost (or the scheduler cannot be reached),
2 bad sweep, 130 / 143 interrupted.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from .. import exits
from ..signals import Interrupted, StopOnSignal
from .plan import Planner, PlanError
from .summary import Summary

EXIT_OK, EXIT_FAILED, EXIT_USAGE = exits.OK, exits.FAILED, exits.USAGE


class SchedulerLost(RuntimeError):
    """The connection to the Dask scheduler was lost during the sweep: the runs not finished
    went with it (no row); the finished runs are kept, as after Ctrl-C. Exit 1."""


class _Terminated(BaseException):
    """SIGTERM; a BaseException so that no run mistakes it for its own failure."""


def _usage(message) -> int:
    print(f"swarm-run: {message}", file=sys.stderr)
    return EXIT_USAGE


def plan_sweep(scenario, indices=None):
    """(planner, plans) for the runs to make; raises PlanError / ScenarioError."""
    planner = Planner(scenario)
    sw = scenario.sweep
    indices = list(indices if indices is not None else (sw.only or range(sw.total)))
    for g in range(sw.points):
        planner.base(g * sw.runs)             # every grid point must be a valid scenario
    return planner, [planner.plan(k) for k in indices]


def tasks_for(scenario, planner, plans, out_dir, engine: str, fmu_paths):
    """One task per plan; each writes its MCAP at ``out_dir/run-<k>.mcap`` (``out_dir``: a
    folder, or a sweep Output). :func:`shipped` turns them into tasks that read no file."""
    width = max(4, len(str(scenario.sweep.total - 1)))
    meta = {"sweep": scenario.name, "sweep_runs": str(scenario.sweep.total),
            "sweep_master_seed": str(scenario.sweep.seed)}
    where = out_dir.where if not isinstance(out_dir, (str, Path)) else (lambda name: str(Path(out_dir) / name))
    return [{"index": p.index, "path": planner.path, "overrides": planner.overrides(p),
             "mcap": where(f"run-{p.index:0{width}d}.mcap"), "engine": engine,
             "fmu_paths": {k: str(v) for k, v in (fmu_paths or {}).items()},
             "meta": {**meta, "sweep_index": str(p.index), "sweep_seed": str(p.seed),
                      "sweep_grid": p.grid, "sweep_values": p.values}} for p in plans]


def shipped(tasks, shipment: dict, how: dict) -> list[dict]:
    """The tasks as a worker that shares no file with this client runs them: the scenario and
    the FMUs by the hash of what was shipped (sweep.ship), the log sent back as ``how`` says."""
    fmus = (shipment.get("fmus") or {}).get("hash")
    return [{**{k: v for k, v in t.items() if k not in ("fmu_paths",)},
             "scenario": shipment["scenario"]["hash"], "fmus": fmus, "fmu_paths": {}, "log": how}
            for t in tasks]


def _fmu_files(scenario) -> bool:
    """True if the scenario names FMU files of its own (not only built-in models)."""
    entries = [*getattr(scenario, "fmus", {}).values(),
               *(e for sat in scenario.satellites for e in getattr(sat, "fmus", {}).values()),
               *(c.entry for c in getattr(scenario, "components", ()))]
    return any(not getattr(e, "builtin", True) for e in entries)


def _output(scenario, args):
    """The sweep's Output, resolved here (absolute folder, or URL) before anything is sent."""
    from .output import output_for, is_url
    raw = args.output or scenario.sweep.output
    if raw is not None and is_url(str(raw)):
        return output_for(str(raw))
    return output_for(exits.sweep_output(scenario, args.output))


def run_sweep(scenario, args) -> int:
    from swarm_fmu.scenario.loader import ScenarioError
    sw = scenario.sweep
    chosen = getattr(args, "run_index", None)
    if isinstance(chosen, int):
        chosen = [chosen]
    try:
        planner, plans = plan_sweep(scenario, chosen)
    except ScenarioError as exc:
        for p in exc.problems:
            print(p, file=sys.stderr)
        return _usage(f"a grid point of the sweep is not a valid scenario ({len(exc.problems)} problem(s));"
                      " nothing was run")
    except PlanError as exc:
        return _usage(f"{exc}; nothing was run")
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 0:
        return _usage("--workers must be >= 0")
    try:
        output = _output(scenario, args)
    except (ImportError, ValueError, OSError) as exc:
        return _usage(f"cannot use the output {args.output or scenario.sweep.output!r}: {exc}")
    n_tasks = len(plans)
    use_dask = bool(args.scheduler) or (workers > 0 and n_tasks > 1)
    # a scenario's own FMUs (fmus: / components:) are files named in it, not shipped yet: such a
    # sweep runs only where the workers share this machine's files (a LocalCluster, as before)
    own_fmus = use_dask and _fmu_files(scenario)
    if own_fmus and (args.scheduler or output.url is not None):
        return _usage("a sweep with its own FMUs (fmus: / components:) cannot run on a Dask cluster or"
                      " to a URL yet: those FMU files are not shipped to the workers; use --workers N"
                      " (a LocalCluster on this machine) or --workers 0")
    fmu_paths = None
    if args.engine == "fmu":
        from swarm_fmu_fmus.build import ensure_built
        fmu_paths = ensure_built(Path(args.fmu_dir) if args.fmu_dir else None)
    from swarm_fmu_fmus import compiled_pyx
    for ext in compiled_pyx.ALL:    # the runs' logs encoded and their network rows computed in C, here
        ext.build()                 # and in a LocalCluster's workers
    tasks = tasks_for(scenario, planner, plans, output, args.engine, fmu_paths)
    session = shipment = None
    if use_dask:
        from .dask import Unreachable, connect
        from . import ship
        inline_max, chunk = ship.log_limits()
        how = ({"mode": "fsspec", "url": output.url} if output.url is not None
               else {"mode": "return", "inline_max": inline_max})
        if not own_fmus:
            shipment = ship.pack(fmu_paths, scenario)
            tasks = shipped(tasks, shipment, how)
        try:
            session = connect(args.scheduler, workers)
        except Unreachable as exc:
            print(f"swarm-run: {exc}; nothing was run", file=sys.stderr)
            return EXIT_FAILED
        except KeyboardInterrupt:
            print("swarm-run: interrupted while connecting to Dask; nothing was run", file=sys.stderr)
            return exits.INTERRUPTED[signal.SIGINT]
    elif output.url is not None:            # in this process, to an fsspec URL
        tasks = [{**t, "log": {"mode": "fsspec", "url": output.url}} for t in tasks]
    subset = bool(chosen) or sw.only is not None
    summary = Summary(output, plans, {t["index"]: t["overrides"] for t in tasks},
                      scenario.simulation.tolerances_deg, name="summary-only" if subset else "summary",
                      title=scenario.name)

    def raise_(exc_type):           # while waiting for Dask: the signal stops the wait
        def handler(signum, frame):
            raise exc_type()
        return handler
    from .report import ReportProcess, due
    report = ReportProcess()        # the parquet table's and the histogram's imports, on a free core
    local_workers = 0 if session is None or session.cluster is None else workers
    remote = session is not None and session.cluster is None

    def report_due():
        if due(len(tasks) - len(summary.rows), local_workers, remote):
            report.start()
    previous = signal.signal(signal.SIGTERM, raise_(_Terminated))
    previous_int = signal.getsignal(signal.SIGINT)
    progress = None
    code, lost_scheduler = EXIT_OK, None
    t0 = time.perf_counter()
    try:
        from .progress import Progress
        progress = Progress(len(tasks), scenario.name, quiet=args.quiet)

        def done(row, size=None):
            summary.add(row, size)
            progress.run_done(row)
            if row["status"] != "ok":
                progress.write(f"run {row['index']}: {row['status']}: {row['error'][:300]}")
            report_due()
        report_due()
        if session is not None:
            from .dask import run_on_dask
            progress.write(f"dask: {session.label}" + (f" started in {session.startup:.2f} s" if session.cluster
                                                      else "") + (f"; logs come back to {output}" if shipment is not None
                              else f"; logs written in place, in {output}"), info=True)
            run_on_dask(tasks, done, session=session, progress=progress, output=output, shipment=shipment)
        else:                  # in this process: signals only set a flag, seen at step boundaries
            from .worker import run_one
            with StopOnSignal() as stop:
                for task in tasks:
                    if stop.signum is not None:
                        raise Interrupted(stop.signum)
                    run_one(task, deliver=lambda row, k=task["index"]: _deliver_local(row, k, done, output), stop=stop)
    except Interrupted as e:
        code = 130 if e.signum == signal.SIGINT else 143
    except SchedulerLost as e:
        code, lost_scheduler = EXIT_FAILED, str(e)
    except KeyboardInterrupt:
        code = 130
    except _Terminated:
        code = 143
    finally:
        try:
            if session is not None:         # quietly: a lost scheduler is said once, below
                from .dask import quiet_logs, stop as stop_dask
                with quiet_logs():
                    stop_dask(session.client, session.cluster)
        finally:
            if code != EXIT_OK:      # runs cut off in a worker that was shut down: no log to keep
                output.clean_parts()
            signal.signal(signal.SIGTERM, previous)
            signal.signal(signal.SIGINT, previous_int)
            if progress is not None:
                progress.close()
            lost = summary.verify()
            for k in lost:
                print(f"swarm-run: run {k}: {summary.rows[k]['error']}", file=sys.stderr)
            try:
                files = summary.write(final=True, report=report if code == EXIT_OK else None)
            finally:
                if code != EXIT_OK:
                    report.close()
    wall = time.perf_counter() - t0
    if lost_scheduler is not None:
        print(f"swarm-run: {lost_scheduler} after {len(summary.rows)} of {len(tasks)} runs; the others were not"
              f" made; finished runs kept in {output}, table: {files[0] if files else 'none'}", file=sys.stderr)
        return code
    if code != EXIT_OK:
        print(f"swarm-run: sweep interrupted after {len(summary.rows)} of {len(tasks)} runs; "
              f"finished runs kept in {output}, table: {files[0] if files else 'none'}", file=sys.stderr)
        return code
    try:
        plots = summary.histogram()
    finally:
        report.close()
    if not args.quiet:
        summary.print_report(wall, files, plots)
    return EXIT_OK if all(r["status"] == "ok" for r in summary.rows.values()) else EXIT_FAILED


def _deliver_local(row, index, done, output):
    """A run made in this process: its log is where it was written, or was put to a URL."""
    row = {**row, "index": index}
    info = row.pop("log", None)
    size = None
    if info is not None:
        row["mcap"], size = output.where(info["name"]), info["size"]
    done(row, size)
