"""One run, assembled in one place: scenario -> plant, network, sinks, log -> an Outcome.

Every way of running a scenario goes through :func:`execute`: ``swarm-run`` (which prints the
summary table), a sweep's run (``sweep.worker``, which measures the row) and the
reproduction (``run_case``, which returns every measure). So every MCAP carries the same
metadata and the same attachments: ``scenario.yaml`` (the file as written) and
``effective.yaml`` (the merged document after ``extends`` and ``--set``, the one that re-makes
the run).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

from swarm_fmu.mcaplog.recovery import McapWriteError
from swarm_fmu.network import make as network_make
from swarm_fmu.wiring.check import FmuInterfaceError

from .first_build import build_first
from .fmu_error import FmuError
from .master import Progress, run
from .signals import Interrupted
from .plant import Plant
from .run_log import (RUN_KEYS, LogError, attachments, close_log_and_plant, from_log,  # noqa: F401 (from here too)
                      metadata, open_recorder, start_log, write_error_message)
from .sinks import McapSink
from .summary_sink import FLOOR_WINDOW_S, SummarySink, floor_measures


class DirectEngineRefused(FmuInterfaceError):
    """The direct engine runs the built-in models only."""


def check_fmus(scenario, fmu_paths: dict):
    """(wiring, problems): whether every FMU the scenario names fits its role or connections
    (swarm_fmu.wiring.check), read from the modelDescriptions, before anything is instantiated."""
    from fmpy import read_model_description
    from swarm_fmu.scenario.errors import Problem
    from swarm_fmu.wiring import swarm_wiring
    from swarm_fmu.wiring.check import check_wiring
    wiring = swarm_wiring(scenario)
    problems, mds, seen = [], {}, {}
    for c in wiring.components:
        if c.role == "network" or c.entry is None:
            continue
        e = c.entry
        if c.fmu is None and c.model not in fmu_paths:
            problems.append(Problem(e.pos.file, e.pos.line, e.pos.column, e.path,
                                    f"no built-in FMU named {c.model!r}", "one of " + ", ".join(sorted(fmu_paths))))
            continue
        src = c.fmu or str(fmu_paths[c.model])
        if src not in seen:
            try:
                seen[src] = read_model_description(src)
            except Exception as exc:      # not a zip, no modelDescription.xml, not FMI 2.0 ...
                seen[src] = None
                problems.append(Problem(e.pos.file, e.pos.line, e.pos.column, e.path,
                                        f"cannot read {src} as an FMI 2.0 FMU: {exc}"))
        if seen[src] is not None:
            if seen[src].coSimulation is None:
                problems.append(Problem(e.pos.file, e.pos.line, e.pos.column, e.path,
                                        f"{src} is not a Co-Simulation FMU"))
            else:
                mds[c.name] = seen[src]
    problems += check_wiring(wiring, mds)
    return wiring, list(dict.fromkeys(problems))


def make_plant(scenario, engine: str, fmu_dir=None, processes: int = 1) -> Plant:
    """The scenario's plant: ``engine`` "fmu" (the built FMUs through fmpy) or "direct";
    ``processes`` > 1: the FMU engine's instances over that many worker processes
    (plant_procs.ProcessPlant). Raises FmuInterfaceError (every problem) if the scenario's own
    FMUs do not fit, or cannot be split over processes (plant_procs.ProcessesRefused)."""
    if processes > 1:
        from .plant_procs import ProcessesRefused, refusal
        why = refusal(scenario, engine, processes)
        if why is not None:
            raise ProcessesRefused([why])
    if engine == "direct":
        if scenario.uses_own_fmus:
            raise DirectEngineRefused(["the direct engine runs the built-in models only; this scenario names"
                                       " its own FMUs (fmus: / components:): use --engine fmu"])
        from .plant_direct import DirectPlant
        return DirectPlant(scenario)
    from swarm_fmu_fmus.build import ensure_built
    from .plant_fmu import FmuPlant
    paths = ensure_built(fmu_dir)
    wiring = None
    if scenario.uses_own_fmus:
        wiring, problems = check_fmus(scenario, paths)
        if problems:
            raise FmuInterfaceError(problems)
    if processes > 1:
        from .plant_procs import ProcessPlant
        return ProcessPlant(scenario, paths, processes, wiring)
    return FmuPlant(scenario, paths, wiring)


def make_network(scenario, **kw):
    """The scenario's network block (swarm_fmu.network.make.make_network), its rows computed by
    the compiled rowsc where it is built (compiled_pyx.ROWS; else in Python: the same floats)."""
    from swarm_fmu import extension
    from swarm_fmu.network import rows
    from swarm_fmu_fmus.compiled_pyx import ROWS
    rows.use_compiled(extension.load(ROWS.path(), ROWS.name, ROWS.fallback))
    return network_make.make_network(scenario, **kw)


class SetupError(Exception):
    """The plant or the network could not be set up; nothing was written."""


@dataclass
class Outcome:
    """How a run ended: ``status`` ok | failed | interrupted, with the run's summary sink."""
    status: str
    message: str
    summary: SummarySink
    log: Path | None            #: the final MCAP (<name>.mcap, .failed.mcap or .interrupted.mcap)
    wall_s: float               #: the run's wall time, without build_s
    interrupt: BaseException | None = None   #: the Interrupted / KeyboardInterrupt that stopped it
    write_error: BaseException | None = None  #: the McapWriteError if the log could not be written
    build_s: float = 0.0        #: the time spent first building what the run needs (0: all was built)
    built: str = ""             #: what was built then (first_build.build_first)

    @property
    def t_reached(self) -> float:
        return max(self.summary.steps - 1, 0) * self.summary.h


def execute(scenario, out: Path | None, engine: str = "fmu", *, plant=None, fmu_dir=None,
            extra_meta: dict | None = None, stop=None, progress: Progress | None = None,
            processes: int = 1, log_process: bool = True) -> Outcome:
    """Set up, run and log one scenario; never raises for a run that fails or is interrupted
    (the Outcome says so). Raises SetupError if the plant or network cannot be made (nothing
    written then), FmuInterfaceError if the scenario's FMUs do not fit or cannot be split over
    ``processes``. ``plant``: a ready plant to use (the sweep's pooled one; else one is made,
    over ``processes`` processes, and its making is in the wall time as the run's other set-up);
    it is closed at the end either way. ``stop``: a StopOnSignal, checked at every step boundary.
    ``log_process`` False: the log is written in this process even where a core is free."""
    t0 = time.perf_counter()
    started = start_log(out, processes) if plant is None and log_process else None
    build_s, built = 0.0, ""
    try:
        network = make_network(scenario)
        if plant is None:
            build_s, built = build_first(engine, fmu_dir)      # a first run's build: not the run's time
            t0 += build_s
            plant = make_plant(scenario, engine, fmu_dir, processes)
    except BaseException as e:
        if started is not None:
            started.discard()
        if isinstance(e, FmuInterfaceError) or not isinstance(e, Exception):
            raise                      # the scenario's FMUs do not fit (exit 2), or an interrupt
        if plant is not None:
            plant.close()
        raise SetupError(str(e)) from e
    summary = SummarySink(scenario, keep_series=False)     # online: memory flat in t_end
    rec = None
    try:
        if out is not None:
            rec = open_recorder(scenario, out, engine, extra_meta, plant, started, own_process=log_process)
    except McapWriteError as e:        # the log cannot even be created: nothing was run
        plant.close()
        return Outcome("failed", write_error_message(e), summary, None,
                       time.perf_counter() - t0, write_error=e, build_s=build_s, built=built)
    except BaseException:
        if started is not None:
            started.discard()          # a no-op once it opened (or failed to open) the log
        plant.close()
        raise
    sinks = ([McapSink(rec, scenario.simulation.log_every, scenario.simulation.n_steps,
                       extras=bool(getattr(plant, "extra_topics", ())))] if rec else [])
    sinks += [summary] + ([stop] if stop is not None else [])     # stop last: step k is logged
    status, message, interrupt, werr = "ok", "", None, None
    try:
        run(scenario, plant, network, sinks, progress)
    except McapWriteError as e:        # disk full, I/O error, folder read-only: stop, keep what fits
        status, message, werr = "failed", str(e), e
    except FmuError as e:
        status, message = "failed", str(e)
    except Interrupted as e:
        status, message, interrupt = "interrupted", str(e), e
    except KeyboardInterrupt as e:     # SIGINT through a handler installed by someone else
        status, message, interrupt = "interrupted", "interrupted by SIGINT", e
    except Exception as e:             # a bug, not bad input: keep the log, say what happened
        status, message = "failed", f"internal error: {e!r}"
    except BaseException as e:         # e.g. SystemExit from a SIGTERM handler: close, then stop
        status, message, interrupt = "interrupted", f"interrupted ({type(e).__name__})", e
    finally:
        final, close_err = close_log_and_plant(rec, plant, status, message)
        if close_err is not None:
            status, werr = "failed", close_err
    if werr is not None:
        message = write_error_message(werr, message if message != str(werr) else "")
    return Outcome(status, message, summary, final, time.perf_counter() - t0, interrupt, werr, build_s, built)


# ---- the reproduction's measures of one run -------------------------------------------------

#: FLOOR_WINDOW_S (runner/summary_sink.py): the floor is the max error over [t_end - 10 s, t_end]


def _measures(acc, c, tolerances, fmax, fmed):
    """Column c of SummarySink.accumulators() as run_case reports it (the whole-series formulas:
    settling_time per tolerance, err[-1], max and median of the floor window, max over t >= 1 s,
    the trapezoid's np.sum)."""
    return {"settling": {repr(float(tol)): (None if math.isinf(x) else float(x))
                         for tol, x in zip(tolerances, acc["settling"][:, c])},
            "final_deg": float(acc["final"][c]), "floor_deg": float(fmax[c]),
            "floor_median_deg": float(fmed[c]), "peak_deg_after_1s": float(acc["peak_after_1s"][c]),
            "iae_deg_s": float(acc["iae"][c])}


def run_case(scenario_path, overrides=(), out: Path | None = None, engine: str = "direct",
             tolerances=None, floor_window: float = FLOOR_WINDOW_S) -> dict:
    """Run one scenario; returns its measures (plain JSON-able dict).

    For every satellite and pair: the settling time at each tolerance computed on EVERY step
    (not the decimated log), the final error, the error floor (max, and median, over the last
    `floor_window` seconds), the integral of the error (IAE, deg s), and per satellite the
    share of steps in which the commanded torque exceeded the limit. `tolerances` defaults to
    the scenario's `simulation.tolerances_deg`; with `out` the MCAP is written as swarm-run does.
    """
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(scenario_path, overrides=list(overrides))
    sim = sc.simulation
    tolerances = tuple(tolerances or sim.tolerances_deg)
    if not floor_window <= FLOOR_WINDOW_S:
        raise ValueError(f"floor_window {floor_window!r} s: the summary keeps the last {FLOOR_WINDOW_S:g} s")
    # the summary's accumulators are made per tolerance: run with the ones asked for
    sc_run = dataclasses.replace(sc, simulation=dataclasses.replace(sim, tolerances_deg=tolerances))
    res = execute(sc_run, Path(out) if out is not None else None, engine)
    if res.interrupt is not None:
        raise res.interrupt
    status = "ok" if res.status == "ok" else f"failed: {res.message}"
    summary = res.summary
    n = summary.steps
    acc = summary.accumulators()
    fmax, fmed = floor_measures(acc, sim.t_end - floor_window)
    sats = {}
    for i, name in enumerate(summary.names):
        m = _measures(acc, i, tolerances, fmax, fmed)
        m["saturated_share"] = summary.saturated[i] / max(n, 1)
        m["peak_torque_cmd"] = summary.peak[i]
        sats[name] = m
    N = len(summary.names)
    pairs = {p: _measures(acc, N + j, tolerances, fmax, fmed) for j, p in enumerate(summary.table_pairs)}
    return {"scenario": sc.name, "overrides": list(overrides), "h": sim.h, "t_end": sim.t_end,
            "engine": engine, "status": status, "warnings": list(sc.warnings), "steps": n,
            "wall_s": res.wall_s, "tolerances": [float(x) for x in tolerances], "satellites": sats,
            "pairs": pairs, "mcap": str(res.log) if res.log is not None else None}
