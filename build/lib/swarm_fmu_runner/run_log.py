"""The run's MCAP log as execute() makes it: its metadata and attachments, where it is written
(in process, or by a process of its own: procs_policy.background_log), how it is closed with
the plant, the one-line message of a log that could not be written, and a run re-made from its
log (``swarm-run --from``)."""
from __future__ import annotations

from pathlib import Path

from swarm_fmu.mcaplog.recovery import McapWriteError

from .summary_sink import selected_pair_names


def metadata(scenario, engine: str, extra: dict | None = None, plant=None) -> dict[str, str]:
    """The MCAP's ``swarm_fmu`` metadata record of a run: the settings, the ``--set`` overrides,
    and (``fmus``, JSON) the model name, GUID and sha256 of every FMU the run used."""
    import json
    import swarm_fmu
    sim = scenario.simulation
    meta = {"version": swarm_fmu.__version__, "scenario": scenario.name, "h": repr(sim.h),
            "t_end": repr(sim.t_end), "seed": str(sim.seed), "engine": engine,
            "log_every": str(sim.log_every), "substeps": str(sim.substeps),
            "overrides": json.dumps(list(scenario.overrides)),
            "fmus": json.dumps(getattr(plant, "sources", {}), sort_keys=True)}
    meta.update({k: str(v) for k, v in (extra or {}).items()})
    return meta


def attachments(scenario) -> list[tuple[str, bytes, str]]:
    return [("scenario.yaml", scenario.source_text.encode("utf-8"), "application/yaml"),
            ("effective.yaml", (scenario.effective_text or scenario.source_text).encode("utf-8"),
             "application/yaml")]


#: the metadata keys every run writes; any other key (a sweep's) is carried over by from_log
RUN_KEYS = ("version", "scenario", "h", "t_end", "seed", "engine", "log_every", "substeps", "overrides", "fmus")


class LogError(ValueError):
    """A log that cannot be re-made (not a swarm-fmu MCAP, or it lacks what a run records)."""


def from_log(path):
    """(scenario, engine, extra metadata) of the run recorded in the MCAP at ``path``: the
    effective (merged) scenario it carries, with its original file text and ``--set`` overrides
    for the new log's own record, so that the re-made MCAP is byte-identical where the FMUs are."""
    import dataclasses
    import json
    import os
    import tempfile
    from swarm_fmu.mcaplog.reader import _load
    from swarm_fmu.scenario.loader import load_scenario
    try:
        log = _load(path, messages=False)
    except Exception as e:  # noqa: BLE001 - not an MCAP, truncated, bad CRC ...
        raise LogError(f"{path}: cannot read it as an MCAP log: {e}") from None
    meta = log.metadata.get("swarm_fmu")
    if meta is None or "effective.yaml" not in log.attachments or "scenario.yaml" not in log.attachments:
        raise LogError(f"{path}: not a swarm-fmu run log (no swarm_fmu metadata or no effective.yaml)")
    effective = log.attachments["effective.yaml"].decode("utf-8")
    with tempfile.TemporaryDirectory(prefix="swarm_fmu_from_") as tmp:
        f = os.path.join(tmp, f"{meta.get('scenario', 'scenario')}.yaml")
        with open(f, "w", encoding="utf-8") as fh:
            fh.write(effective)
        sc = load_scenario(f)
    try:
        overrides = tuple(json.loads(meta.get("overrides", "[]")))
    except ValueError:                 # a log of an older version: space-separated
        overrides = tuple(meta.get("overrides", "").split())
    sc = dataclasses.replace(sc, source_text=log.attachments["scenario.yaml"].decode("utf-8"),
                             overrides=overrides, effective_text=effective)
    extra = {k: str(v) for k, v in meta.items() if k not in RUN_KEYS}
    return sc, meta.get("engine", "fmu"), extra


def open_recorder(scenario, out: Path, engine: str, extra_meta: dict | None = None, plant=None, started=None,
                  own_process: bool = True):
    """The run's MCAP recorder: in a process of its own where a core is free for it
    (procs_policy.background_log; ``started``: that process, forked earlier by start_log), else
    in this one; the same bytes either way. ``own_process`` False: in this one."""
    from .procs_policy import IDLE, background_log
    from swarm_fmu_fmus.compiled_pyx import LOG
    encoder = LOG.path()
    args = dict(stepc=None if encoder is None else str(encoder), satellites=[s.name for s in scenario.satellites],
                links=[(lk.sender_name, lk.receiver_name) for lk in scenario.network.links],
                metadata=metadata(scenario, engine, extra_meta, plant), attachments=attachments(scenario),
                components=getattr(plant, "extra_topics", ()), pairs=selected_pair_names(scenario))
    how = background_log(plant) if own_process else None
    if how is not None:
        from swarm_fmu.mcaplog.background import BackgroundRecorder
        try:
            return (started or BackgroundRecorder.start(idle=how == IDLE)).open(Path(out), **args)
        except McapWriteError:
            raise
        except OSError:                # no process could be made (EAGAIN, ENOMEM): in this one
            pass
    elif started is not None:
        started.discard()
    from swarm_fmu.mcaplog.writer import McapRecorder
    return McapRecorder(Path(out), **args)


def start_log(out, processes: int = 1) -> object | None:
    """The log's own process forked now, before the plant (over ``processes`` processes) is made
    (a smaller process to fork, and the writer imported there while the FMUs load here); None
    where the log will be written in this process. open_recorder(started=...) opens it;
    .discard() ends it unused."""
    from .procs_policy import IDLE, background_log
    how = None if out is None else background_log(processes=processes)
    if how is None:
        return None
    from swarm_fmu.mcaplog.background import BackgroundRecorder
    from swarm_fmu_fmus.compiled_pyx import LOG
    try:
        return BackgroundRecorder.start(LOG.path(), idle=how == IDLE)
    except OSError:
        return None


def close_log_and_plant(rec, plant, status: str, message: str):
    """Close the run's log and its plant: (the log's final path, the McapWriteError of the close
    or None). A log's own process is told to finish first (finish), so that it writes the file
    and exits while the plant closes (a paper run's log took ~5 ms to finish, its plant ~10 ms
    to close, ad hoc); close() then reads its answer and reap() its exit. In process, the log
    is closed first."""
    own = hasattr(rec, "finish")
    final = err = None
    plant_closed = False
    try:
        if own:
            rec.finish(status, message if status != "ok" else None)
            plant_closed = True        # (set first: a close that raises is not tried twice)
            plant.close()
        if rec is not None:
            try:
                final = rec.close(status, message=message) if status != "ok" else rec.close("ok")
            except McapWriteError as e:    # now, or raised again for the earlier one
                err, final = e, e.kept
    finally:
        if not plant_closed:
            plant.close()              # an instance that went fatal is left alone (fmi.Instance)
        if own:
            rec.reap()
    return final, err


def write_error_message(e: McapWriteError, also: str = "") -> str:
    """One line for a log that could not be written: which file, what, at what time, what is kept."""
    def at(t_ns):
        return f"t = {t_ns / 1e9:g} s" if t_ns is not None else "the start"
    when = "before the first step" if e.t_ns is None else f"at {at(e.t_ns)}"
    head = f"cannot write the log {e.path}: {e.doing} {e.file.name} failed {when}: {e.reason}"
    if also:
        head += f" (the run itself: {also})"
    if e.kept is None:
        tail = "nothing was kept" if e.doing != "creating" else "nothing was run or written"
    elif e.kept.name.endswith(".part"):
        tail = (f"the complete log stays in {e.kept} (the folder allows no rename or removal; the next run"
                f" into {e.path.name} recovers it as {e.path.stem}.recovered.mcap)" if e.finalized else
                f"the unfinished log {e.kept} could not be removed")
    elif e.finalized and not e.steps_kept:
        tail = f"partial log kept (no step fitted; its metadata and attachments only): {e.kept}"
    elif e.finalized:
        tail = f"partial log kept, up to {at(e.t_kept_ns)} ({e.steps_kept} logged steps): {e.kept}"
    else:
        tail = (f"partial log kept without its index (no room left; readable by a linear scan), up to"
                f" {at(e.t_kept_ns)}: {e.kept}")
    return f"{head}; {tail}"
