"""One run of a sweep, where it executes: in this process (serial) or in a Dask worker.

Worker-side cache: ``_POOLS``, a module-level dict keyed by (FMU build hash, FMU folder), holds
a :class:`PlantPool` per build: the .fmu files extracted once, and every FMI instance made so
far, keyed by (model, instance name). A run takes its instances from the pool; an instance
used before is ``fmi2Reset`` (pythonfmu re-creates the slave object) and then set up and
parameterised exactly like a fresh one, which gives bit-identical results
(tests/runner/sweep/test_sweep_pool.py). A process therefore instantiates each (model, name) once,
instead of 2n + 1 instances per run (each instantiation leaks 10-40 KB, and fmpy crashes after
~1000 re-instantiations). An instance that returned fmi2Fatal is dropped, never freed.
"""
from __future__ import annotations

import atexit
import dataclasses
import json
import math
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from ..fmi import Fmu, Instance
from ..plant_fmu import FmuPlant
from ..signals import deferred_signals

PAIR_CHUNK = 256          #: pairs measured at once (bounds the memory of the pair measures)
_POOLS: dict = {}


class PlantPool:
    """Extracted FMUs and reusable instances of one FMU build."""

    def __init__(self, fmu_paths: dict):
        from fmpy import extract
        self.dir = Path(tempfile.mkdtemp(prefix="swarm_fmu_pool_"))
        self.fmus = {name: Fmu(extract(str(p), str(self.dir / name))) for name, p in fmu_paths.items()}
        self.free: dict = {}
        self.created = self.reused = self.dropped = 0

    def take(self, model: str, name: str) -> Instance:
        inst = self.free.pop((model, name), None)
        if inst is not None:
            try:
                inst.reset()
                self.reused += 1
                return inst
            except Exception:            # a reset that fails: leave it alone, make a new one
                self.dropped += 1
        self.created += 1
        return Instance(self.fmus[model], name)

    def give_back(self, inst: Instance):
        if inst.fatal or inst._c is None:
            self.dropped += 1            # fatal: freeing it would double-free inside pythonfmu
            return
        self.free[(inst.fmu.md.modelName, inst.name)] = inst

    def close(self):
        for inst in self.free.values():
            inst.terminate_and_free()
        self.free.clear()
        shutil.rmtree(self.dir, ignore_errors=True)


def pool_for(fmu_paths: dict) -> PlantPool:
    folder = Path(next(iter(fmu_paths.values()))).parent
    marker = folder / "BUILD-HASH"
    key = (marker.read_text().strip() if marker.exists() else "", str(folder.resolve()))
    if key not in _POOLS:
        if not _POOLS:
            atexit.register(close_pools)
        _POOLS[key] = PlantPool(fmu_paths)
    return _POOLS[key]


def close_pools():
    while _POOLS:
        _POOLS.popitem()[1].close()


class PooledFmuPlant(FmuPlant):
    """FmuPlant whose instances come from (and go back to) a PlantPool."""

    def __init__(self, scenario, fmu_paths: dict, pool: PlantPool):
        self._pool = pool
        self.instances = []
        try:
            super().__init__(scenario, fmu_paths)
        except BaseException:
            self.close()
            raise

    def _new(self, fmu, name, params):
        inst = self._pool.take(fmu.md.modelName, name)
        self.instances.append(inst)
        inst.setup(0.0)
        inst.set_parameters(params)
        return inst

    def close(self):
        for inst in self.instances:
            self._pool.give_back(inst)
        self.instances = []
        if getattr(self, "_tmp", None) is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)


# ---- measures --------------------------------------------------------------------------------

def measure(summary, tolerances) -> dict:
    """Worst-over-the-swarm measures of one run from its SummarySink's accumulators (every
    step; the pairs are the sink's, output.pairs). `tolerances`: the sink's, in any order."""
    n = summary.steps
    acc = summary.accumulators()
    N, tols = len(summary.names), list(summary.tolerances)
    settle = {tol: acc["settling"][tols.index(tol)] for tol in tolerances}
    final = acc["final"]
    err = {tol: float(np.max(settle[tol][:N])) for tol in tolerances}
    pair = {tol: 0.0 for tol in tolerances}
    final_pair = 0.0
    n_pairs = final.size - N
    for c in range(N, final.size, PAIR_CHUNK):                   # chunks as the whole-series code
        final_pair = max(final_pair, float(np.max(final[c:c + PAIR_CHUNK])))
        for tol in tolerances:
            pair[tol] = max(pair[tol], float(np.max(settle[tol][c:c + PAIR_CHUNK])))
    out = {}
    for tol in tolerances:
        out[f"settle_{tol:g}deg"] = max(err[tol], pair[tol])
    for tol in tolerances:
        out[f"settle_err_{tol:g}deg"] = err[tol]
    for tol in tolerances:
        out[f"settle_pair_{tol:g}deg"] = pair[tol] if n_pairs else math.nan
    out["final_err_deg"] = float(np.max(final[:N]))
    out["final_pair_deg"] = final_pair if n_pairs else math.nan
    out["peak_torque"] = float(max(summary.peak))
    out["saturated_share"] = float(max(summary.saturated)) / max(n, 1)
    return out


# ---- one run ---------------------------------------------------------------------------------

def _one_line(text: str) -> str:
    return " | ".join(line.strip() for line in str(text).splitlines() if line.strip())


def _load(task: dict):
    """The run's scenario: from the sweep file (in this process), or from the text the client
    shipped (a worker reads none of the client's files)."""
    from swarm_fmu.scenario.loader import load_scenario, ScenarioError
    if "scenario" not in task:
        return load_scenario(task["path"], task["overrides"])
    from .ship import shipped_scenario
    shipped = shipped_scenario(task["scenario"])
    folder = Path(tempfile.mkdtemp(prefix="swarm_fmu_scenario_"))
    try:
        text_file = folder / "merged.yaml"
        text_file.write_text(shipped["text"], encoding="utf-8")
        try:
            sc = load_scenario(text_file, task["overrides"])
        except ScenarioError as exc:      # located in the file as the client gave it
            raise ScenarioError([dataclasses.replace(p, file=shipped["path"]) if p.file == str(text_file) else p
                                 for p in exc.problems]) from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return dataclasses.replace(sc, source_path=shipped["path"], source_text=shipped["source_text"])


def _fmu_paths(task: dict) -> dict:
    if task.get("fmus"):                       # shipped by the client (sweep.ship)
        from .ship import shipped_fmus
        return dict(shipped_fmus(task["fmus"]))
    return {k: Path(v) for k, v in task["fmu_paths"].items()}


def run_one(task: dict, deliver=None, stop=None) -> dict:
    """Load, run, log and measure one run of a sweep; returns its summary.csv row, after
    passing it to ``deliver(row)`` (if given) with Ctrl-C deferred from closing the log on.

    ``task["log"]`` says where the MCAP goes: ``{"mode": "path"}`` (the default) writes it at
    ``task["mcap"]``; ``"return"`` / ``"fsspec"`` write it in this worker's scratch space and
    send it (sweep.ship.send_log: the row's ``log`` entry). Never raises for a failing run (the
    row says why); an interrupt (``stop``'s Interrupted, KeyboardInterrupt, ...) is re-raised
    after the run's MCAP was closed as interrupted."""
    from swarm_fmu.scenario.loader import ScenarioError
    from ..assemble import SetupError, execute

    t0 = time.perf_counter()
    row = {"status": "ok", "error": "", "worker": f"{socket.gethostname()}:{os.getpid()}"}
    how = task.get("log") or {"mode": "path"}
    scratch = None

    def finish(**fields):
        row.update(fields, wall_s=time.perf_counter() - t0)
        if deliver is not None:
            deliver(row)
        return row

    try:
        sc = _load(task)
    except ScenarioError as exc:
        return finish(status="invalid", error=_one_line("; ".join(str(p) for p in exc.problems)))
    except LookupError as exc:                # nothing shipped to this worker
        return finish(status="failed", error=_one_line(f"setting up the run failed: {exc}"))
    if how["mode"] == "path":
        out = Path(task["mcap"])
        for stale in (out.with_suffix(".failed.mcap"), out.with_suffix(".interrupted.mcap")):
            stale.unlink(missing_ok=True)
    else:
        from .ship import scratch_dir
        scratch = scratch_dir()
        out = scratch / Path(task["mcap"]).name
    meta = {**{k: (v if isinstance(v, str) else json.dumps(v)) for k, v in task["meta"].items()},
            "sweep_overrides": json.dumps(task["overrides"])}
    plant = None
    try:
        try:                         # setting up can fail too (e.g. an FMU refusing a parameter)
            fmu_paths = _fmu_paths(task) if task["engine"] == "fmu" else {}
            if task["engine"] == "fmu" and task.get("pool", True) and not sc.uses_own_fmus:
                plant = PooledFmuPlant(sc, fmu_paths, pool_for(fmu_paths))
            # the log in this process: a process of its own, forked per run from a sweep's process
            # (which holds the FMU pool), made a serial run ~20 % slower (docs/performance.md)
            res = execute(sc, out, task["engine"], plant=plant, extra_meta=meta, stop=stop, log_process=False,
                          fmu_dir=Path(next(iter(fmu_paths.values()))).parent if fmu_paths else None)
        except (SetupError, Exception) as exc:
            return finish(status="failed", error=_one_line(f"setting up the run failed: {exc}"))
        if res.interrupt is not None:
            raise res.interrupt
        with deferred_signals():
            fields = dict(status=res.status, error=_one_line(res.message), mcap=str(res.log),
                          steps=res.summary.steps, t_reached=res.t_reached)
            if res.status == "ok":
                fields.update(measure(res.summary, sc.simulation.tolerances_deg))
            if scratch is not None and res.log is not None:
                from .ship import send_log
                fields["mcap"] = Path(res.log).name
                try:
                    fields["log"] = send_log(res.log, how)
                except Exception as exc:           # e.g. the object store refused the put
                    fields.update(status="lost", error=_one_line(f"the log could not be sent: {exc!r}"),
                                  mcap="")
            return finish(**fields)
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
