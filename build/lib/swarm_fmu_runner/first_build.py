"""What a run needs built before it starts, built on its first run (and said in its summary):
the FMUs with the compiled core (FMU engine) or the compiled core alone (direct engine), and
for both the MCAP log's compiled step encoder and the network's compiled rows. Kept in the
build cache, so later runs skip it."""
from __future__ import annotations

import time


def build_first(engine: str, fmu_dir=None) -> tuple[float, str]:
    """Build what ``engine`` needs and is not built yet (the FMUs, with the compiled core, for
    "fmu"; the compiled core for "direct"; the log's encoder and the network's rows for both):
    the seconds that took and what was built ("" and 0.0 if all was built)."""
    from concurrent.futures import ThreadPoolExecutor
    from swarm_fmu_fmus import compiled_core, compiled_pyx
    from swarm_fmu_fmus.build import ensure_built, is_current
    t0, built = time.perf_counter(), []
    # the log's encoder and the network's rows compile in subprocesses of their own while the FMUs
    # (or the core) build in theirs: the compilers share the cores; the thread has ended when
    # this returns
    todo = [ext for ext in compiled_pyx.ALL if not ext.is_built()]
    with ThreadPoolExecutor(1) as pool:
        compiling = pool.submit(lambda: [ext.build() for ext in todo]) if todo else None
        if engine == "fmu":
            if not is_current(fmu_dir):
                ensure_built(fmu_dir)
                built += ["the FMUs", "the compiled core"]
        elif not compiled_core.is_built():
            compiled_core.build()
            built.append("the compiled core")
        if compiling is not None:
            compiling.result()
            built += [ext.what for ext in todo]
    what = " and ".join(filter(None, (", ".join(built[:-1]), built[-1]))) if built else ""
    return (time.perf_counter() - t0 if built else 0.0), what
