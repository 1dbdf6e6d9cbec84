"""The built FMUs under a misbehaving host (fmpy's FMU2Slave by hand, in a subprocess each, so a
crash fails the test instead of killing pytest): every call FMI 2.0 does not allow in the
current state, every bad value reference, value and step is refused with one logged message
naming the variable and the rule and the status the standard gives it (fmi2Error; fmi2Discard
for a step the model could not complete), never fmi2Fatal, and the instance is freed and the
process exits cleanly afterwards.

The status a call returns is the worst of what pythonfmu's binary returns and what the slave
logged during the call: the native loader (fmus/loader/) passes it on. An FMU built without the
loader (no C compiler) returns what pythonfmu 0.7.0's binary alone returns: fmi2OK from every
call that does not raise, fmi2Discard from a doStep that returns False (see
fmus/swarm_fmu_slave.py); the tests expect that for such a build.
"""
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

OK, WARNING, DISCARD, ERROR, FATAL = range(5)

DRIVER = r'''
import json, sys, time
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free

folder, calls = sys.argv[1], json.loads(sys.argv[2])
logging_on = not (len(sys.argv) > 3 and sys.argv[3] == "quiet")
md = read_model_description(folder)
vr = {v.name: v.valueReference for v in md.modelVariables}
log = []
def on_log(env, instance, status, category, message):
    log.append([status, message.decode("utf-8", "replace")])
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(on_log)
cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
cb.stepFinished = fmi2StepFinishedTYPE()
fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="probe")
fmu.instantiate(callbacks=cb, loggingOn=logging_on)
refs = lambda names: [vr[n] if isinstance(n, str) else n for n in names]
do = {"setup": lambda: fmu.setupExperiment(startTime=0.0), "enter": fmu.enterInitializationMode,
      "exit": fmu.exitInitializationMode, "terminate": fmu.terminate, "reset": fmu.reset,
      "doStep": lambda t, h: fmu.doStep(t, h),
      "getReal": lambda n: fmu.getReal(refs(n)), "setReal": lambda n, v: fmu.setReal(refs(n), v),
      "getInteger": lambda n: fmu.getInteger(refs(n)), "setInteger": lambda n, v: fmu.setInteger(refs(n), v),
      "setBoolean": lambda n, v: fmu.setBoolean(refs(n), v), "setString": lambda n, v: fmu.setString(refs(n), v),
      "debugLogging": lambda on, cats: fmu.setDebugLogging(on, cats)}
out, fatal = [], False
for name, *args in calls:
    args = [float(a) if isinstance(a, str) and a in ("nan", "inf", "-inf") else a for a in args]
    args = [[float(x) if isinstance(x, str) and x in ("nan", "inf", "-inf") else x for x in a]
            if isinstance(a, list) and name.startswith("setReal") else a for a in args]
    n0, t0 = len(log), time.perf_counter()
    try:
        value, status = do[name](*args), 0
    except FMICallException as e:
        value, status = None, e.status
    out.append({"call": name, "status": status, "value": value, "log": log[n0:],
                "seconds": time.perf_counter() - t0})
    if status == 4:
        fatal = True
        break
if not fatal:
    fmu.freeInstance()
print("RESULT " + json.dumps({"calls": out, "freed": not fatal}, default=repr), flush=True)
'''


class ExitCrash(AssertionError):
    """Every call and freeInstance went through, then the process died at exit."""


def host(folder, calls, timeout=60, quiet=False):
    """Run the calls in a fresh process; per call: status, value, the messages logged during it.
    quiet: instantiate with loggingOn=False."""
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(folder), json.dumps(calls)] + (["quiet"] if quiet else []),
                          capture_output=True, text=True, timeout=timeout)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert line, f"the host process died ({proc.returncode}) before freeing:\n{proc.stderr[-3000:]}"
    result = json.loads(line[len("RESULT "):])
    assert result["freed"], "an FMU call returned fmi2Fatal"
    if proc.returncode != 0:
        raise ExitCrash(f"the host process died at exit ({proc.returncode}): {proc.stderr[-500:]}")
    return result["calls"]


def has_loader(folder) -> bool:
    """The extracted FMU has the native loader (binaries/linux64/<model>_pythonfmu.so behind it)."""
    return any((Path(folder) / "binaries" / "linux64").glob("*_pythonfmu.so"))


BUILD = {"loader": True}      # set by the dirs fixture: the session's FMUs have the loader


def returned(call, logged):
    """The status the host gets for a call that logged `logged`: that status, through the loader;
    without it, what pythonfmu 0.7.0's binary returns (OK, or Discard from a doStep)."""
    if BUILD["loader"]:
        return logged
    return (DISCARD if logged >= DISCARD else OK) if call == "doStep" else OK


def assert_refused(result, *needles, status=ERROR):
    """One message, with the refusal's status, naming each needle; that status returned."""
    messages = [m for s, m in result["log"]]
    assert len(result["log"]) == 1, f"{result['call']}: expected one message, got {messages}"
    logged, message = result["log"][0]
    assert logged == status, message
    for needle in needles:
        assert needle in message, f"{needle!r} not in {message!r}"
    expected = returned(result["call"], logged)
    assert result["status"] == expected, f"{result['call']} returned {result['status']}, not {expected}: {message}"


def assert_ok(result):
    assert result["status"] == OK and result["log"] == [], result


START = [["setup"], ["enter"]]
STEPPING = START + [["exit"]]
J = ["J[1]", "J[5]", "J[9]"]
S = ["sigma_BN[1]", "sigma_BN[2]", "sigma_BN[3]"]


@pytest.fixture(scope="module")
def dirs(fmu_dirs):
    BUILD["loader"] = all(has_loader(d) for d in fmu_dirs[1].values())
    return fmu_dirs[1]


# ---- calls in a state where FMI 2.0 does not allow them -----------------------------------------
@pytest.mark.parametrize("calls,needles", [
    ([["getReal", S]], ["fmi2GetReal", "sigma_BN[1]", "state Instantiated"]),
    ([["doStep", 0.0, 0.01]], ["fmi2DoStep", "state Instantiated"]),
    (START + [["doStep", 0.0, 0.01]], ["fmi2DoStep", "state InitializationMode"]),
    ([["exit"]], ["fmi2ExitInitializationMode", "state Instantiated"]),
    (START + [["enter"]], ["fmi2EnterInitializationMode", "state InitializationMode"]),
    (START + [["setup"]], ["fmi2SetupExperiment", "state InitializationMode"]),
    ([["terminate"]], ["fmi2Terminate", "state Instantiated"]),
    (STEPPING + [["terminate"], ["doStep", 0.0, 0.01]], ["fmi2DoStep", "state Terminated"]),
    (STEPPING + [["terminate"], ["setReal", ["torque_B[1]"], [0.1]]], ["fmi2SetReal", "torque_B[1]", "Terminated"]),
    (STEPPING + [["terminate"], ["terminate"]], ["fmi2Terminate", "state Terminated"]),
    (STEPPING + [["setReal", ["J[1]"], [2.0]]], ["fmi2SetReal", "J[1]", "fixed parameter"]),
    (STEPPING + [["setInteger", ["substeps"], [2]]], ["fmi2SetInteger", "substeps", "fixed parameter"]),
], ids=["get-before-init", "step-instantiated", "step-init-mode", "exit-without-enter", "enter-twice",
        "setup-in-init-mode", "terminate-instantiated", "step-after-terminate", "set-after-terminate",
        "terminate-twice", "set-fixed-real-after-init", "set-fixed-integer-after-init"])
def test_a_call_the_state_does_not_allow_is_refused(dirs, calls, needles):
    result = host(dirs["SatelliteDynamics"], calls)
    for r in result[:-1]:
        assert_ok(r)
    assert_refused(result[-1], *needles)


def test_get_after_terminate_is_allowed_and_gives_the_final_values(dirs):
    # FMI 2.0 allows fmi2GetXXX in Terminated (to read the final values)
    result = host(dirs["SatelliteDynamics"], STEPPING + [["setReal", ["torque_B[1]"], [0.5]], ["doStep", 0.0, 0.1],
                                                         ["getReal", ["omega_BN_B[1]"]], ["terminate"],
                                                         ["getReal", ["omega_BN_B[1]"]]])
    for r in result:
        assert_ok(r)
    assert result[-1]["value"] == result[-3]["value"] and result[-1]["value"][0] > 0.0


def test_the_error_state_is_sticky_until_reset(dirs):
    result = host(dirs["SatelliteDynamics"], STEPPING + [
        ["setReal", ["sigma_BN[1]"], [0.3]],                 # refused: Error
        ["setReal", ["torque_B[1]"], [0.1]],                 # Error: only get, setFMUstate, reset, free
        ["doStep", 0.0, 0.01],
        ["getReal", S],                                      # allowed in Error
        ["reset"], ["setup"], ["enter"], ["exit"], ["doStep", 0.0, 0.01]])
    assert_refused(result[3], "sigma_BN[1]", "is an output")
    assert_refused(result[4], "torque_B[1]", "state Error", "sigma_BN[1] is an output")
    assert_refused(result[5], "fmi2DoStep", "state Error")
    assert_ok(result[6])
    assert result[6]["value"] == [0.0, 0.0, 0.0]            # the output was not overwritten
    for r in result[7:]:
        assert_ok(r)


# ---- value references and values ------------------------------------------------------------------
@pytest.mark.parametrize("call,needles", [
    (["getReal", [1000000]], ["fmi2GetReal", "value reference 1000000", "no such variable"]),
    (["getReal", [4294967295]], ["value reference 4294967295", "no such variable"]),
    (["setReal", [1000000], [1.0]], ["fmi2SetReal", "value reference 1000000", "no such variable"]),
    (["getReal", ["substeps"]], ["fmi2GetReal", "substeps", "is an Integer, not a Real"]),
    (["getInteger", ["J[1]"]], ["fmi2GetInteger", "J[1]", "is a Real, not an Integer"]),
    (["setReal", ["sigma_BN[2]"], [0.5]], ["fmi2SetReal", "sigma_BN[2]", "is an output"]),
], ids=["unknown-vr-get", "vr-2^32-1", "unknown-vr-set", "integer-as-real", "real-as-integer", "set-output"])
def test_a_bad_value_reference_is_refused_by_name(dirs, call, needles):
    result = host(dirs["SatelliteDynamics"], STEPPING + [call, ["getReal", S]])
    assert_refused(result[-2], *needles)
    assert result[-1]["value"] == [0.0, 0.0, 0.0]           # no state was overwritten


def test_set_on_an_output_is_refused_in_every_state_and_changes_nothing(dirs):
    result = host(dirs["SatelliteDynamics"], [["setReal", ["sigma_BN[1]"], [0.9]]])
    assert_refused(result[0], "sigma_BN[1]", "is an output")
    result = host(dirs["AttitudeController"], STEPPING + [["setReal", ["torque_B[2]"], [5.0]],
                                                          ["getReal", ["torque_B[2]"]]])
    assert_refused(result[-2], "torque_B[2]", "is an output")
    assert result[-1]["value"] == [0.0]


@pytest.mark.parametrize("h", [-0.01, 0.0, "nan", "inf"])
def test_a_step_size_that_is_not_positive_and_finite_is_refused(dirs, h):
    result = host(dirs["SatelliteDynamics"], STEPPING + [["doStep", 0.0, h], ["getReal", S]])
    assert_refused(result[-2], "fmi2DoStep", "communicationStepSize", "finite and > 0")
    assert result[-1]["value"] == [0.0, 0.0, 0.0]


def test_a_non_finite_communication_point_is_refused(dirs):
    result = host(dirs["AttitudeReference"], STEPPING + [["doStep", "nan", 0.01]])
    assert_refused(result[-1], "fmi2DoStep", "currentCommunicationPoint", "finite")


@pytest.mark.parametrize("name,value", [("J[1]", "nan"), ("J[5]", "inf"), ("omega0[2]", "-inf"),
                                        ("actuator_fail_time", "nan"), ("torque_bias_B[1]", "inf")])
def test_a_non_finite_parameter_is_refused_and_initialization_fails(dirs, name, value):
    result = host(dirs["SatelliteDynamics"], START + [["setReal", [name], [value]], ["exit"], ["doStep", 0.0, 0.01]])
    assert_refused(result[2], "fmi2SetReal", name, "must be finite")
    assert_refused(result[3], "fmi2ExitInitializationMode", "state Error", name)
    assert_refused(result[4], "fmi2DoStep", "state Error")


def test_never_is_a_valid_fail_time(dirs):
    result = host(dirs["SatelliteDynamics"], START + [["setReal", ["actuator_fail_time"], ["inf"]], ["exit"],
                                                      ["doStep", 0.0, 0.01]])
    for r in result:
        assert_ok(r)


@pytest.mark.parametrize("model", ["SatelliteDynamics", "AttitudeReference"])
@pytest.mark.parametrize("value", [2 ** 31 - 1, 10001, 0, -5])
def test_substeps_outside_its_bound_is_refused_at_once(dirs, model, value):
    result = host(dirs[model], START + [["setInteger", ["substeps"], [value]], ["exit"]], timeout=30)
    assert_refused(result[2], "fmi2SetInteger", "substeps", "[1, 10000]")
    assert result[2]["seconds"] < 1.0


def test_substeps_at_its_bound_steps_in_bounded_time(dirs):
    result = host(dirs["SatelliteDynamics"], START + [["setInteger", ["substeps"], [10000]], ["exit"],
                                                      ["doStep", 0.0, 0.01]])
    for r in result:
        assert_ok(r)
    assert result[-1]["seconds"] < 5.0


def test_parameters_the_model_rejects_fail_initialization_by_name(dirs):
    result = host(dirs["SatelliteDynamics"], START + [["setReal", J, [10.0, 10.0, 30.0]], ["exit"],
                                                      ["doStep", 0.0, 0.01], ["getReal", S]])
    assert_refused(result[3], "fmi2ExitInitializationMode", "J: ", "triangle inequality")
    assert_refused(result[4], "fmi2DoStep", "state Error", "triangle inequality")
    assert result[5]["status"] == OK


@pytest.mark.parametrize("call,needles", [
    (["setBoolean", ["limit_torque"], [False]], ["fmi2SetBoolean", "limit_torque", "fixed parameter"]),
    (["setString", ["manifold"], ["lsm"]], ["fmi2SetString", "manifold", "fixed parameter"]),
    (["setReal", ["a"], [0.7]], ["fmi2SetReal", "a", "fixed parameter"]),
])
def test_the_controller_refuses_its_parameters_after_initialization(dirs, call, needles):
    result = host(dirs["AttitudeController"], STEPPING + [call])
    assert_refused(result[-1], *needles)


def test_a_step_the_model_cannot_complete_is_discarded_then_only_terminate(dirs):
    # the motion overflows: fmi2Discard (FMI 2.0: the step could not be completed), StepFailed
    diverge = START + [["setReal", ["omega0[1]", "omega0[2]"], [1e200, 1e200]], ["exit"], ["doStep", 0.0, 1e10]]
    result = host(dirs["SatelliteDynamics"], diverge + [["getReal", S], ["terminate"]])
    assert_refused(result[4], "fmi2DoStep", "sigma_BN", "non-finite", status=DISCARD)
    assert result[5]["status"] == OK and result[5]["log"] == []
    assert_ok(result[6])
    result = host(dirs["SatelliteDynamics"], diverge + [["doStep", 1e10, 0.01]])
    assert_refused(result[5], "fmi2DoStep", "state StepFailed")


def test_a_well_behaved_host_sees_no_message(dirs):
    for model in ("SatelliteDynamics", "AttitudeController", "AttitudeReference"):
        result = host(dirs[model], STEPPING + [["doStep", 0.0, 0.01], ["doStep", 0.01, 0.01], ["terminate"],
                                               ["reset"], ["setup"], ["enter"], ["exit"], ["doStep", 0.0, 0.01]])
        for r in result:
            assert_ok(r)


def test_the_host_gets_the_logged_status(dirs):
    if not BUILD["loader"]:
        pytest.skip("built without the native loader (no C compiler): pythonfmu's binary alone returns fmi2OK")
    result = host(dirs["SatelliteDynamics"], [["getReal", S], ["reset"], *STEPPING, ["setReal", ["J[1]"], [2.0]],
                                              ["reset"], *STEPPING, ["doStep", 0.0, -1.0]])
    for r in (result[0], result[5], result[-1]):
        assert r["status"] == r["log"][0][0] == ERROR, r


def test_with_logging_off_errors_are_still_logged_and_returned_debug_messages_are_not(dirs):
    # FMI 2.0: loggingOn switches debug logging; a call returning fmi2Warning or worse has logged why
    result = host(dirs["SatelliteDynamics"], STEPPING + [["setReal", ["sigma_BN[1]"], [0.3]]], quiet=True)
    for r in result[:-1]:
        assert_ok(r)
    assert_refused(result[-1], "sigma_BN[1]", "is an output")


def test_debug_logging_can_be_switched_and_filtered_by_category(dirs):
    result = host(dirs["SatelliteDynamics"], [["debugLogging", False, []], *STEPPING,
                                              ["debugLogging", True, ["logStatusOk"]], ["doStep", 0.0, -1.0]])
    for r in result[:-1]:
        assert_ok(r)
    assert_refused(result[-1], "fmi2DoStep", "communicationStepSize")


# ---- exit: pythonfmu 0.7.0's binary destroys its PyState twice at process exit ------------------
CRASHING = STEPPING + [["setReal", ["a"], [0.7]]]      # the reported sequence: setReal last, then free


def test_the_reported_exit_crash_sequence_never_aborts(dirs, tmp_path):
    """30 processes: setup, initialize, setReal last, free, exit. The abort depends on the heap layout
    (paths, arguments, environment), so the FMU folder is copied to paths of 30 lengths."""
    if not BUILD["loader"]:
        pytest.skip("built without the native loader: the compensation is in the loader")
    crashes = []
    for i in range(30):
        folder = tmp_path / ("p" * (1 + 2 * i)) / "AttitudeController"
        shutil.copytree(dirs["AttitudeController"], folder)
        try:
            result = host(folder, CRASHING)
        except ExitCrash as e:
            crashes.append(f"{len(str(folder))}: {e}")
            continue
        assert_refused(result[-1], "fmi2SetReal", "a", "fixed parameter")
    assert not crashes, f"{len(crashes)} of 30 processes aborted at exit:\n" + "\n".join(crashes[:3])


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("calls", [CRASHING, STEPPING + [["getReal", ["torque_B[1]"]]]], ids=["setReal-last", "getReal-last"])
def test_no_memory_error_in_the_fmu_binaries_at_exit(dirs, calls, folder=None):
    """Deterministic where the abort is not: under valgrind, nothing in the FMU's binaries (the loader,
    pythonfmu's) reads or frees freed memory, at exit included (pythonfmu's PyState destroyed twice)."""
    folder = Path(folder or dirs["AttitudeController"])
    proc = subprocess.run(["valgrind", "--error-limit=no", "--num-callers=30", sys.executable, "-c", DRIVER,
                           str(folder), json.dumps(calls)], capture_output=True, text=True, timeout=600)
    assert "RESULT " in proc.stdout, proc.stderr[-3000:]
    ours = ("_pythonfmu.so", "binaries/linux64/AttitudeController.so", "finalizePythonInterpreter")
    errors = [e for e in re.split(r"\n==\d+== \n", proc.stderr) if ("Invalid" in e or "free'd" in e) and any(o in e for o in ours)]
    assert not errors, "\n".join(errors[:2])[-4000:]
