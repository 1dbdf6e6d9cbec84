"""The native (C) dynamics FMU (tests/runner/data/native_dynamics/), compiled from its sources in
this test: it validates, it declares the variables of SatelliteDynamics, it steps bit for bit like
SatelliteDynamics.fmu under fmpy, and it refuses every misuse with fmi2Error and a message instead
of crashing (under a misbehaving host in a subprocess, so a crash fails the test)."""
import importlib.util
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free)
from fmpy.validation import validate_fmu

DATA = Path(__file__).resolve().parent / "data" / "native_dynamics"
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
H, T_END = 0.01, 20.0
V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
J_PAPER = ((13.0, 0.0, 5.2), (0.0, 19.5, 0.0), (5.2, 0.0, 26.0))     # 1.3 x the paper's J0


def _builder():
    spec = importlib.util.spec_from_file_location("build_native", DATA / "build_native.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def native_fmu(tmp_path_factory):
    mod = _builder()
    if mod.compiler() is None or mod.fmi_headers() is None:
        pytest.skip("no C compiler or no FMI 2.0 headers: the native FMU cannot be built here")
    return mod.build_native_fmu(tmp_path_factory.mktemp("native"))


@pytest.fixture(scope="module")
def python_fmu(fmu_dir):
    return Path(fmu_dir) / "SatelliteDynamics.fmu"


class Slave:
    """One FMU instance through fmpy's FMU2Slave, by variable name, its log kept."""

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

    def start(self, params):
        f = self.fmu
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        for name, value in params.items():
            if isinstance(value, int):
                f.setInteger([self.vr[name]], [value])
            else:
                f.setReal([self.vr[name]], [float(value)])
        f.exitInitializationMode()

    def reals(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def flat(name, m):
    return {f"{name}[{i + 1}]": x for i, x in enumerate(v for row in m for v in row)}


def vec(name, v):
    return dict(zip(V3(name), v))


def torque_sequence(n):
    """An open-loop torque history, the same for both FMUs (N m)."""
    return [(0.8 * math.sin(0.7 * k * H), 0.6 * math.cos(0.45 * k * H) - 0.2, -0.5 * math.sin(1.3 * k * H + 0.2))
            for k in range(n)]


def run(path, folder, params, n=round(T_END / H)):
    """Step one FMU n times with the torque sequence: per step sigma, omega, torque_applied (before
    the step, after the torque is set), and the state after the last step; shadow_switches."""
    s = Slave(path, folder, "dyn")
    s.start(params)
    out_names = V3("sigma_BN") + V3("omega_BN_B") + V3("torque_applied_B")
    u_vr = [s.vr[v] for v in V3("torque_B")]
    trace = []
    for k, u in enumerate(torque_sequence(n)):
        s.fmu.setReal(u_vr, list(u))
        trace.append(s.reals(out_names))
        s.fmu.doStep(k * H, H)
    trace.append(s.reals(out_names[:6]))
    switches = s.fmu.getInteger([s.vr["shadow_switches"]])[0]
    s.free()
    return trace, switches


CASES = {
    "tumbling": {**flat("J", J_PAPER), **vec("sigma0", (0.9, -0.6, 0.5)), **vec("omega0", (0.5, -0.3, 0.4)),
                 **vec("disturbance_B", (0.12, -0.16, 0.12))},
    "substeps": {**flat("J", J_PAPER), **vec("sigma0", (0.3, -0.4, 0.2)), **vec("omega0", (-0.2, 0.6, 0.1)),
                 **vec("disturbance_B", (0.0, 0.05, -0.02)), "substeps": 7},
    "actuator fault": {**flat("J", ((10.0, 0.5, 0.2), (0.5, 12.0, -0.3), (0.2, -0.3, 15.0))),
                       **vec("sigma0", (0.1, 0.2, -0.3)), **vec("omega0", (0.01, -0.02, 0.03)),
                       "actuator_fail_time": 7.5, **vec("actuator_stuck_B", (0.3, 0.0, -0.2)),
                       **vec("torque_bias_B", (0.05, 0.0, 0.01)), "substeps": 2},
}


def test_it_builds_validates_and_is_deterministic(native_fmu, tmp_path):
    assert validate_fmu(str(native_fmu)) == []
    p = subprocess.run([sys.executable, "-m", "fmpy.cli", "validate", str(native_fmu)], capture_output=True, text=True)
    assert p.returncode == 0 and "No problems found" in p.stdout, p.stdout + p.stderr
    md = read_model_description(str(native_fmu))
    assert md.coSimulation.modelIdentifier == md.modelName == "NativeSatelliteDynamics"
    assert not md.coSimulation.canGetAndSetFMUstate and not md.coSimulation.needsExecutionTool
    again = _builder().build_native_fmu(tmp_path)
    assert read_model_description(str(again)).guid == md.guid        # the GUID is the sources' hash


def test_it_declares_the_variables_of_satellite_dynamics(native_fmu, python_fmu):
    ours, theirs = read_model_description(str(native_fmu)), read_model_description(str(python_fmu))
    key = lambda v: (v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit,
                     v.displayUnit, v.start, v.min, v.max, v.description)
    assert [key(v) for v in ours.modelVariables] == [key(v) for v in theirs.modelVariables]
    units = lambda md: {u.name: (u.baseUnit.kg, u.baseUnit.m, u.baseUnit.s, u.baseUnit.rad) for u in md.unitDefinitions}
    assert units(ours) == units(theirs)
    deps = lambda md: [(o.variable.name, [d.name for d in (o.dependencies or [])]) for o in md.outputs]
    assert deps(ours) == deps(theirs)
    assert ("torque_applied_B[1]", V3("torque_B")) in deps(ours)


@pytest.mark.parametrize("case", sorted(CASES))
def test_it_steps_like_satellite_dynamics_bit_for_bit(case, native_fmu, python_fmu, tmp_path):
    params = CASES[case]
    native, n_sw = run(native_fmu, tmp_path / "c", params)
    python, p_sw = run(python_fmu, tmp_path / "py", params)
    assert len(native) == len(python) == round(T_END / H) + 1
    worst = max(abs(a - b) for ra, rb in zip(native, python) for a, b in zip(ra, rb))
    assert worst <= 1e-9, f"{case}: max |native - python| = {worst:g}"
    assert native == python, f"{case}: agrees to {worst:g} but not bit for bit"
    assert n_sw == p_sw
    if case == "tumbling":
        assert n_sw >= 2                                   # the shadow-set switch is exercised
        assert native[0][:3] != list(params[v] for v in V3("sigma0"))     # sigma0 taken in its short set
    if case == "actuator fault":                            # stuck from the step at t = 7.5 s on
        k = round(7.5 / H)
        assert native[k][6:9] == [0.3, 0.0, -0.2] and native[k - 1][6:9] != [0.3, 0.0, -0.2]
    assert all(math.isfinite(x) for row in native for x in row)


def test_reset_starts_again_from_the_start_values(native_fmu, tmp_path):
    s = Slave(native_fmu, tmp_path, "again")
    first = []
    for _ in range(2):
        s.start(CASES["tumbling"])
        for k in range(50):
            s.fmu.setReal([s.vr[v] for v in V3("torque_B")], [0.1, -0.2, 0.3])
            s.fmu.doStep(k * H, H)
        first.append(s.reals(V3("sigma_BN") + V3("omega_BN_B")))
        s.fmu.reset()
        s.fmu.setupExperiment(startTime=0.0)
        s.fmu.enterInitializationMode()
        assert s.reals(V3("omega_BN_B")) == [0.0, 0.0, 0.0] and s.reals(["J[1]"]) == [1.0]
        s.fmu.exitInitializationMode()
        s.fmu.reset()
    assert first[0] == first[1]
    s.fmu.freeInstance()


# ---- misuse, in a subprocess each --------------------------------------------------------------------
DRIVER = r'''
import ctypes, json, sys
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free

folder, calls = sys.argv[1], json.loads(sys.argv[2])
md = read_model_description(folder)
vr = {v.name: v.valueReference for v in md.modelVariables}
log = []
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append([status, msg.decode()]))
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
cb.stepFinished = fmi2StepFinishedTYPE()
fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="probe")
fmu.instantiate(callbacks=cb, loggingOn=True)
refs = lambda names: [vr[n] if isinstance(n, str) else n for n in names]
num = lambda v: [float(x) if isinstance(x, str) else x for x in v]
lib = fmu.dll
do = {"setup": lambda: fmu.setupExperiment(startTime=0.0), "enter": fmu.enterInitializationMode,
      "exit": fmu.exitInitializationMode, "terminate": fmu.terminate, "reset": fmu.reset,
      "doStep": lambda t, h: fmu.doStep(float(t), float(h)),
      "getReal": lambda n: fmu.getReal(refs(n)), "setReal": lambda n, v: fmu.setReal(refs(n), num(v)),
      "getInteger": lambda n: fmu.getInteger(refs(n)), "setInteger": lambda n, v: fmu.setInteger(refs(n), v),
      "getBoolean": lambda n: fmu.getBoolean(refs(n)), "setBoolean": lambda n, v: fmu.setBoolean(refs(n), v),
      "getString": lambda n: fmu.getString(refs(n)), "setString": lambda n, v: fmu.setString(refs(n), v),
      "getFMUstate": fmu.getFMUstate, "setFMUstate": lambda: fmu.setFMUstate(ctypes.c_void_p(1)),
      "cancelStep": fmu.cancelStep, "getStatus": lambda: fmu.getStatus(0),
      "getRealStatus": lambda: fmu.getRealStatus(2), "getBooleanStatus": lambda: fmu.getBooleanStatus(3),
      "getDirectionalDerivative": lambda: fmu.getDirectionalDerivative([vr["sigma_BN[1]"]], [vr["torque_B[1]"]], [1.0]),
      "setDebugLogging": lambda cats: fmu.setDebugLogging(True, cats),
      "nullArrays": lambda: lib.fmi2GetReal(fmu.component, None, 3, None),
      "nullComponent": lambda: lib.fmi2DoStep(None, ctypes.c_double(0.0), ctypes.c_double(0.01), 1),
      "version": lambda: [fmu.getVersion(), fmu.getTypesPlatform()]}
out = []
for name, *args in calls:
    n0 = len(log)
    try:
        value, status = do[name](*args), 0
        if name in ("nullArrays", "nullComponent"):
            value, status = None, value
    except FMICallException as e:
        value, status = None, e.status
    out.append({"call": name, "status": status, "value": value, "log": log[n0:]})
lib.fmi2FreeInstance(None)                  # a no-op (before fmpy's freeInstance unloads the library)
fmu.freeInstance()
print(json.dumps(out))
'''


@pytest.fixture(scope="module")
def native_folder(native_fmu, tmp_path_factory):
    return extract(str(native_fmu), str(tmp_path_factory.mktemp("native_x")))


def drive(folder, calls):
    p = subprocess.run([sys.executable, "-c", DRIVER, folder, json.dumps(calls)], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0, f"the host process died ({p.returncode}): {p.stderr[-2000:]}"
    return json.loads(p.stdout)


START = [["setup"], ["enter"]]
READY = START + [["exit"]]


def only_message(result, *words):
    assert len(result["log"]) == 1, result
    status, text = result["log"][0]
    assert text.startswith("probe: fmi2"), text
    for w in words:
        assert w in text, (w, text)
    return status


MISUSE = {   # name: (calls; the last one is refused with fmi2Error and names these words)
    "getReal before init": ([["getReal", ["sigma_BN[1]"]]], ["fmi2GetReal", "sigma_BN[1]", "Instantiated"]),
    "doStep before init": ([["doStep", 0.0, 0.01]], ["fmi2DoStep", "Instantiated"]),
    "exit twice": (READY + [["exit"]], ["fmi2ExitInitializationMode", "StepComplete"]),
    "setup in init": (START + [["setup"]], ["fmi2SetupExperiment", "InitializationMode"]),
    "terminate in init": (START + [["terminate"]], ["fmi2Terminate"]),
    "unknown vr": (READY + [["getReal", [4000000000]]], ["value reference 4000000000", "no such variable"]),
    "integer as real": (READY + [["getReal", ["substeps"]]], ["substeps", "is an Integer, not a Real"]),
    "real as integer": (READY + [["getInteger", ["J[1]"]]], ["J[1]", "is a Real, not an Integer"]),
    "no booleans": (READY + [["getBoolean", ["J[1]"]]], ["fmi2GetBoolean", "not a Boolean"]),
    "no strings": (READY + [["setString", [0], ["x"]]], ["fmi2SetString", "not a String"]),
    "set an output": (READY + [["setReal", ["sigma_BN[2]"], [1.0]]], ["sigma_BN[2] is an output"]),
    "set a parameter after init": (READY + [["setReal", ["J[5]"], [2.0]]], ["J[5] is a fixed parameter"]),
    "nan parameter": (START + [["setReal", ["omega0[2]"], ["nan"]]], ["omega0[2]: must be finite, got nan"]),
    "inf parameter": (START + [["setReal", ["J[1]"], ["inf"]]], ["J[1]: must be finite"]),
    "substeps 0": (START + [["setInteger", ["substeps"], [0]]], ["substeps: must be in [1, 10000], got 0"]),
    "asymmetric J": (START + [["setReal", ["J[2]"], [0.5]], ["exit"]], ["invalid parameters", "not symmetric"]),
    "J not definite": (START + [["setReal", ["J[1]", "J[5]"], [-1.0, 1.0]], ["exit"]], ["not positive definite"]),
    "J triangle": (START + [["setReal", ["J[1]", "J[5]", "J[9]"], [10.0, 10.0, 30.0]], ["exit"]],
                   ["principal moments 10, 10, 30 violate the triangle inequality"]),
    "h = 0": (READY + [["doStep", 0.0, 0.0]], ["communicationStepSize: must be finite and > 0"]),
    "h = inf": (READY + [["doStep", 0.0, "inf"]], ["communicationStepSize"]),
    "t = nan": (READY + [["doStep", "nan", 0.01]], ["currentCommunicationPoint: must be finite"]),
    "bad log category": (READY + [["setDebugLogging", ["logNope"]]], ["logNope"]),
    "null arrays": (READY + [["nullArrays"]], ["NULL"]),
}


@pytest.mark.parametrize("case", sorted(MISUSE))
def test_misuse_is_refused_with_one_message(case, native_folder):
    calls, words = MISUSE[case]
    out = drive(native_folder, calls + [["getReal", ["sigma_BN[1]"]], ["reset"]] + READY + [["doStep", 0.0, 0.01]])
    refused = out[len(calls) - 1]
    assert all(r["status"] == OK and not r["log"] for r in out[:len(calls) - 1]), out
    assert refused["status"] == ERROR, refused
    assert only_message(refused, *words) == ERROR
    assert out[len(calls)]["status"] == OK           # the Error state is sticky, but get still works
    assert all(r["status"] == OK for r in out[len(calls) + 1:]), out     # reset: a fresh instance


def test_the_error_state_is_sticky_and_names_its_cause(native_folder):
    out = drive(native_folder, READY + [["setReal", ["J[5]"], [2.0]], ["doStep", 0.0, 0.01], ["terminate"],
                                        ["getReal", ["sigma_BN[1]"]]])
    assert [r["status"] for r in out[3:]] == [ERROR, ERROR, ERROR, OK]
    assert "not allowed in state Error (since fmi2SetReal: J[5] is a fixed parameter" in out[4]["log"][0][1]


def test_what_it_does_not_support_is_an_error_that_leaves_the_state(native_folder):
    absent = ["getFMUstate", "setFMUstate", "cancelStep", "getStatus", "getRealStatus", "getBooleanStatus",
              "getDirectionalDerivative"]
    out = drive(native_folder, READY + [[c] for c in absent] + [["doStep", 0.0, 0.01], ["nullComponent"],
                                                                ["version"], ["terminate"]])
    for r in out[3:3 + len(absent)]:
        assert r["status"] == ERROR and only_message(r, "not supported") == ERROR, r
    step, null, version, term = out[3 + len(absent):]
    assert step["status"] == OK and term["status"] == OK
    assert null["status"] == ERROR
    assert version["value"] == ["2.0", "default"]


def test_a_diverging_state_is_a_discarded_step(native_folder):
    diverge = START + [["setReal", ["omega0[1]", "omega0[2]"], [1e200, 1e200]], ["exit"], ["doStep", 0.0, 0.01]]
    out = drive(native_folder, diverge + [["getReal", ["omega_BN_B[1]"]], ["terminate"]])
    assert out[4]["status"] == DISCARD and only_message(out[4], "non-finite", "t=0") == DISCARD
    assert out[5]["value"] == [1e200] and out[6]["status"] == OK         # the outputs stay those before it
    out = drive(native_folder, diverge + [["doStep", 0.01, 0.01]])
    assert out[5]["status"] == ERROR and "not allowed in state StepFailed" in out[5]["log"][0][1]


def test_outputs_follow_the_parameters_in_initialization_mode(native_folder):
    out = drive(native_folder, START + [["setReal", ["sigma0[1]", "omega0[3]", "torque_B[2]", "torque_bias_B[2]"],
                                         [2.0, 0.25, 0.5, 0.125]],
                                        ["getReal", ["sigma_BN[1]", "omega_BN_B[3]", "torque_applied_B[2]"]],
                                        ["exit"], ["getInteger", ["substeps", "shadow_switches"]]])
    assert out[3]["value"] == [-0.5, 0.25, 0.625]              # sigma0 in its short set; u + bias
    assert out[5]["value"] == [1, 0]


def test_a_wrong_guid_is_refused_at_instantiation(native_folder):
    md = read_model_description(native_folder)
    fmu = FMU2Slave(guid="{not-it}", unzipDirectory=native_folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="wrong")
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: log.append(msg.decode()))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    with pytest.raises(Exception):
        fmu.instantiate(callbacks=cb)
    assert any("fmuGUID" in m for m in log)
