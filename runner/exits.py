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
