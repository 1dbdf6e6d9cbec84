"""The command-line tools' exit codes and where a run's output goes: one place for each rule."""
from __future__ import annotations

from pathlib import Path

OK, FAILED, USAGE = 0, 1, 2          #: success; failure during a run; bad scenario or usage
INTERRUPTED = {2: 130, 15: 143}      #: SIGINT, SIGTERM


def of_interrupt(exc: BaseException) -> int:
    """The exit code of a run stopped by ``exc`` (signals.Interrupted, or KeyboardInterrupt: 130)."""
    return getattr(exc, "exit_code", INTERRUPTED[2])


def run_output(scenario, override=None) -> Path:
    """The MCAP of one run: -o, else the scenario's output.path, else out/<name>.mcap."""
    if override:
        return Path(override)
    if scenario.output.path:
        return Path(scenario.output.path)
    return Path("out") / f"{scenario.name}.mcap"


def sweep_output(scenario, override=None) -> Path:
    """The folder of a sweep: -o, else sweep.output, else out/<name>/."""
    return Path(override or scenario.sweep.output or Path("out") / scenario.name)


def input_files(scenario, own_fmus_only: bool = False) -> list[tuple[str, str]]:
    """(file, what it is) for every file a run of ``scenario`` reads: the scenario file and its
    ``extends`` chain (as the loader read them), and the FMU files it names (fmus: / components:)."""
    files = [] if own_fmus_only else list(getattr(scenario, "input_files", ()) or ())
    if not own_fmus_only and not files and scenario.source_path:
        files.append(scenario.source_path)
    out = [(f, "the scenario file" if k == 0 else "a file the scenario extends") for k, f in enumerate(files)]
    entries = list(scenario.fmus.values()) + [e for s in scenario.satellites for e in s.fmus.values()]
    entries += [getattr(c, "entry", None) for c in scenario.components]
    out += [(e.fmu, "an FMU the scenario uses") for e in entries
            if e is not None and not getattr(e, "builtin", True) and e.fmu]
    return out


def _same(a: Path, b: str) -> bool:
    import os
    try:
        if os.path.realpath(a) == os.path.realpath(b):
            return True
        return a.exists() and os.path.samefile(a, b)     # a hard link to it
    except OSError:
        return False


def check_output(out, inputs=(), what: str = "the log", shown=None) -> str | None:
    """Why a run cannot write its log to ``out`` (None if it can), checked before the run:
    not one of ``inputs`` ((file, what it is), e.g. input_files()) (nor are its .failed / .interrupted names), not a folder or other
    non-regular file, and a file of its name can be created where it goes (tried and removed:
    /proc, a read-only or immutable folder, a name too long). Creates nothing that stays."""
    from swarm_fmu.mcaplog.recovery import probe_path
    out = Path(out)
    where_to = shown if shown is not None else out
    for target in (out, out.with_name(f"{out.stem}.failed.mcap"), out.with_name(f"{out.stem}.interrupted.mcap")):
        for f, role in inputs:
            if _same(target, f):
                tail = "" if target == out else f" (a failed or interrupted run writes {target.name})"
                return f"cannot write {what} to {where_to}: {f} is {role}, which a run would replace{tail}"
    try:
        probe_path(out)
    except OSError as e:
        where = f" ({e.filename})" if e.filename and str(e.filename) not in (str(out), str(e.strerror)) \
            and str(e.filename) not in str(e.strerror) else ""
        return f"cannot write {what} to {where_to}: {e.strerror or e}{where}"
    return None


def check_sweep_output(scenario, override=None) -> str | None:
    """For a sweep: its folder (local, not a URL) is not a file (an input file included) and
    can hold files; None if fine. The sweep resolves and creates it itself (runner/sweep)."""
    raw = override or scenario.sweep.output
    if raw is not None and "://" in str(raw):
        return None
    folder = sweep_output(scenario, override)
    if folder.exists() and not folder.is_dir():
        for f, role in input_files(scenario):
            if _same(folder, f):
                return f"cannot write the sweep to {folder}: it is {role}, not a folder"
        return f"cannot write the sweep to {folder}: it is a file, not a folder"
    return check_output(folder / "summary.csv", input_files(scenario), what="the sweep", shown=folder)
