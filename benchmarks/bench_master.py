"""The master's own cost on top of the FMI calls: the FMU engine's loop now against the same loop
at a base commit, the direct engine, and pythonfmu's call floor measured on the raw calls.

    .venv/bin/python benchmarks/bench_master.py [--repeats 7] [--base 0e07ccb] [--t-end 10]

In one process, interleaved A/B (medians of --repeats): the master loop without sinks on
scenarios/paper.yaml, µs per step, for
  * fmu:  runner/plant_fmu.py and runner/fmi.py as in this working tree;
  * base: the same two files as of commit --base (loaded from git into a package of their
    own, on the same FMUs, the same library and the same network);
  * direct: the direct engine.
The floor (a fresh process, as bench_fmi_floor.py: a plain pythonfmu FMU puts its resources on
sys.path): an empty pythonfmu FMU, 6 reals, µs per raw call the way the engine makes it now
(one raw fmi2GetReal / fmi2SetReal into a view of one array, fmi2DoStep on pre-made
arguments), and through the list API (real_reader()() / real_writer()(values) /
stepper()(t, h)) that bench_fmi_floor.py times. FMI adds = fmu - direct, against floor x calls.
"""
import argparse
import ctypes
import importlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER = ROOT / "scenarios" / "paper.yaml"
sys.path.insert(0, str(HERE))
from _timing import per_call_us  # noqa: E402

BASE = "0e07ccb"          #: the master before issue 15 item 2 (list values, closures per op)


def load_base(rev: str, folder: Path, repo: Path = ROOT):
    """runner/{fmi,plant,plant_fmu}.py at `rev` (of the git repository `repo`) as the package
    swarm_fmu_runner_base."""
    pkg = folder / "swarm_fmu_runner_base"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for name in ("fmi", "plant", "plant_fmu"):
        src = subprocess.run(["git", "show", f"{rev}:runner/{name}.py"], cwd=repo, check=True,
                             capture_output=True, text=True).stdout
        (pkg / f"{name}.py").write_text(src)
    sys.path.insert(0, str(folder))
    return importlib.import_module("swarm_fmu_runner_base.plant_fmu")


def loop_us(make, sc):
    """µs per step of the master loop, no sinks."""
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.master import run
    plant, net = make(), make_network(sc)
    try:
        t0 = time.perf_counter()
        run(sc, plant, net, [])
        return (time.perf_counter() - t0) / sc.simulation.n_steps * 1e6
    finally:
        plant.close()


def floor(repeats=5, n=20000):
    """µs per call of the empty FMU, raw (as the engine calls) and through the list API."""
    import bench_fmi_floor
    from fmpy import extract
    from swarm_fmu_runner.fmi import Fmu, Instance
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        inst = Instance(Fmu(extract(str(bench_fmi_floor.build_empty(tmp)), str(tmp / "x"))), "empty")
        inst.setup(0.0)
        inst.exit_initialization()
        buf = (ctypes.c_double * 12)(*([0.1] * 12))
        ys = [f"y{i}" for i in range(6)]
        us = [f"u{i}" for i in range(6)]
        get = inst.real_reader(ys, (ctypes.c_double * 6).from_buffer(buf, 0))
        put = inst.real_writer(us, (ctypes.c_double * 6).from_buffer(buf, 48))
        do, tt, hh, one = inst.stepper(True), ctypes.c_double(0.0), ctypes.c_double(0.01), ctypes.c_int(1)
        read, write, step, vals = inst.real_reader(ys), inst.real_writer(us), inst.stepper(), [0.1] * 6
        cases = {"get": get, "set": put, "doStep": lambda: do(tt, hh, one),
                 "get_list": read, "set_list": lambda: write(vals), "doStep_list": lambda: step(0.0, 0.01)}
        res = {name: per_call_us(fn, repeats, n) for name, fn in cases.items()}
        # the lambda around the raw doStep is not the engine's: take a bare call's cost off
        lam = lambda: None  # noqa: E731
        t0 = time.perf_counter()
        for _ in range(n):
            lam()
        res["doStep"] -= (time.perf_counter() - t0) / n * 1e6
        inst.terminate_and_free()
    return res


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--base", default=BASE, help="commit of the base runner/plant_fmu.py, fmi.py")
    ap.add_argument("--repo", type=Path, default=ROOT, help="the git repository holding --base")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--floor-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.floor_only:
        print(json.dumps(floor(args.repeats)))
        return 0
    import bench_fmi_floor
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.assemble import make_plant
    out = subprocess.run([sys.executable, __file__, "--floor-only", "--repeats", str(args.repeats)],
                         check=True, capture_output=True, text=True).stdout
    fl = json.loads(out.strip().splitlines()[-1])
    counts, n_sats = bench_fmi_floor.calls_per_step()
    sc = load_scenario(PAPER, [f"simulation.t_end={args.t_end}"])
    paths = ensure_built()
    with tempfile.TemporaryDirectory() as tmp:
        base = load_base(args.base, Path(tmp), args.repo)
        makers = {"fmu": lambda: make_plant(sc, "fmu"), "base": lambda: base.FmuPlant(sc, paths),
                  "direct": lambda: make_plant(sc, "direct")}
        for make in makers.values():                          # warm-up
            loop_us(make, load_scenario(PAPER, ["simulation.t_end=0.5"]))
        got = {k: [] for k in makers}
        for _ in range(args.repeats):                         # interleaved
            for k, make in makers.items():
                got[k].append(loop_us(make, sc))
    med = {k: statistics.median(v) for k, v in got.items()}
    calls = sum(counts.values())
    raw_floor = sum(counts[k] * fl[k] for k in counts)
    list_floor = sum(counts[k] * fl[k + "_list"] for k in counts)
    print(f"pythonfmu floor (empty FMU, 6 reals), raw calls as the engine makes them: get {fl['get']:.2f}, "
          f"set {fl['set']:.2f}, doStep {fl['doStep']:.2f} µs; through the list API (bench_fmi_floor.py): "
          f"get {fl['get_list']:.2f}, set {fl['set_list']:.2f}, doStep {fl['doStep_list']:.2f} µs")
    print(f"FMU engine, paper.yaml: {calls} FMI calls per step ({counts}), {n_sats} satellites; "
          f"master loop without sinks, {sc.simulation.n_steps} steps, medians of {args.repeats}, interleaved:")
    for k in makers:
        print(f"  {k:6s} {med[k]:6.1f} µs/step  (runs {', '.join(f'{x:.0f}' for x in got[k])})")
    print(f"  fmu / base = {med['fmu'] / med['base']:.3f}")
    for name, m in (("fmu", med["fmu"]), ("base", med["base"])):
        extra = m - med["direct"]
        print(f"  {name}: FMI adds {extra:.0f} µs = {extra / calls:.2f} µs per call; "
              f"{extra / raw_floor:.2f}x the raw floor x calls ({raw_floor:.0f} µs), "
              f"{extra / list_floor:.2f}x the list-API floor x calls ({list_floor:.0f} µs); target <= 1.10x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
