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


#: per native kind, the first and the last variable of each span of value references it takes
SPANS = {"DYNAMICS": [("J[1]", "J[9]"), ("torque_B[1]", "torque_B[3]"), ("actuator_fail_time",) * 2,
                      ("actuator_stuck_B[1]", "actuator_stuck_B[3]"), ("torque_bias_B[1]", "torque_bias_B[3]"),
                      ("disturbance_B[1]", "disturbance_B[3]"), ("sigma_BN[1]", "sigma_BN[3]"),
                      ("omega_BN_B[1]", "omega_BN_B[3]"), ("torque_applied_B[1]", "torque_applied_B[3]")],
         "REFERENCE": [("amplitude[1]", "amplitude[3]"), ("period[1]", "period[3]"), ("phase[1]", "phase[3]"),
                       ("sigma_RN[1]", "sigma_RN[3]"), ("omega_RN_R[1]", "omega_RN_R[3]"),
                       ("omega_dot_RN_R[1]", "omega_dot_RN_R[3]")],
         "CONTROLLER": [("sigma_BN[1]", "omega_dot_RN_R[3]"), ("coord_K", "coord_Phi"), ("J0[1]", "J0[9]"),
                        ("alpha",) * 2, ("eps",) * 2, ("d0",) * 2, ("u_max",) * 2, ("boundary_layer",) * 2,
                        ("s[1]", "theta_err_deg"), ("torque_cmd_B[1]", "torque_B[3]")]}


def test_the_layouts_of_the_slave_and_of_the_loader_agree():
    from swarm_fmu_fmus.swarm_fmu_controller import AttitudeController
    header = (LOADER / "swarm_fmu_native.h").read_text()
    loader = (LOADER / "swarm_fmu_loader.c").read_text()
    kinds = _enum(header, "NATIVE_NONE")
    xs = {"DYNAMICS": _enum(header, "DYN_X_JINV"), "REFERENCE": _enum(header, "REF_X_SUBSTEPS"),
          "CONTROLLER": _enum(header, "CTL_X_LIN")}
    for kind, cls, offs in (("DYNAMICS", SatelliteDynamics, "DYN_J"), ("REFERENCE", AttitudeReference, "REF_AMP"),
                            ("CONTROLLER", AttitudeController, "CTL_IN")):
        assert kinds["NATIVE_" + kind] == getattr(fast, "NATIVE_" + kind) == cls.native_step
        *x_names, size = xs[kind]
        assert {k: xs[kind][k] for k in x_names} == {k: getattr(fast, k) for k in x_names}   # the slots of x
        names = list(_enum(header, offs))[:-1]
        assert fast.NATIVE_SIZES[cls.native_step] == (len(names), xs[kind][size])
        widths = re.search(r"\[NATIVE_" + kind + r"\] = \{\w+, \w+, \w+, \{([\d, ]+)\}", loader).group(1)
        widths = [int(w) for w in widths.split(",")]
        m = cls(instance_name="x")
        assert m._fast_mode & fast.FAST_NATIVE and list(m._ctl[-len(names) - 1:]) == [cls.native_step, *m.native_offsets()]
        name = {vr: v.name for vr, v in m.vars.items()}
        spans = [(name[vr], name[vr + w - 1]) for vr, w in zip(m.native_offsets(), widths, strict=True)]
        assert spans == SPANS[kind]
        assert all(vr + k in m._reals for vr, w in zip(m.native_offsets(), widths) for k in range(w))


def test_a_model_that_overrides_its_step_gets_no_native_step():
    class Tweaked(SatelliteDynamics):
        def step(self, t, h):
            return super().step(t, 2 * h)

    m = Tweaked(instance_name="x")
    assert not m._fast_mode & fast.FAST_NATIVE
    assert len(m._ctl) == fast.HDR + 2 * m._ctl[1]             # no native block for the loader


# ---- the controller's native refresh ----------------------------------------------------------
CTL_DRIVE = r'''
m = Inst("AttitudeController", "x")
m.fmu.setupExperiment(startTime=0.0)
m.fmu.enterInitializationMode()
P = CASE["params"]
reals = {k: v for k, v in P.items() if isinstance(v, float)}
assert m.set(list(reals), list(reals.values())) == 0
for k, v in P.items():
    if isinstance(v, bool):
        m.fmu.setBoolean([m.vr[k]], [v])
    elif isinstance(v, int):
        m.fmu.setInteger([m.vr[k]], [v])
m.fmu.exitInitializationMode()
rows = []
for k, (state, coord) in enumerate(zip(CASE["states"], CASE["coords"])):
    assert m.set(STATE, state) == 0
    if CASE["read_before_step"]:
        row = m.get(V3("s"))[1]                      # stage 1 alone, before the coordination inputs
        assert m.set(COORD, coord) == 0
        row += m.get(V3("torque_B") + V3("torque_cmd_B"))[1] + m.get(CASE["outputs"])[1]
        assert m.step(k * 0.01, 0.01) == 0
    else:                                            # a master that reads only after the step
        assert m.set(COORD, coord) == 0
        assert m.step(k * 0.01, 0.01) == 0
        row = m.get(V3("s") + V3("torque_B") + V3("torque_cmd_B") + CASE["outputs"])[1]
    rows.append([x.hex() for x in row])
out = {"rows": rows, "stats": m.stats(), "log": LOG}
'''
CTL_OUTPUTS = [f"{v}[{k}]" for v in ("sigma_BR", "omega_BR_B") for k in (1, 2, 3)] + ["theta_err_deg"]
STATE_NAMES = [f"{v}[{k}]" for v in ("sigma_BN", "omega_BN_B", "sigma_RN", "omega_RN_R", "omega_dot_RN_R")
               for k in (1, 2, 3)]
COORD_NAMES = ["coord_K", "coord_S[1]", "coord_S[2]", "coord_S[3]", "coord_Phi"]


def _pow_sensitive(count):
    """MRP components b in (0, 1) for which (1 + b*b) ** 2 (libm's pow) is not (1 + b*b) * (1 + b*b)."""
    rng = np.random.default_rng(0)
    out = []
    while len(out) < count:
        b = float(rng.uniform(0.05, 0.95))
        x = 1.0 + b * b
        if x ** 2.0 != x * x:
            out.append(b)
    return out


POW_SENSITIVE = _pow_sensitive(4)


def controller_case(seed, steps, kind, read_before_step=True, **params):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    J0 = q @ np.diag(rng.uniform(2.0, 4.0, 3)) @ q.T
    states = np.concatenate([rng.uniform(-0.9, 0.9, (steps, 3)), rng.normal(0, 0.3, (steps, 3)),
                             rng.uniform(-0.9, 0.9, (steps, 3)), rng.normal(0, 0.05, (steps, 6))], axis=1).tolist()
    coords = np.concatenate([rng.uniform(0, 20, (steps, 1)), rng.normal(0, 0.05, (steps, 3)),
                             rng.uniform(0, 0.01, (steps, 1))], axis=1).tolist()
    r = np.array(states[2][6:9])
    states[1][0:3] = (r + rng.normal(0, 3e-5, 3)).tolist()           # |sigma_BR| < eps: the C1 patch of sig()
    states[1][6:9] = r.tolist()
    states[2][0:3] = (-r / (r @ r)).tolist()                          # the shadow set of sigma_RN: den = 0
    states[3][0:3] = [0.0, -0.0, 0.0]
    states[4][0] = 1e200                                              # beyond the native domain: Python's
    for k, b1 in zip(range(5, 9), POW_SENSITIVE):                     # sigma_BR = sigma_BN: dcm's (1 + n2) ** 2
        states[k][0:3], states[k][6:9] = [b1, 0.0, 0.0], [0.0, 0.0, 0.0]
    p = {**{f"J0[{k + 1}]": float(x) for k, x in enumerate(J0.ravel())}, "manifold_kind": kind, **params}
    return {"params": p, "states": states, "coords": coords, "outputs": CTL_OUTPUTS,
            "read_before_step": read_before_step}


def controller_oracle(case):
    from swarm_fmu_fmus.swarm_fmu_controller import AttitudeController
    m = AttitudeController(instance_name="x")
    assert not m.shared
    vr = {v.name: k for k, v in m.vars.items()}
    m.setup_experiment(0.0)
    m.enter_initialization_mode()
    for k, v in case["params"].items():
        setter = m.set_boolean if isinstance(v, bool) else m.set_integer if isinstance(v, int) else m.set_real
        setter([vr[k]], [v])
    m.exit_initialization_mode()
    names = [f"{v}[{k}]" for v in ("s", "torque_B", "torque_cmd_B") for k in (1, 2, 3)] + case["outputs"]
    rows = []
    for k, (state, coord) in enumerate(zip(case["states"], case["coords"])):
        m.set_real([vr[n] for n in STATE_NAMES], state)
        m.set_real([vr[n] for n in COORD_NAMES], coord)
        rows.append([x.hex() for x in m.get_real([vr[n] for n in names])])
        assert m.do_step(k * 0.01, 0.01)
    return rows


CTL_CASES = {"fsm, read before the step": controller_case(11, 200, 1),
             "fsm, read after the step, no torque limit": controller_case(12, 150, 1, False, limit_torque=False),
             "lsm, boundary layer, tight limit": controller_case(13, 150, 2, boundary_layer=0.05, u_max=0.02),
             "tsm, read after the step": controller_case(14, 150, 3, False, d0=0.1)}


@pytest.mark.parametrize("name", list(CTL_CASES))
def test_the_controllers_native_refresh_gives_the_python_laws_floats_bit_for_bit(loader_dirs, name):
    case = CTL_CASES[name]
    m = run(loader_dirs, case, code=CTL_DRIVE)
    rows = controller_oracle(case)
    assert m["log"] == [] and len(m["rows"]) == len(rows) == len(case["states"])
    first = next((k for k, (a, b) in enumerate(zip(m["rows"], rows)) if a != b), None)
    assert first is None, f"step {first}: native {m['rows'][first]} != Python {rows[first]}"
    n, st = len(rows), m["stats"]
    if case["read_before_step"]:     # step 4's 1e200 went to Python twice (s, then the torque)
        assert (st["get_fwd"], st["get_fast"], st["step_fwd"], st["step_fast"]) == (2, 3 * n - 2, 0, n)
    else:                            # its doStep went to Python; every get after a doStep is fresh
        assert (st["get_fwd"], st["get_fast"], st["step_fwd"], st["step_fast"]) == (0, n, 1, n - 1)
