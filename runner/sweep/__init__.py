"""`swarm-run SWEEP.yaml`: every run of a scenario's `sweep` section, serially or on Dask.

- ``--workers 0``: in this process, one run after the other (the reference).
- ``--workers N`` (default: the number of cores): a ``dask.distributed.LocalCluster`` of N
  worker processes (one thread each); ``--scheduler ADDRESS``: an existing Dask cluster
  (its workers need this environment, the FMU folder and the output folder at the same paths).
- A single run (``--run-index K``, or ``--set sweep.only=K``) always runs in-process.

Output (default ``out/<name>/``, or ``sweep.output``, or ``-o FOLDER``): ``run-<k>.mcap``
per run (``.failed.mcap`` / ``.interrupted.mcap`` when it did not finish), ``summary.csv``
(and ``summary.parquet`` with pyarrow), one row per run, and ``settling-times.png``. With
``only``/``--run-index`` the table is ``summary-only.csv``, so the full one is kept. A failed
run is a row with its error; Ctrl-C / SIGTERM keeps every finished run and the table of what
finished. Exit codes: 0 all runs ok, 1 some run failed, 2 bad sweep, 130 / 143 interrupted.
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


def tasks_for(scenario, planner, plans, out_dir: Path, engine: str, fmu_paths):
    width = max(4, len(str(scenario.sweep.total - 1)))
    meta = {"sweep": scenario.name, "sweep_runs": str(scenario.sweep.total),
            "sweep_master_seed": str(scenario.sweep.seed)}
    return [{"index": p.index, "path": planner.path, "overrides": planner.overrides(p),
             "mcap": str(out_dir / f"run-{p.index:0{width}d}.mcap"), "engine": engine,
             "fmu_paths": {k: str(v) for k, v in (fmu_paths or {}).items()},
             "meta": {**meta, "sweep_index": str(p.index), "sweep_seed": str(p.seed),
                      "sweep_grid": p.grid, "sweep_values": p.values}} for p in plans]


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
    out_dir = exits.sweep_output(scenario, args.output)
    fmu_paths = None
    if args.engine == "fmu":
        from swarm_fmu_fmus.build import ensure_built
        fmu_paths = ensure_built(Path(args.fmu_dir) if args.fmu_dir else None)
    tasks = tasks_for(scenario, planner, plans, out_dir, args.engine, fmu_paths)
    subset = bool(chosen) or sw.only is not None
    summary = Summary(out_dir, plans, {t["index"]: t["overrides"] for t in tasks},
                      scenario.simulation.tolerances_deg, name="summary-only" if subset else "summary",
                      title=scenario.name)
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 0:
        return _usage("--workers must be >= 0")
    def raise_(exc_type):           # while waiting for Dask: the signal stops the wait
        def handler(signum, frame):
            raise exc_type()
        return handler
    previous = signal.signal(signal.SIGTERM, raise_(_Terminated))
    previous_int = signal.getsignal(signal.SIGINT)
    bar = None
    code = EXIT_OK
    t0, started = time.perf_counter(), time.time()
    try:
        from tqdm import tqdm
        bar = tqdm(total=len(tasks), unit="run", desc=scenario.name, disable=True if args.quiet else None)

        def done(row):
            summary.add(row)
            bar.update(1)
            if row["status"] != "ok":
                bar.write(f"run {row['index']}: {row['status']}: {row['error'][:300]}", file=sys.stderr)
        if args.scheduler or (workers > 0 and len(tasks) > 1):
            from .dask import run_on_dask
            info = run_on_dask(tasks, done, address=args.scheduler, workers=workers)
            if not args.quiet:
                print(f"dask: {info}", file=sys.stderr)
        else:                  # in this process: signals only set a flag, seen at step boundaries
            from .worker import run_one
            with StopOnSignal() as stop:
                for task in tasks:
                    if stop.signum is not None:
                        raise Interrupted(stop.signum)
                    run_one(task, deliver=lambda row, k=task["index"]: done({**row, "index": k}), stop=stop)
    except Interrupted as e:
        code = 130 if e.signum == signal.SIGINT else 143
    except KeyboardInterrupt:
        code = 130
    except _Terminated:
        code = 143
    finally:
        if code != EXIT_OK:      # runs cut off in a worker that was shut down: no log to keep
            for part in out_dir.glob(".run-*.mcap.*.part"):
                part.unlink(missing_ok=True)
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
        if bar is not None:
            bar.close()
        files = summary.write(final=True)
    wall = time.perf_counter() - t0
    if code != EXIT_OK:
        print(f"swarm-run: sweep interrupted after {len(summary.rows)} of {len(tasks)} runs; "
              f"finished runs kept in {out_dir}, table: {files[0] if files else 'none'}", file=sys.stderr)
        late = [t["mcap"] for t in tasks if t["index"] not in summary.rows and Path(t["mcap"]).exists()
                and Path(t["mcap"]).stat().st_mtime >= started]     # not a file of an earlier sweep
        for path in late:               # finished in a worker while the cluster was shut down
            print(f"swarm-run: {path} finished during the shutdown; it is not in the table", file=sys.stderr)
        return code
    plots = summary.histogram()
    if not args.quiet:
        summary.print_report(wall, files, plots)
    return EXIT_OK if all(r["status"] == "ok" for r in summary.rows.values()) else EXIT_FAILED
