"""The ReactionWheels FMU through fmpy: its interface (names, causalities, units, direct
feedthrough), equality with swarm_fmu.core.wheels step by step, the limits, the outputs in
Initialization Mode, refused parameters, FMU-state rollback, and wired with SatelliteDynamics:
wheels whose limits never act leave the satellite's motion bit for bit as without them."""
import math
import random
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free)
from fmpy.validation import validate_fmu

from swarm_fmu.core import wheels
from swarm_fmu.core.wheels import Wheels

V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
H = 0.01
OUT = V3("torque_B") + V3("h_B") + V3("h_dot_B") + V3("saturation")


@pytest.fixture(scope="module")
def paths(fmu_dir):
    from swarm_fmu_fmus.build import fmu_paths
    return fmu_paths(fmu_dir)


class Slave:
    def __init__(self, path, folder, name):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log = []
        self.cb = fmi2CallbackFunctions()
        self.cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self.log.append((status, msg.decode("utf-8", "replace"))))
        self.cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.cb.stepFinished = fmi2StepFinishedTYPE()
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path), str(folder)),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.cb, loggingOn=True)

    def enter(self, params):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(params)

    def start(self, params):
        self.enter(params)
        self.fmu.exitInitializationMode()

    def set(self, values):
        for name, value in values.items():
            if isinstance(value, int) and not isinstance(value, bool):
                self.fmu.setInteger([self.vr[name]], [value])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def vec(name, v):
    return dict(zip(V3(name), v))


def test_the_interface(paths):
    path = paths["ReactionWheels"]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelName == md.coSimulation.modelIdentifier == "ReactionWheels"
    rows = [(v.name, v.causality, v.type, v.unit) for v in md.modelVariables]
    assert rows == ([("h_max", "parameter", "Real", "N.m.s"), ("tau_max", "parameter", "Real", "N.m")]
                    + [(n, "parameter", "Real", "N.m.s") for n in V3("h0_B")]
                    + [(n, "input", "Real", "N.m") for n in V3("torque_cmd_B")]
                    + [(n, "input", "Real", "rad/s") for n in V3("omega_BN_B")]
                    + [(n, "output", "Real", "N.m") for n in V3("torque_B")]
                    + [(n, "output", "Real", "N.m.s") for n in V3("h_B")]
                    + [(n, "output", "Real", "N.m") for n in V3("h_dot_B")]
                    + [(n, "output", "Real", "1") for n in V3("saturation")])
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    assert start == {"h_max": 2.0, "tau_max": 1.0, **vec("h0_B", (0.0, 0.0, 0.0))}
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (units["N.m.s"].kg, units["N.m.s"].m, units["N.m.s"].s) == (1, 2, -1)
    deps = {o.variable.name: sorted(d.name for d in (o.dependencies or [])) for o in md.outputs}
    inputs = sorted(V3("torque_cmd_B") + V3("omega_BN_B"))
    for name in V3("torque_B") + V3("h_dot_B") + V3("saturation"):
        assert deps[name] == inputs, name                                  # direct feedthrough
    for name in V3("h_B"):
        assert deps[name] == [], name                                      # the state


def test_it_steps_like_the_core(paths, tmp_path):
    """A random command and body-rate history through both limits; every output, every step, bit for bit."""
    w = Wheels(h_max=0.8, tau_max=0.3)
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.start({"h_max": w.h_max, "tau_max": w.tau_max, **vec("h0_B", (0.5, -0.2, 0.79))})
    rng = random.Random(3)
    h = (0.5, -0.2, 0.79)
    seen = set()
    for k in range(2000):
        u = tuple(rng.uniform(-0.5, 0.5) for _ in range(3))
        om = tuple(rng.uniform(-0.2, 0.2) for _ in range(3))
        s.set({**vec("torque_cmd_B", u), **vec("omega_BN_B", om)})
        h_dot, tau, sat = wheels.command(w, h, u, om)
        assert s.get(OUT) == list(tau) + list(h) + list(h_dot) + [float(x) for x in sat], k
        seen.update(sat)
        s.fmu.doStep(k * H, H)
        h = wheels.advance(w, h, h_dot, H)
    assert seen == {0, 1, 2}                       # free, torque limit and momentum limit all occurred
    s.free()


def test_free_wheels_realize_the_command_and_the_momentum_limit_ends_it(paths, tmp_path):
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.start({"h_max": 2.0, "tau_max": 1.0})
    s.set(vec("torque_cmd_B", (0.25, -3.0, 0.0)))
    assert s.get(OUT) == [0.25, -1.0, 0.0, 0, 0, 0, -0.25, 1.0, 0.0, 0.0, 1.0, 0.0]   # wheel 2 at tau_max
    for k in range(1000):
        s.fmu.doStep(k * H, H)
    torque, h, h_dot, sat = (s.get(OUT)[i:i + 3] for i in (0, 3, 6, 9))
    assert h == [-2.0, 2.0, 0.0] and torque == [0.0, 0.0, 0.0] and sat == [2.0, 2.0, 0.0] and h_dot == [0.0] * 3
    # the opposite command moves the wheel away from its limit again
    s.set(vec("torque_cmd_B", (-0.25, 0.0, 0.0)))
    assert s.get(V3("torque_B") + V3("saturation"))[:4] == [-0.25, 0.0, 0.0, 0.0]
    s.free()


def test_the_gyroscopic_coupling(paths, tmp_path):
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.start(vec("h0_B", (1.0, 0.0, 0.0)))
    s.set(vec("omega_BN_B", (0.0, 0.0, 0.1)))              # omega x h = (0, 0.1, 0)
    assert s.get(V3("torque_B") + V3("h_dot_B")) == [0.0, 0.0, 0.0, 0.0, -0.1, 0.0]
    s.free()


def test_outputs_in_initialization_mode_and_a_clamped_h0(paths, tmp_path):
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.enter({**vec("h0_B", (3.0, -1.0, 0.0)), **vec("torque_cmd_B", (0.1, 0.0, 0.0))})
    assert s.get(V3("h_B") + V3("torque_B")) == [2.0, -1.0, 0.0, 0.1, 0.0, 0.0]
    s.fmu.exitInitializationMode()
    s.free()


@pytest.mark.parametrize("name,value,needle", [("h_max", 0.0, "h_max: must be > 0"),
                                               ("tau_max", -1.0, "tau_max: must be > 0")])
def test_bad_limits_are_refused_with_their_name(paths, tmp_path, name, value, needle):
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.enter({name: value})
    try:
        s.fmu.exitInitializationMode()
    except FMICallException:
        pass
    assert any(needle in m for _, m in s.log), s.log
    with pytest.raises(FMICallException):
        s.fmu.doStep(0.0, H)
    s.fmu.freeInstance()


def test_fmu_state_rollback(paths, tmp_path):
    s = Slave(paths["ReactionWheels"], tmp_path, "rw")
    s.start({"tau_max": 0.2, **vec("h0_B", (0.3, 0.1, -0.2))})
    s.set({**vec("torque_cmd_B", (0.5, -0.1, 0.05)), **vec("omega_BN_B", (0.01, 0.02, -0.03))})
    state = s.fmu.getFMUstate()
    runs = []
    for _ in range(2):
        s.fmu.setFMUstate(state)
        for k in range(20):
            s.fmu.doStep(k * H, H)
        runs.append(s.get(OUT))
    assert runs[0] == runs[1] and runs[0][3] != 0.3
    s.fmu.freeFMUstate(state)
    s.free()


def _satellite(paths, folder, wheels_params, n=1500):
    """SatelliteDynamics driven by a PD command (computed here), through the wheels if wheels_params
    is not None (wired as the master wires it); the dynamics' outputs at every step."""
    dyn = Slave(paths["SatelliteDynamics"], folder / "dyn", "dyn")
    dyn.start({"J[1]": 10.0, "J[3]": 4.0, "J[5]": 15.0, "J[7]": 4.0, "J[9]": 20.0,
               **vec("sigma0", (0.3, -0.2, 0.1)), **vec("omega0", (0.02, -0.01, 0.03)),
               **vec("disturbance_B", (0.01, -0.02, 0.01)), "substeps": 2})
    rw = None
    if wheels_params is not None:
        rw = Slave(paths["ReactionWheels"], folder / "rw", "rw")
        rw.start(wheels_params)
    trace = []
    for k in range(n):
        x = dyn.get(V3("sigma_BN") + V3("omega_BN_B"))
        u = [-4.0 * x[i] - 12.0 * x[3 + i] for i in range(3)]
        if rw is not None:
            rw.set({**vec("torque_cmd_B", u), **vec("omega_BN_B", x[3:])})
            u = rw.get(V3("torque_B"))
        dyn.set(vec("torque_B", u))
        trace.append(x + u)
        dyn.fmu.doStep(k * H, H)
        if rw is not None:
            rw.fmu.doStep(k * H, H)
    h = rw.get(V3("h_B")) if rw is not None else None
    for sl in (dyn, rw):
        if sl is not None:
            sl.free()
    return trace, h


def test_wired_with_the_dynamics(paths, tmp_path):
    bare, _ = _satellite(paths, tmp_path / "bare", None)
    free, h_free = _satellite(paths, tmp_path / "free", {"h_max": 100.0, "tau_max": 100.0})
    assert free == bare                        # limits that never act: the same motion, bit for bit
    assert max(abs(x) for x in h_free) > 0.1   # ... while the wheels took up momentum
    tight, h_tight = _satellite(paths, tmp_path / "tight", {"h_max": 0.5, "tau_max": 0.05})
    assert max(abs(a - b) for a, b in zip(tight[-1], bare[-1])) > 1e-3
    assert max(abs(u) for row in tight for u in row[6:]) <= 0.05 + 0.5 * 0.04 + 1e-12   # tau_max + |omega x h|
    assert all(abs(x) <= 0.5 for x in h_tight)
    assert all(math.isfinite(x) for row in tight for x in row)
