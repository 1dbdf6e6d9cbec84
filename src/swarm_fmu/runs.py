"""One scenario run in this process, with its full-resolution measures returned as a dict.

`swarm-run` prints its summary table; a reproduction needs the numbers themselves. `run_case`
loads a scenario (with `--set` overrides), steps it with the runner's own collaborators
(make_plant, make_network, master.run, SummarySink, and the MCAP sink when `out` is given)
and returns, for every satellite and pair, the settling time at each tolerance computed
with `analysis.settling_time` on EVERY step (not the decimated log), the final error,
the error floor (max, and median, over the last `floor_window` seconds), the integral of the error over
the run (IAE, deg s: "larger maintenance errors" as one number), and per satellite the share
of steps in which the commanded torque exceeded the limit.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .analysis import pair_angles_deg_array, settling_time

FLOOR_WINDOW_S = 10.0   #: the floor is the max error over [t_end - 10 s, t_end]


def _measures(t, err, tolerances, floor_from):
    tail = err[t >= floor_from]
    return {"settling": {repr(float(tol)): settling_time(t, err, tol) for tol in tolerances},
            "final_deg": float(err[-1]), "floor_deg": float(np.max(tail)) if tail.size else math.nan,
            "floor_median_deg": float(np.median(tail)) if tail.size else math.nan,
            "peak_deg_after_1s": float(np.max(err[t >= 1.0])) if np.any(t >= 1.0) else math.nan,
            "iae_deg_s": float(np.sum(0.5 * (err[1:] + err[:-1]) * np.diff(t))) if err.size > 1 else 0.0}


def run_case(scenario_path, overrides=(), out: Path | None = None, engine: str = "direct",
             tolerances=None, floor_window: float = FLOOR_WINDOW_S) -> dict:
    """Run one scenario; returns its measures (plain JSON-able dict).

    `tolerances` defaults to the scenario's `simulation.tolerances_deg`. With `out` the
    MCAP log is written there exactly as `swarm-run` writes it.
    """
    import swarm_fmu
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.build_run import make_network, make_plant
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.sinks import McapSink, SummarySink

    sc = load_scenario(scenario_path, overrides=list(overrides))
    sim = sc.simulation
    tolerances = tuple(tolerances or sim.tolerances_deg)
    t0 = time.perf_counter()
    network = make_network(sc)
    plant = make_plant(sc, engine)
    summary = SummarySink(sc)
    sinks = [summary]
    rec = None
    if out is not None:
        from swarm_fmu.mcaplog.writer import McapRecorder
        meta = {"version": swarm_fmu.__version__, "scenario": sc.name, "h": repr(sim.h),
                "t_end": repr(sim.t_end), "seed": str(sim.seed), "engine": engine,
                "log_every": str(sim.log_every), "substeps": str(sim.substeps),
                "overrides": " ".join(overrides)}
        rec = McapRecorder(Path(out), satellites=[s.name for s in sc.satellites],
                           links=[(l.sender_name, l.receiver_name) for l in sc.network.links],
                           metadata=meta,
                           attachments=[("scenario.yaml", sc.effective_text.encode("utf-8"),
                                         "application/yaml")])
        sinks.append(McapSink(rec, sim.log_every, sim.n_steps))
    status = "ok"
    try:
        run(sc, plant, network, sinks)
    except Exception as e:  # a diverged run is a result too: record it, keep what was logged
        status = f"failed: {e}"
    finally:
        plant.close()
        if rec is not None:
            rec.close("ok") if status == "ok" else rec.close("failed", message=status)
    n = summary.steps
    t = summary.t[:n]
    floor_from = sim.t_end - floor_window
    sats = {}
    for i, name in enumerate(summary.names):
        m = _measures(t, summary.theta[:n, i], tolerances, floor_from)
        m["saturated_share"] = summary.saturated[i] / max(n, 1)
        m["peak_torque_cmd"] = summary.peak[i]
        sats[name] = m
    theta_ij = pair_angles_deg_array(summary.sigma[:n])
    pairs = {p: _measures(t, theta_ij[:, j], tolerances, floor_from) for j, p in enumerate(summary.pairs)}
    return {"scenario": sc.name, "overrides": list(overrides), "h": sim.h, "t_end": sim.t_end,
            "engine": engine, "status": status, "warnings": list(sc.warnings), "steps": n, "wall_s": time.perf_counter() - t0,
            "tolerances": [float(x) for x in tolerances], "satellites": sats, "pairs": pairs,
            "mcap": str(out) if out is not None else None}


def worst(result: dict, group: str, key: str, tol=None):
    """The largest measure over the satellites or pairs of a result (None = not settled wins)."""
    vals = []
    for m in result[group].values():
        vals.append(m["settling"][repr(float(tol))] if key == "settling" else m[key])
    if any(v is None for v in vals):
        return None
    return max(vals)


def swarm_settling(result: dict, tol):
    """Settling of the whole swarm: the latest over every |theta_ei| and every |theta_ij| (None = not settled)."""
    a, b = worst(result, "satellites", "settling", tol), worst(result, "pairs", "settling", tol)
    return None if a is None or b is None else max(a, b)


def swarm_floor(result: dict, group: str = "satellites") -> float:
    """The largest error floor (max over the last window) over the satellites or the pairs."""
    return max(m["floor_deg"] for m in result[group].values())
