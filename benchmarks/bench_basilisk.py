"""Basilisk side by side (issue 15): the peer a GNC engineer would pick, on this machine, in the
same invocation as swarm-run.

Four Basilisk spacecraft hubs with the paper's inertias (J0 + dJ), initial attitudes and rates
and constant disturbances (scenarios/paper.yaml), 100 s at h = 0.01 s, every spacecraft's state
recorded every step, each case a whole process (Python start, `import Basilisk`, set-up, run):
  * cpp:    the all-C++ loop per spacecraft, inertial3D -> attTrackingError -> mrpFeedback ->
            extForceTorque (simpleNav feeding the attitude);
  * python: a controller in Python (mrpFeedback's PD law, u = -K sigma_BR - P omega_BR, with
            the |u_k| <= 1 N m limit) reading every hub's state and setting its torque every
            step, ExecuteSimulation 0.01 s at a time (what our controller would be in Basilisk);
against `swarm-run scenarios/paper.yaml` (FMU engine, MCAP written) and `--engine direct`.
Needs bsk 2.12.1 (`pip install --no-deps bsk==2.12.1 colorama==0.4.6`, as `make test` and `make bench` do; README "Dependencies").

Run: .venv/bin/python benchmarks/bench_basilisk.py [--repeats 3]
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import wall

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "scenarios" / "paper.yaml"
H, T_END = 0.01, 100.0
K_GAIN, P_GAIN = 3.5, 30.0          # mrpFeedback's gains (Basilisk's own scenarios' values)


def _paper():
    from swarm_fmu.scenario.loader import load_scenario
    return load_scenario(PAPER).satellites


def build(python_controller: bool):
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import attTrackingError, inertial3D, mrpFeedback
    from Basilisk.simulation import extForceTorque, simpleNav, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("p").addTask(sim.CreateNewTask("t", macros.sec2nano(H)))
    keep, hubs = [], []
    for i, sat in enumerate(_paper()):
        sc = spacecraft.Spacecraft()
        sc.ModelTag = sat.name
        sc.hub.mHub = 1.0
        sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
        sc.hub.IHubPntBc_B = [list(map(float, r)) for r in sat.J]
        sc.hub.sigma_BNInit = [[float(x)] for x in sat.sigma0]
        sc.hub.omega_BN_BInit = [[float(x)] for x in sat.omega0]
        ext = extForceTorque.ExtForceTorque()
        dist = [float(x) for x in sat.disturbance]
        sc.addDynamicEffector(ext)
        models = [sc, ext]
        if python_controller:
            ext.extTorquePntB_B = [[x] for x in dist]
        else:
            ext.extTorquePntB_B = [[x] for x in dist]          # the disturbance, plus the command
            nav = simpleNav.SimpleNav()
            nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
            ref = inertial3D.inertial3D()
            ref.sigma_R0N = [0.0, 0.0, 0.0]
            err = attTrackingError.attTrackingError()
            err.attNavInMsg.subscribeTo(nav.attOutMsg)
            err.attRefInMsg.subscribeTo(ref.attRefOutMsg)
            cfg = messaging.VehicleConfigMsgPayload()
            cfg.ISCPntB_B = [float(x) for r in sat.J0 for x in r]
            cfg_msg = messaging.VehicleConfigMsg().write(cfg)
            ctl = mrpFeedback.mrpFeedback()
            ctl.guidInMsg.subscribeTo(err.attGuidOutMsg)
            ctl.vehConfigInMsg.subscribeTo(cfg_msg)
            ctl.K, ctl.Ki, ctl.P = K_GAIN, -1.0, P_GAIN
            ext.cmdTorqueInMsg.subscribeTo(ctl.cmdTorqueOutMsg)
            models += [nav, ref, err, ctl]
            keep += [cfg_msg, cfg]
            models.append(ctl.cmdTorqueOutMsg.recorder())
        models.append(sc.scStateOutMsg.recorder())
        for m in models:
            sim.AddModelToTask("t", m)
        keep += models
        hubs.append((sc, ext, dist))
    sim.InitializeSimulation()
    return sim, hubs, keep


def run_case(case: str) -> float:
    """One case in this process; returns the seconds spent simulating."""
    from Basilisk.utilities import macros
    sim, hubs, keep = build(case == "python")
    n = round(T_END / H)
    t0 = time.perf_counter()
    if case == "cpp":
        sim.ConfigureStopTime(macros.sec2nano(T_END))
        sim.ExecuteSimulation()
    else:
        readers = [sc.scStateOutMsg.read for sc, _, _ in hubs]
        for k in range(1, n + 1):
            for read, (sc, ext, d) in zip(readers, hubs):
                st = read()
                s, w = st.sigma_BN, st.omega_BN_B
                ext.extTorquePntB_B = [[d[j] + max(-1.0, min(1.0, -K_GAIN * s[j] - P_GAIN * w[j]))]
                                       for j in range(3)]
            sim.ConfigureStopTime(macros.sec2nano(k * H))
            sim.ExecuteSimulation()
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--case", choices=["cpp", "python"], help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(f"{run_case(args.case):.3f}")
        return 0
    try:
        import Basilisk  # noqa: F401
    except ImportError:
        print("SKIP: bsk (Basilisk) is not installed: pip install --no-deps bsk==2.12.1 colorama==0.4.6, as make test and make bench do")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        run = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(PAPER), "-q"]
        cmds = {"swarm-run (FMU engine)": run + ["-o", str(Path(tmp) / "f.mcap")],
                "swarm-run --engine direct": run + ["--engine", "direct", "-o", str(Path(tmp) / "d.mcap")],
                "Basilisk, all-C++ loop": [sys.executable, __file__, "--case", "cpp"],
                "Basilisk, Python controller": [sys.executable, __file__, "--case", "python"]}
        for c in cmds.values():
            wall(c)                                         # warm-up (FMU build check, caches)
        load0 = os.getloadavg()[0]
        got = {k: [] for k in cmds}
        for _ in range(args.repeats):                       # interleaved
            for k, c in cmds.items():
                got[k].append(wall(c))
        load1 = os.getloadavg()[0]
    med = {k: statistics.median(v) for k, v in got.items()}
    bimport = float(subprocess.run([sys.executable, "-c", "import time; t=time.perf_counter(); "
                                    "import Basilisk.simulation.spacecraft, Basilisk.fswAlgorithms.mrpFeedback; "
                                    "print(time.perf_counter()-t)"], capture_output=True, text=True).stdout)
    print(f"4 spacecraft, paper inertias, 100 s at h = 0.01 s, whole process, median of {args.repeats} "
          f"(interleaved; load average {load0:.1f} -> {load1:.1f} on {os.cpu_count()} cores); "
          f"import Basilisk {bimport:.2f} s")
    for k, v in med.items():
        print(f"  {k:30s} {v:6.2f} s")
    fmu, direct = med["swarm-run (FMU engine)"], med["swarm-run --engine direct"]
    cpp, py = med["Basilisk, all-C++ loop"], med["Basilisk, Python controller"]
    print(f"  swarm-run (FMU) / Basilisk Python controller  {fmu / py:5.2f}x  (target < 1: "
          f"{'PASS' if fmu < py else 'FAIL'})")
    print(f"  swarm-run --engine direct / Basilisk all-C++  {direct / cpp:5.2f}x  (target < 1: "
          f"{'PASS' if direct < cpp else 'FAIL'})")
    print(f"  swarm-run (FMU) / Basilisk all-C++            {fmu / cpp:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
