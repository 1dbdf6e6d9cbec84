"""µs per closed-loop satellite step: dynamics + controller FMUs through fmpy vs the core in-process.

One step = read the plant, set the controller's state inputs, read s, set the coordination
inputs, read the torque (and the logged outputs), set the plant's torque, doStep both FMUs.
The baseline is the same arithmetic calling the core directly, measured in the same run.
Prints the median of several repetitions, and how many of the FMI calls per step the native
loader served without entering Python (its fast path, fmus/loader/swarm_fmu_loader.c).   Run: .venv/bin/python benchmarks/bench_satellite_step.py
"""
import ctypes
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

from fmpy import extract

from swarm_fmu.core import rigid_body, control
from swarm_fmu.core.sliding import Manifold
from swarm_fmu_fmus.build import ensure_built
from swarm_fmu_runner.fmi import Fmu, Instance
from swarm_fmu.wiring import COORD as CTL_COORD_IN, CTL_OUT, CTL_STATE_IN, DYN_OUT, V3

J0 = ((10.0, 0.0, 4.0), (0.0, 15.0, 0.0), (4.0, 0.0, 20.0))
J = tuple(tuple(1.3 * x for x in row) for row in J0)
REF = [-0.5, -0.4, 0.3, 0.1, 0.0, -0.1, 0.0, -0.002, 0.0]
COORD = [18.0, 0.01, -0.02, 0.03, 0.004]
H, N, REPEATS = 0.01, 4000, 7


def fmu_loop(dirs):
    dyn = Instance(Fmu(dirs["SatelliteDynamics"]), "dyn")
    ctl = Instance(Fmu(dirs["AttitudeController"]), "ctl")
    for inst in (dyn, ctl):
        inst.setup(0.0)
    dyn.set_parameters({**{f"J[{i + 1}]": x for i, x in enumerate(v for r in J for v in r)},
                        "sigma0[1]": 0.2, "sigma0[2]": 0.2, "sigma0[3]": -0.2,
                        "omega0[1]": 0.45, "omega0[2]": -0.43, "omega0[3]": 0.77})
    ctl.set_parameters({**{f"J0[{i + 1}]": x for i, x in enumerate(v for r in J0 for v in r)}, "d0": 0.0287})
    for inst in (dyn, ctl):
        inst.exit_initialization()
    read_x, write_state, read_s = dyn.real_reader(DYN_OUT), ctl.real_writer(CTL_STATE_IN), ctl.real_reader(V3("s"))
    write_coord, read_out, write_u = ctl.real_writer(CTL_COORD_IN), ctl.real_reader(CTL_OUT), dyn.real_writer(V3("torque_B"))
    step_d, step_c = dyn.stepper(), ctl.stepper()

    def loop(n):
        for k in range(n):
            t = k * H
            write_state(read_x() + REF)
            read_s()
            write_coord(COORD)
            o = read_out()
            write_u(o[3:6])
            step_d(t, H)
            step_c(t, H)
    return loop, (dyn, ctl)


def direct_loop():
    body = rigid_body.Body.from_inertia(J)
    p = control.ControlParams(J0, Manifold("fsm", 0.6, 0.8, 5 / 7, 1e-4), 0.0287, 1.0, 0.0)
    state = [(0.2, 0.2, -0.2), (0.45, -0.43, 0.77)]
    sd, wd, wdd = tuple(REF[0:3]), tuple(REF[3:6]), tuple(REF[6:9])

    def loop(n):
        s, w = state
        for k in range(n):
            tr = control.tracking(p, s, w, sd, wd, wdd)
            _, u = control.torque(p, tr, COORD[0], (COORD[1], COORD[2], COORD[3]), COORD[4])
            s, w, _ = rigid_body.propagate(body, s, w, u, H, 1)
    return loop


def fast_share(insts):
    """(calls served by the loader's fast path, all get/set/doStep calls) of the instances so far."""
    fast = total = 0
    for inst in insts:
        try:
            stats = inst._slave.dll.swarm_fmu_loader_stats
        except AttributeError:                    # built without the loader
            return None
        stats.argtypes, stats.restype = (ctypes.c_void_p, ctypes.POINTER(ctypes.c_ulonglong)), ctypes.c_int
        counts = (ctypes.c_ulonglong * 6)()
        stats(inst._slave.component, counts)
        fast += sum(counts[:3])
        total += sum(counts)
    return fast, total


def timed(loop):
    samples = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        loop(N)
        samples.append((time.perf_counter() - t0) / N * 1e6)
    return statistics.median(samples)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        paths = ensure_built()
        dirs = {k: extract(str(p), str(Path(tmp) / k)) for k, p in paths.items()}
        fl, insts = fmu_loop(dirs)
        dl = direct_loop()
        fl(200), dl(200)                          # warm up
        fmu_us, direct_us = timed(fl), timed(dl)
        share = fast_share(insts)
        for inst in insts:
            inst.terminate_and_free()
    print(f"satellite step, median of {REPEATS} x {N} steps")
    print(f"  direct core      {direct_us:7.1f} us/step   (baseline)")
    print(f"  FMUs via fmpy    {fmu_us:7.1f} us/step   ratio {fmu_us / direct_us:.2f}x   (target <= 60 us, <= 1.3x)")
    if share is not None:
        steps = 200 + REPEATS * N
        print(f"  FMI calls per step served by the loader's fast path: {share[0] / steps:.0f} of {share[1] / steps:.0f}")
    return {"direct_us": direct_us, "fmu_us": fmu_us}


if __name__ == "__main__":
    main()
