"""pythonfmu's per-call floor, and the FMI calls the FMU engine makes per satellite-step.

The floor: an empty pythonfmu FMU (plain `pythonfmu build` of a slave with 6 real inputs and
6 real outputs whose doStep does nothing), driven through the same runner/fmi.py readers,
writers and stepper as the FMU engine: µs per fmi2GetReal (6 values), fmi2SetReal (6 values)
and fmi2DoStep. Ours: the same calls on our FMUs, served by the native loader's fast path
(fmus/loader/swarm_fmu_loader.c) and, for comparison, the same calls on the same FMU where the
loader forwards them to pythonfmu (getReal after fmi2Terminate, setReal in Initialization Mode).
The engine: every get/set/doStep of FmuPlant on scenarios/paper.yaml counted for one step, and
its per-step cost over the direct engine's, in µs per call.

Run: .venv/bin/python benchmarks/bench_fmi_floor.py [--repeats 5]
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import per_call_us

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper.yaml"

EMPTY = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class EmptySlave(Fmi2Slave):
    """Six real inputs, six real outputs, a doStep that does nothing."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for i in range(6):
            setattr(self, f"u{i}", 0.0)
            setattr(self, f"y{i}", 0.0)
            self.register_variable(Real(f"u{i}", causality=Fmi2Causality.input))
            self.register_variable(Real(f"y{i}", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
'''


def build_empty(out: Path) -> Path:
    script = out / "EmptySlave.py"
    script.write_text(EMPTY)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(out)],
                   check=True, cwd=out, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return next(out.glob("*.fmu"))


def floor(repeats=5, n=20000):
    """µs per call of the empty FMU: {"get": .., "set": .., "doStep": .., "mean": ..}."""
    from fmpy import extract
    from swarm_fmu_runner.fmi import Fmu, Instance
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        fmu = Fmu(extract(str(build_empty(tmp)), str(tmp / "x")))
        inst = Instance(fmu, "empty")
        inst.setup(0.0)
        inst.exit_initialization()
        read = inst.real_reader([f"y{i}" for i in range(6)])
        write = inst.real_writer([f"u{i}" for i in range(6)])
        step = inst.stepper()
        vals = [0.1] * 6
        res = {name: per_call_us(fn, repeats, n) for name, fn in
               (("get", read), ("set", lambda: write(vals)), ("doStep", lambda: step(0.0, 0.01)))}
        inst.terminate_and_free()
    return res


def ours(repeats=5, n=20000):
    """µs per call on our FMUs: getReal of 6 reference outputs, setReal of 6 controller inputs and
    the controller's doStep (fresh outputs), through the fast path and through pythonfmu."""
    from fmpy import extract
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.fmi import Fmu, Instance
    paths = ensure_built()
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {k: Fmu(extract(str(paths[k]), str(Path(tmp) / k))) for k in ("AttitudeReference", "AttitudeController")}
        ref = Instance(fmus["AttitudeReference"], "ref")
        ref.setup(0.0)
        ref.exit_initialization()
        read = ref.real_reader([f"{v}[{k}]" for v in ("sigma_RN", "omega_RN_R") for k in (1, 2, 3)])
        res["get"] = per_call_us(read, repeats, n)
        ref._slave.terminate()                      # Terminated: the loader forwards every get
        res["get_pythonfmu"] = per_call_us(read, repeats, n)
        ref._slave.freeInstance()
        ctl = Instance(fmus["AttitudeController"], "ctl")
        ctl.setup(0.0)
        names = ["coord_K", "coord_S[1]", "coord_S[2]", "coord_S[3]", "coord_Phi", "sigma_BN[1]"]
        write, vals = ctl.real_writer(names), [18.0, 0.01, -0.02, 0.03, 0.004, 0.1]
        res["set_pythonfmu"] = per_call_us(lambda: write(vals), repeats, n)     # Initialization Mode
        ctl.exit_initialization()
        res["set"] = per_call_us(lambda: write(vals), repeats, n)
        ctl.real_reader(["torque_B[1]"])()          # fresh outputs: doStep has nothing to do
        step = ctl.stepper()
        res["doStep"] = per_call_us(lambda: step(0.0, 0.01), repeats, n)
        ctl.terminate_and_free()
    return res


def calls_per_step(scenario_path=PAPER):
    """(calls per step by kind, satellites) of the FMU engine on one step of the scenario."""
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner import fmi
    sc = load_scenario(scenario_path, ["simulation.t_end=0.02"])
    counts = {"get": 0, "set": 0, "doStep": 0}
    orig = (fmi.Instance.real_reader, fmi.Instance.real_writer, fmi.Instance.stepper)

    def counted(kind, make):
        def wrapper(self, *a):
            fn = make(self, *a)

            def call(*b):
                counts[kind] += 1
                return fn(*b)
            return call
        return wrapper
    fmi.Instance.real_reader = counted("get", orig[0])
    fmi.Instance.real_writer = counted("set", orig[1])
    fmi.Instance.stepper = counted("doStep", orig[2])
    try:
        plant = make_plant(sc, "fmu")
    finally:
        fmi.Instance.real_reader, fmi.Instance.real_writer, fmi.Instance.stepper = orig
    net = make_network(sc)
    s = plant.sliding(0.0)
    net.push(0, s)
    plant.actuate(net.coordination_rows(0))
    plant.advance(0.0, sc.simulation.h)
    plant.close()
    return counts, len(sc.satellites)


def loop_per_step(engine, repeats, t_end=10.0):
    """Median µs per step of the master loop, no sinks, on the paper scenario."""
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import make_network   # the rows compiled, as swarm-run
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    sc = load_scenario(PAPER, [f"simulation.t_end={t_end}"])
    samples = []
    for _ in range(repeats):
        plant, net = make_plant(sc, engine), make_network(sc)
        t0 = time.perf_counter()
        run(sc, plant, net, [])
        samples.append((time.perf_counter() - t0) / sc.simulation.n_steps * 1e6)
        plant.close()
    return statistics.median(samples)


def floor_subprocess(repeats):
    """floor() in a fresh process: a plain pythonfmu FMU puts its resources on this process's
    sys.path (it runs in the same interpreter), which must not leak into the project's build."""
    import json
    out = subprocess.run([sys.executable, __file__, "--floor-only", "--repeats", str(repeats)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def measure(repeats=5):
    """The floor and both engines' loops in every round (floor, FMU, direct; interleaved), so that
    each round's FMI cost is compared with the floor measured beside it: on a machine whose speed
    drifts over minutes, a floor measured apart from the loops moved the ratio by half."""
    own = ours(repeats)
    counts, n_sats = calls_per_step()
    calls = sum(counts.values())
    rounds = []
    for _ in range(repeats):
        fl = floor_subprocess(1)
        fmu, direct = loop_per_step("fmu", 1), loop_per_step("direct", 1)
        rounds.append((fl, fmu, direct, (fmu - direct) / sum(counts[k] * fl[k] for k in counts)))
    fl = {k: statistics.median(r[0][k] for r in rounds) for k in rounds[0][0]}
    fmu, direct = statistics.median(r[1] for r in rounds), statistics.median(r[2] for r in rounds)
    floor_step = sum(counts[k] * fl[k] for k in counts)
    return {"floor": fl, "ours": own, "counts": counts, "n_sats": n_sats, "calls": calls, "fmu_us": fmu,
            "direct_us": direct, "floor_step_us": floor_step, "per_call_us": (fmu - direct) / calls,
            "ratio": statistics.median(r[3] for r in rounds)}


def report(m):
    fl, c, n = m["floor"], m["counts"], m["n_sats"]
    print(f"pythonfmu floor (empty FMU, 6 reals): get {fl['get']:.2f} µs, set {fl['set']:.2f} µs, "
          f"doStep {fl['doStep']:.2f} µs")
    o = m["ours"]
    print(f"our FMUs, loader fast path: get {o['get']:.2f} µs (through pythonfmu {o['get_pythonfmu']:.2f}), "
          f"set {o['set']:.2f} µs (through pythonfmu {o['set_pythonfmu']:.2f}), controller doStep "
          f"{o['doStep']:.2f} µs")
    print(f"FMU engine, paper.yaml: {m['calls']} FMI calls per step = {m['calls'] / n:.2f} per satellite-step "
          f"(get {c['get']}, set {c['set']}, doStep {c['doStep']})")
    print(f"  master loop (no sinks): FMU {m['fmu_us']:.0f} µs/step, direct {m['direct_us']:.0f} µs/step; "
          f"FMI adds {m['fmu_us'] - m['direct_us']:.0f} µs = {m['per_call_us']:.2f} µs per call; "
          f"floor x calls = {m['floor_step_us']:.0f} µs "
          f"(median of the rounds: {m['ratio']:.2f}x the floor measured beside them; target <= 1.10x)")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--floor-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.floor_only:
        import json
        print(json.dumps(floor(args.repeats)))
        return 0
    report(measure(args.repeats))
    return 0


if __name__ == "__main__":
    sys.exit(main())
