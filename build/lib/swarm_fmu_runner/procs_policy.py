"""How many processes one run uses (``swarm-run --processes P|auto``), what cannot be split,
and which satellites each process gets: the choices of plant_procs, apart from its mechanics."""
from __future__ import annotations

import os
import sys
import threading

from swarm_fmu.wiring.check import FmuInterfaceError


#: the smallest swarm at which 2 processes reliably beat 1 on the ring, or None: ``--processes auto``
#: uses 2 from here. 256 since the network computes its rows ahead (network.prefetch) and s crosses
#: as one array: benchmarks/bench_processes.py on 2 cores, five invocations of 5-6 rounds, gave
#: medians of 1.20x, 1.20x, 1.19x, 1.32x, 1.38x at N = 256 (2 processes faster in 24 of 26 rounds),
#: 0.95x at 128 and 0.86x at 64 (docs/processes.md). It was None before (0.78-1.32x), 128 before
#: the FMUs computed in C
BREAK_EVEN_N: int | None = 256


class ProcessesRefused(FmuInterfaceError):
    """--processes P > 1 with what it cannot split (a usage error, exit 2)."""


def usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):       # pragma: no cover - not Linux
        return os.cpu_count() or 1


def auto_processes(scenario, engine: str = "fmu", cpus: int | None = None) -> int:
    """``--processes auto``: 2 worker processes from BREAK_EVEN_N satellites up (if it is set), on
    a machine with 2 or more cores, for the FMU engine and the built-in FMUs; otherwise 1."""
    cpus = usable_cpus() if cpus is None else cpus
    if (BREAK_EVEN_N is None or engine != "fmu" or scenario.uses_own_fmus or cpus < 2
            or scenario.sweep is not None):
        return 1
    return 2 if len(scenario.satellites) >= BREAK_EVEN_N else 1


def refusal(scenario, engine: str, processes: int) -> str | None:
    """Why ``--processes processes`` (> 1) cannot run this scenario; None if it can."""
    if processes <= 1:
        return None
    if engine != "fmu":
        return (f"--processes {processes}: the direct engine runs in one process (it has no FMU instances"
                " to split); use --engine fmu or --processes 1")
    if scenario.sweep is not None:
        return (f"--processes {processes}: a sweep's runs use one process each (spread the runs with"
                " --workers instead)")
    if scenario.uses_own_fmus:
        return (f"--processes {processes} runs the built-in FMUs only; this scenario names its own FMUs"
                " (fmus: / components:), which would be loaded once per worker process (a swarm-wide"
                " component or the reference once per worker, with its side effects), so its results"
                " could differ from one process: use --processes 1")
    if processes > len(scenario.satellites):
        return (f"--processes {processes}: more worker processes than satellites"
                f" ({len(scenario.satellites)})")
    return None


#: the master's share of the per-step work besides its satellites (the network, the sinks, the
#: messages), as a fraction of the plant's: measured with benchmarks/bench_processes.py
SERIAL_SHARE = 0.1


def default_share(processes: int) -> float:
    """The master's share of the satellites: even, less what its serial work weighs."""
    if processes <= 1:
        return 1.0
    return max(0.0, (1.0 - (processes - 1) * SERIAL_SHARE) / processes)


def split(n: int, p: int, master_share: float | None = None) -> list[tuple[int, int]]:
    """n satellites into p contiguous slices [a, b) in order: the first (the master's) holds
    round(n * master_share) (default: an even share), the others split the rest evenly (sizes
    differing by at most one); every worker's slice holds at least one."""
    if p <= 1:
        return [(0, n)]
    share = 1.0 / p if master_share is None else master_share
    m = min(max(0, round(n * share)), n - (p - 1))
    q, r = divmod(n - m, p - 1)
    out, a = [(0, m)], m
    for w in range(p - 1):
        b = a + q + (1 if w < r else 0)
        out.append((a, b))
        a = b
    return out


#: background_log's answers: the log in a process of its own on a free core, or at idle priority
CORE, IDLE = "core", "idle"


def background_log(plant=None, cpus: int | None = None, threads: int | None = None,
                   processes: int | None = None) -> str | None:
    """Whether a run's MCAP is written by a process of its own (swarm_fmu.mcaplog.background), and
    how; None: in this process. Only on Linux, and when no other thread runs here (a fork is safe
    then; a Dask worker's runs stay in process). Then, with the plant's P processes
    (``plant.processes``, or ``processes`` for a plant not made yet):

    - CORE when a core is free next to them;
    - IDLE when they take every core and P >= 2: the log's process writes the steps at idle
      priority (SCHED_IDLE), in the moments the lock-stepped processes wait for one another,
      instead of on the master's critical path (ring of 256, P = 2 on 2 cores: 0.143 against
      0.174 s per simulated second in process, medians of 5 alternated rounds;
      docs/processes.md), with its normal priority back whenever it falls behind
      (BackgroundRecorder._pace);
    - None with one process and no free core (it would wait for nothing but the run).

    ``SWARM_FMU_LOG_PROCESS`` = 0 keeps the log in process, = 1 asks for CORE where it would be None."""
    want = os.environ.get("SWARM_FMU_LOG_PROCESS", "")
    threads = threading.active_count() if threads is None else threads
    if want == "0" or not sys.platform.startswith("linux") or threads != 1:
        return None
    cpus = usable_cpus() if cpus is None else cpus
    p = processes if processes is not None else getattr(plant, "processes", 1)
    if cpus > p:
        return CORE
    if p >= 2:
        return IDLE
    return CORE if want == "1" else None
