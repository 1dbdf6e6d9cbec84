"""What a run needs built before it starts, built on its first run (and said in its summary):
the FMUs with the compiled core (FMU engine) or the compiled core alone (direct engine), and
the MCAP log's compiled step encoder for both. Kept in the build cache, so later runs skip it."""
from __future__ import annotations

import time


def build_first(engine: str, fmu_dir=None) -> tuple[float, str]:
    """Build what ``engine`` needs and is not built yet (the FMUs, with the compiled core, for
    "fmu"; the compiled core for "direct"; the log's compiled encoder for both): the seconds
    that took and what was built ("" and 0.0 if all was built)."""
    from concurrent.futures import ThreadPoolExecutor
    from swarm_fmu_fmus import compiled_core, compiled_log
    from swarm_fmu_fmus.build import ensure_built, is_current
    t0, built = time.perf_counter(), []
    # the log's encoder compiles in a subprocess of its own while the FMUs (or the core) build in
    # theirs: the two compilers share the cores; the thread has ended when this returns
    with ThreadPoolExecutor(1) as pool:
        log = None if compiled_log.is_built() else pool.submit(compiled_log.build)
        if engine == "fmu":
            if not is_current(fmu_dir):
                ensure_built(fmu_dir)
                built += ["the FMUs", "the compiled core"]
        elif not compiled_core.is_built():
            compiled_core.build()
            built.append("the compiled core")
        if log is not None:
            log.result()
            built.append("the log's encoder")
    what = " and ".join(filter(None, (", ".join(built[:-1]), built[-1]))) if built else ""
    return (time.perf_counter() - t0 if built else 0.0), what
