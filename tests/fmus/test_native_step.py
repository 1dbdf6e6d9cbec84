"""The native step (fmus/loader/swarm_fmu_native.c): SatelliteDynamics' and AttitudeReference's
fmi2DoStep run in C in StepComplete, with the floats of the Python step, bit for bit.

The oracle is the slave class run in this process: no loader, every call in Python, on the
pure-Python core (swarm_fmu.core). The built FMUs are driven through the raw C API in a fresh
process (tests/fmus/loader_host.py), and the loader's counters say which path each doStep took.
"""
import importlib.util
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu_fmus import swarm_fmu_fast as fast
from swarm_fmu_fmus.swarm_fmu_dynamics import SatelliteDynamics
from swarm_fmu_fmus.swarm_fmu_reference import AttitudeReference

HERE = Path(__file__).resolve().parent
LOADER = HERE.parents[1] / "fmus" / "loader"
HOST = importlib.util.spec_from_file_location("loader_host", HERE / "loader_host.py")
host = importlib.util.module_from_spec(HOST)
HOST.loader.exec_module(host)

OUTPUTS = {"SatelliteDynamics": [f"{v}[{k}]" for v in ("sigma_BN", "omega_BN_B", "torque_applied_B") for k in (1, 2, 3)],
           "AttitudeReference": [f"{v}[{k}]" for v in ("sigma_RN", "omega_RN_R", "omega_dot_RN_R") for k in (1, 2, 3)]}
INTS = {"SatelliteDynamics": ["shadow_switches"], "AttitudeReference": []}
CLASSES = {"SatelliteDynamics": SatelliteDynamics, "AttitudeReference": AttitudeReference}

DRIVE = r'''
from fmpy.fmi2 import fmi2Integer, fmi2ValueReference
CASE = json.loads(sys.argv[2])
def drive(case):
    m = Inst(case["model"], "x")
    m.fmu.setupExperiment(startTime=case["t0"])
    m.fmu.enterInitializationMode()
    reals = {k: v for k, v in case["params"].items() if not isinstance(v, int)}
    ints = {k: v for k, v in case["params"].items() if isinstance(v, int)}
    if reals:
        assert m.set(list(reals), list(reals.values())) == 0
    if ints:
        m.fmu.setInteger([m.vr[k] for k in ints], list(ints.values()))
    m.fmu.exitInitializationMode()
    rows, statuses, t = [], [], case["t0"]
    for u in case["inputs"]:
        if u:
            assert m.set(case["input_names"], u) == 0
        statuses.append(m.step(t, case["h"]))
        t += case["h"]
        rows.append([x.hex() for x in m.get(case["outputs"])[1]]
                    + (m.fmu.getInteger([m.vr[k] for k in case["ints"]]) if case["ints"] else []))
        if statuses[-1] != 0:
            break
    return {"rows": rows, "statuses": statuses, "stats": m.stats(), "log": LOG[:]}
'''


def run(dirs, case, code="out = drive(CASE)\n"):
    """Run the DRIVE host on `case` in a fresh process."""
    script = host.PRELUDE + DRIVE + code + '\nprint("RESULT " + json.dumps(out), flush=True)\n'
    proc = subprocess.run([sys.executable, "-c", script, json.dumps({k: str(v) for k, v in dirs.items()}),
                           json.dumps(case)], capture_output=True, text=True, timeout=300)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
    assert line and proc.returncode == 0, f"the host process failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(line[len("RESULT "):])


def oracle(case):
    """The same calls on the slave class in this process: (rows, statuses)."""
    m = CLASSES[case["model"]](instance_name="x")
    assert not m.shared                            # made in-process: no loader, every call in Python
    vr = {v.name: k for k, v in m.vars.items()}
    m.setup_experiment(case["t0"])
    m.enter_initialization_mode()
    reals = {k: v for k, v in case["params"].items() if not isinstance(v, int)}
    ints = {k: v for k, v in case["params"].items() if isinstance(v, int)}
    if reals:
        m.set_real([vr[k] for k in reals], list(reals.values()))
    if ints:
        m.set_integer([vr[k] for k in ints], list(ints.values()))
    m.exit_initialization_mode()
    rows, statuses, t = [], [], case["t0"]
    for u in case["inputs"]:
        if u:
            m.set_real([vr[k] for k in case["input_names"]], u)
        statuses.append(0 if m.do_step(t, case["h"]) else 2)
        t += case["h"]
        rows.append([x.hex() for x in m.get_real([vr[k] for k in case["outputs"]])]
                    + m.get_integer([vr[k] for k in case["ints"]]))
        if statuses[-1] != 0:
            break
    return rows, statuses


def v3(name, x):
    return {f"{name}[{k + 1}]": float(x[k]) for k in range(3)}


def dynamics_case(seed, steps, h, substeps, faults=False):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    J = q @ np.diag(rng.uniform(2.0, 4.0, 3)) @ q.T      # a rotated body: off-diagonal terms, physical moments
    params = {**{f"J[{k + 1}]": float(x) for k, x in enumerate(J.ravel())},
              **v3("sigma0", rng.uniform(-0.55, 0.55, 3)), **v3("omega0", rng.normal(0, 1.5, 3)),
              **v3("disturbance_B", rng.normal(0, 0.01, 3)), "substeps": substeps}
    if faults:
        params.update(**v3("torque_bias_B", rng.normal(0, 0.05, 3)), **v3("actuator_stuck_B", rng.normal(0, 0.1, 3)),
                      **{"actuator_fail_time": (steps // 2 + 0.5) * h})
    inputs = rng.normal(0, 0.2, (steps, 3)).tolist()
    if steps > 5:
        inputs[3] = [-0.0, 0.0, -0.0]                    # signed zeros: -0.0 + 0.0 is 0.0
        inputs[5] = []                                   # no set before this step: the torque held
    return {"model": "SatelliteDynamics", "params": params, "input_names": [f"torque_B[{k}]" for k in (1, 2, 3)],
            "inputs": inputs, "outputs": OUTPUTS["SatelliteDynamics"], "ints": INTS["SatelliteDynamics"],
            "t0": 0.0, "h": h}


def reference_case(seed, steps, h, substeps):
    rng = np.random.default_rng(seed)
    params = {**v3("amplitude", rng.normal(0, 0.3, 3)), **v3("period", rng.uniform(0.5, 20, 3) * rng.choice([-1, 1], 3)),
              **v3("phase", rng.uniform(-3, 3, 3)), **v3("sigma0", rng.uniform(-0.6, 0.6, 3)), "substeps": substeps}
    return {"model": "AttitudeReference", "params": params, "input_names": [], "inputs": [[]] * steps,
            "outputs": OUTPUTS["AttitudeReference"], "ints": [], "t0": 1.25, "h": h}


CASES = {"dynamics, h 0.01": dynamics_case(1, 400, 0.01, 1),
         "dynamics, 7 substeps, bias then stuck": dynamics_case(2, 200, 0.05, 7, faults=True),
         "dynamics, fast spin, 3 substeps": dynamics_case(3, 300, 0.2, 3),
         "reference, h 0.01": reference_case(4, 300, 0.01, 1),
         "reference, 5 substeps": reference_case(5, 200, 0.3, 5)}


@pytest.mark.parametrize("name", list(CASES))
def test_the_native_step_gives_the_python_steps_floats_bit_for_bit(loader_dirs, name):
    case = CASES[name]
    m = run(loader_dirs, case)
    rows, statuses = oracle(case)
    n = len(case["inputs"])
    assert m["log"] == [] and m["statuses"] == statuses == [0] * n
    assert m["stats"]["step_fast"] == n and m["stats"]["step_fwd"] == 0      # every doStep in C
    assert len(m["rows"]) == len(rows) == n
    first = next((k for k, (a, b) in enumerate(zip(m["rows"], rows)) if a != b), None)
    assert first is None, f"step {first}: native {m['rows'][first]} != Python {rows[first]}"
    if case["model"] == "SatelliteDynamics":
        assert rows[-1][-1] > 0                      # the shadow set was used: switch_to_shadow ran in C
        sig = [float.fromhex(x) for x in rows[-1][:3]]
        assert math.fsum(x * x for x in sig) <= 1.0


def test_a_step_whose_motion_diverges_goes_to_python_and_is_discarded_with_its_reason(loader_dirs):
    case = dynamics_case(6, 3, 0.01, 1)
    case["params"].update(v3("omega0", [1e154, -2e154, 3e153]))   # omega x J omega overflows
    m = run(loader_dirs, case)
    _, statuses = oracle(case)
    assert m["statuses"] == statuses == [2]                       # fmi2Discard
    assert m["stats"]["step_fast"] == 0 and m["stats"]["step_fwd"] == 1
    assert any("the state became non-finite in the step from t=0.0" in msg for _, msg in m["log"])


def test_an_fmu_state_restored_repeats_the_native_steps_exactly(loader_dirs):
    case = dynamics_case(7, 120, 0.05, 2)
    m = run(loader_dirs, case, code=r'''
m = Inst("SatelliteDynamics", "x")
m.start({k: v for k, v in CASE["params"].items() if not isinstance(v, int)})
def go(k0, k1):
    rows = []
    for k in range(k0, k1):
        assert m.set(CASE["input_names"], CASE["inputs"][k] or [0.0, 0.0, 0.0]) == 0
        assert m.step(k * CASE["h"], CASE["h"]) == 0
        rows.append([x.hex() for x in m.get(CASE["outputs"])[1]] + m.fmu.getInteger([m.vr["shadow_switches"]]))
    return rows
go(0, 60)
state = m.fmu.getFMUstate()
first = go(60, 120)
m.fmu.setFMUstate(state)
again = go(60, 120)
out = {"first": first, "again": again, "stats": m.stats(), "log": LOG}
''')
    assert m["log"] == []
    assert m["first"] == m["again"]
    assert m["first"][-1][-1] > m["first"][0][-1] >= 0           # switches counted on, then restored
    assert m["stats"]["step_fast"] == 180 and m["stats"]["step_fwd"] == 0


def _enum(text, first):
    """The C enum whose first member is `first`: {name: value}, in order."""
    body = re.search(r"enum \{ (" + first + r"\b[^}]*)\}", text).group(1)
    out, value = {}, -1
    for item in (x.strip() for x in body.split(",") if x.strip()):
        name, _, given = (p.strip() for p in item.partition("="))
        value = int(given) if given else value + 1
        out[name] = value
    return out


def test_the_layouts_of_the_slave_and_of_the_loader_agree():
    header = (LOADER / "swarm_fmu_native.h").read_text()
    loader = (LOADER / "swarm_fmu_loader.c").read_text()
    kinds = _enum(header, "NATIVE_NONE")
    assert kinds["NATIVE_DYNAMICS"] == fast.NATIVE_DYNAMICS and kinds["NATIVE_REFERENCE"] == fast.NATIVE_REFERENCE
    x_dyn, x_ref = _enum(header, "DYN_X_JINV"), _enum(header, "REF_X_SUBSTEPS")
    assert {k: v for k, v in x_dyn.items() if k != "DYN_XS"} == {k: getattr(fast, k) for k in x_dyn if k != "DYN_XS"}
    assert x_ref["REF_X_SUBSTEPS"] == fast.REF_X_SUBSTEPS
    for cls, kind, offs, xs in ((SatelliteDynamics, "DYNAMICS", "DYN_J", x_dyn["DYN_XS"]),
                                (AttitudeReference, "REFERENCE", "REF_AMP", x_ref["REF_XS"])):
        names = list(_enum(header, offs))[:-1]
        assert fast.NATIVE_SIZES[kinds["NATIVE_" + kind]] == (len(names), xs)
        widths = re.search(r"\[NATIVE_" + kind + r"\] = \{\w+, \w+, \{([\d, ]+)\}", loader).group(1)
        widths = [int(w) for w in widths.split(",")]
        m = cls(instance_name="x")
        assert m._fast_mode & fast.FAST_NATIVE and list(m._ctl[-len(names) - 1:]) == [cls.native_step, *m.native_offsets()]
        names_by_vr = {vr: v.name for vr, v in m.vars.items()}
        for vr, w in zip(m.native_offsets(), widths, strict=True):     # each offset starts one vector of w Reals
            base = names_by_vr[vr].split("[")[0]
            assert [names_by_vr[vr + k] for k in range(w)] == ([f"{base}[{k + 1}]" for k in range(w)] if w > 1 else [base])


def test_a_model_that_overrides_its_step_gets_no_native_step():
    class Tweaked(SatelliteDynamics):
        def step(self, t, h):
            return super().step(t, 2 * h)

    m = Tweaked(instance_name="x")
    assert not m._fast_mode & fast.FAST_NATIVE
    assert len(m._ctl) == fast.HDR + 2 * m._ctl[1]             # no native block for the loader
