"""Memory per instantiate/free cycle of each FMU, in one process (fmpy's FMU2Slave).

    python benchmarks/bench_fmu_cycles.py [--cycles 1000] [--fmu-dir DIR]

Each cycle, as fmpy.simulate_fmu does it: load the binary (FMU2Slave), instantiate, setupExperiment, enter/exit initialization, 10 doSteps, getReal,
terminate, freeInstance. The resident set size is read after a warm-up of 50 cycles and after
the measured cycles; the difference over the cycles is the leak per cycle. Target: a few kB
(TARGET_KB); a plain pythonfmu FMU leaks 10-40 kB (its binary appends to sys.path every time).
"""
import argparse
import gc
import os
import shutil
import sys
import tempfile
import time

TARGET_KB = 4.0
WARMUP = 50


def rss_kb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024


def cycles(path, n):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(path)
    unzipped = extract(path, tempfile.mkdtemp(prefix="swarm_fmu_cycles_"))
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]

    def one():
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="cycle")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(10):
            fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        fmu.getReal(outs)
        fmu.terminate()
        fmu.freeInstance()            # fmpy: fmi2FreeInstance, then dlclose

    for _ in range(WARMUP):
        one()
    gc.collect()
    before, t0 = rss_kb(), time.perf_counter()
    for _ in range(n):
        one()
    gc.collect()
    after, dt = rss_kb(), time.perf_counter() - t0
    shutil.rmtree(unzipped, ignore_errors=True)
    return (after - before) / n, dt / n * 1e3


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--fmu-dir", default=None, help="a folder of built FMUs, used as is (default: the build cache, built if needed)")
    args = ap.parse_args(argv)
    from swarm_fmu_fmus.build import ensure_built, fmu_paths
    paths = fmu_paths(args.fmu_dir) if args.fmu_dir else ensure_built()
    worst = 0.0
    print(f"instantiate/free cycles: {args.cycles} per FMU after {WARMUP} warm-up, target <= {TARGET_KB} kB/cycle")
    for name, path in paths.items():
        kb, ms = cycles(str(path), args.cycles)
        worst = max(worst, kb)
        print(f"  {name:20s} {kb:7.2f} kB/cycle   {ms:6.2f} ms/cycle   {'PASS' if kb <= TARGET_KB else 'FAIL'}")
    print(f"worst {worst:.2f} kB/cycle (target {TARGET_KB} kB): {'PASS' if worst <= TARGET_KB else 'FAIL'}")
    return 0 if worst <= TARGET_KB else 1


if __name__ == "__main__":
    sys.exit(main())
