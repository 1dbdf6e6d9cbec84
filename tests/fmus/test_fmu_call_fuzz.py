"""No call order crashes the host (fmus/loader/swarm_fmu_loader.c, fmus/swarm_fmu_slave.py).

tests/fmus/fmi_call_fuzz.py drives the built FMUs through the raw FMI 2.0 C API (ctypes), each
case in a forked child process, so a segfault or an abort is an exit status. The regression
cases are the minimised sequences that crashed the host (or made pythonfmu return fmi2Fatal,
after which its component holds released Python objects and the next call or fmi2FreeInstance
crashed) before the loader and the slave guarded them; each checks the statuses it must get now.
Then a bounded fuzz run: a fixed seed, random call sequences over all four FMUs.
"""
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

HERE = Path(__file__).parent
DRIVER = HERE / "fmi_call_fuzz.py"
OK, ERROR = 0, 3


@pytest.fixture(scope="module")
def dirs(fmu_dirs, tmp_path_factory):
    """{model: [two unpacked copies]} (two copies: two loaders of one model in one process)."""
    root = tmp_path_factory.mktemp("fuzz")
    out = {}
    for model, path in fmu_dirs[0].items():
        out[model] = []
        for k in range(2):
            d = root / f"{model}{k}"
            zipfile.ZipFile(path).extractall(d)
            out[model].append(str(d))
        if not any((Path(out[model][0]) / "binaries" / "linux64").glob("*_pythonfmu.so")):
            pytest.skip("built without the native loader (no C compiler)")
    f = root / "dirs.json"
    f.write_text(json.dumps(out))
    return f


def replay(dirs, ops, tmp_path):
    case = tmp_path / "case.json"
    case.write_text(json.dumps(ops))
    proc = subprocess.run([sys.executable, str(DRIVER), str(dirs), "--replay", str(case)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, f"{proc.stdout[-3000:]}\n{proc.stderr[-2000:]}"


def inst(slot, model="AttitudeController", var="plain", name=0, copy=0):
    return ["inst", slot, model, copy, var, name]


def start(slot):
    return [["setup", slot, 0, 0.0, 0.0, 0, 1.0], ["expect", OK], ["enter", slot], ["expect", OK],
            ["exit", slot], ["expect", OK]]


REGRESSIONS = {
    # std::string(NULL) in pythonfmu's fmi2Instantiate: std::logic_error, terminate, abort
    "instantiate_null_resource_location": [inst(0, var="noloc"), ["expect", "instance"], *start(0),
                                           ["get", 0, "Real", [30], None], ["expect", OK], ["free", 0]],
    "instantiate_null_instance_name": [inst(0, var="name", name=6), ["expect", None],
                                       inst(1, var="name", name=5), ["expect", None],       # not UTF-8
                                       inst(2), ["expect", "instance"], *start(2), ["free", 2]],
    # a string that is not UTF-8: pythonfmu's str of it fails (NULL in the list: a crash or fmi2Fatal)
    "set_string_not_utf8": [inst(0), ["set", 0, "String", [17], [6], None], ["expect", ERROR],
                            ["set", 0, "String", [17], [7], None], ["expect", ERROR],        # a UTF-16 surrogate
                            ["set", 0, "String", [17], [12], None], ["expect", ERROR],       # NULL
                            ["reset", 0], ["expect", OK], ["set", 0, "String", [17], [2], None], ["expect", OK],
                            *start(0), ["get", 0, "String", [17], None], ["expect", OK],
                            ["get", 0, "Boolean", [18], None], ["expect", OK],
                            ["get", 0, "Integer", [16], None], ["expect", OK], ["free", 0]],
    # bytes that are no state: json.loads raised in pythonfmu's DeSerialize (fmi2Fatal, then a crash)
    "deserialize_garbage": [inst(0, "ReactionWheels"), *start(0),
                            ["deserialize", 0, 0, "raw", "\xff\x00garbage"], ["expect", ERROR],
                            ["deserialize", 0, 0, "raw", "[1, 2]"], ["expect", ERROR],
                            ["deserialize", 0, 0, "raw", "[" * 100000], ["expect", ERROR],
                            ["deserialize", 0, 0, "raw", '{"r": 5}'], ["expect", OK],       # a dict: set refuses it
                            ["setstate", 0, 0], ["expect", ERROR],
                            ["freestate", 0, 0], ["expect", OK],
                            ["deserialize", 0, 1, "null", 0], ["expect", ERROR],
                            ["reset", 0], ["expect", OK], *start(0), ["step", 0, 0.0, 0.01, 1], ["expect", OK],
                            ["free", 0]],
    # after the fmi2Fatal of a failed deserialize, the next call used the released Python instance: SIGSEGV
    "deserialize_then_get": [inst(0, "ReactionWheels"), ["deserialize", 0, 0, "raw", "zz"], ["expect", ERROR],
                             ["get", 0, "Real", [0], None], ["expect", ERROR], ["free", 0]],
    # a state of another FMU (a check, not a crash before: the sizes of r differ)
    "set_state_of_another_fmu": [inst(0, "AttitudeReference"), inst(1, "SatelliteDynamics"), *start(0), *start(1),
                                 ["getstate", 0, 0, False], ["expect", OK],
                                 ["setstate", 1, 0], ["expect", ERROR],
                                 ["getstate", 1, 1, False], ["expect", OK],
                                 ["setstate", 0, 1], ["expect", ERROR],
                                 ["freestate", 0, 0], ["expect", OK], ["free", 0], ["free", 1]],
    # a buffer shorter than the serialized state: refused; a longer one: the state's bytes only
    "serialize_sizes": [inst(0, "SatelliteDynamics"), *start(0), ["getstate", 0, 0, False],
                        ["serialize", 0, 0, "smaller"], ["expect", ERROR],
                        ["serialize", 0, 0, "zero"], ["expect", ERROR],
                        ["serialize", 0, 0, "bigger"], ["expect", OK],
                        ["serialize", 0, 0, "null"], ["expect", ERROR],
                        ["setstate", 0, None], ["expect", ERROR],
                        ["freestate", 0, None], ["expect", OK],
                        ["status", 0, "Real", 2, True], ["expect", ERROR],
                        ["free", 0]],
}


@pytest.mark.parametrize("name", sorted(REGRESSIONS))
def test_regression(dirs, tmp_path, name):
    replay(dirs, REGRESSIONS[name], tmp_path)


def test_a_state_whose_restore_fails_is_refused_and_changes_nothing(dirs, tmp_path):
    """A state of the dynamics' shape with a singular inertia J: its restore raised (ValueError,
    fmi2Fatal, then a crash at fmi2FreeInstance); now fmi2Error, the instance as it was, in Error."""
    from swarm_fmu_fmus.swarm_fmu_dynamics import SatelliteDynamics
    d = SatelliteDynamics(instance_name="d")
    state = json.loads(json.dumps(d._get_fmu_state()))
    state["r"][d.vr_J:d.vr_J + 9] = [0.0] * 9
    ops = [inst(0, "SatelliteDynamics"), ["deserialize", 0, 0, "raw", json.dumps(state)], ["expect", OK],
           ["setstate", 0, 0], ["expect", ERROR], ["enter", 0], ["expect", ERROR],     # Error: sticky
           ["get", 0, "Real", [0], None], ["expect", OK],
           ["reset", 0], ["expect", OK], *start(0), ["step", 0, 0.0, 0.01, 1], ["expect", OK], ["free", 0]]
    replay(dirs, ops, tmp_path)


def test_random_call_sequences_never_crash_the_host(dirs):
    """150 random sequences of 50 calls (seed 2024) over every FMU: every child exits 0."""
    proc = subprocess.run([sys.executable, str(DRIVER), str(dirs), "2024", "0", "150", "--ops", "50"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "cases 0..149: 0 failed" in proc.stdout
