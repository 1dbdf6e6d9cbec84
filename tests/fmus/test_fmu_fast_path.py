"""The native loader's fast path (fmus/loader/swarm_fmu_loader.c, "The fast path"): fmi2GetReal,
fmi2SetReal (and the controller's fmi2DoStep) served in C from the buffer the Python slave shares
with the loader, exactly as the slave would answer them, everything else through pythonfmu. (The
native steps and the controller's native refresh, which compute in C: tests/fmus/test_native_step.py.)

Each test drives the built FMUs with raw ctypes calls in a subprocess (a crash fails the test,
not pytest) and reads the loader's counters (swarm_fmu_loader_stats): which calls were served in
C, which went to Python. The values are checked against the slave classes run in this process.
"""
import importlib.util
import json
import math
from pathlib import Path

import pytest

from swarm_fmu_fmus.swarm_fmu_controller import AttitudeController
from swarm_fmu_fmus.swarm_fmu_wheels import ReactionWheels

OK, ERROR = 0, 3

HOST = importlib.util.spec_from_file_location("loader_host", Path(__file__).with_name("loader_host.py"))
host = importlib.util.module_from_spec(HOST)
HOST.loader.exec_module(host)
run, bits = host.run, host.bits


V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
STATE_A = [0.1, -0.2, 0.3, 0.01, 0.02, -0.03, -0.5, -0.4, 0.3, 0.1, 0.0, -0.1, 0.0, -0.002, 0.0]
STATE_B = [1 / 3, -0.0, 5e-324, 0.45, -0.43, 0.77, 0.2, 0.1, -0.7, 1e-300, -1e-17, 0.05, 0.3, 0.0, -0.25]
COORD = [18.0, 0.01, -0.02, 0.03, 0.004]


def controller(state, coord=None):
    """The slave class in this process, default parameters: (s, torque_B) after these inputs."""
    c = AttitudeController(instance_name="c")
    assert not c.shared                            # made in-process: no loader, every call in Python
    c.setup_experiment(0.0)
    c.enter_initialization_mode()
    c.exit_initialization_mode()
    c.set_real(list(range(c.vr_in, c.vr_in + 15)), state)
    if coord is not None:
        c.set_real(list(range(c.vr_coord, c.vr_coord + 5)), coord)
    return c.get_real(list(range(c.vr_s, c.vr_s + 3))), c.get_real(list(range(c.vr_u, c.vr_u + 3)))


def test_the_fast_path_is_taken_and_far_below_the_pythonfmu_path(loader_dirs):
    """Per call, a fast getReal/setReal of 6 Reals costs well under the same call through pythonfmu
    (the same FMU, in a state where the loader forwards it), measured here as a ratio."""
    m = run(loader_dirs, r'''
ref = Inst("AttitudeReference", "ref")
names = V3("sigma_RN") + V3("omega_RN_R")
vr, v, n = ref.arrays(names)
N, fast, slow = 5000, [], []
def timed(f, *args):
    t0 = time.perf_counter()
    for _ in range(N):
        f(*args)
    return (time.perf_counter() - t0) / N
for _ in range(5):                         # interleaved: StepComplete (fast), Terminated (pythonfmu)
    ref.start()
    fast.append(timed(ref._get, ref.c, vr, n, v))
    ref.fmu.terminate()
    slow.append(timed(ref._get, ref.c, vr, n, v))
    ref.fmu.reset()
out["get"] = [sorted(fast)[2], sorted(slow)[2]]
out["ref"] = ref.stats()
ctl = Inst("AttitudeController", "ctl")
vr, v, n = ctl.arrays(COORD[:4] + ["coord_Phi", "sigma_BN[1]"], [1.0, 2.0, 3.0, 4.0, 5.0, 0.1])
fast, slow = [], []
for _ in range(5):                         # Initialization Mode: through pythonfmu; StepComplete: fast
    ctl.fmu.setupExperiment(startTime=0.0)
    ctl.fmu.enterInitializationMode()
    slow.append(timed(ctl._set, ctl.c, vr, n, v))
    ctl.fmu.exitInitializationMode()
    fast.append(timed(ctl._set, ctl.c, vr, n, v))
    ctl.fmu.reset()
out["set"] = [sorted(fast)[2], sorted(slow)[2]]
out["ctl"] = ctl.stats()
out["log"] = LOG
''', timeout=300)
    assert m["log"] == []
    assert m["ref"]["registered"] == 2 and m["ctl"]["registered"] == 2       # re-registered at each reset
    assert m["ref"]["get_fast"] == 5 * 5000 and m["ref"]["get_fwd"] == 5 * 5000
    assert m["ctl"]["set_fast"] == 5 * 5000 and m["ctl"]["set_fwd"] == 5 * 5000
    for kind in ("get", "set"):
        fast, slow = m[kind]
        assert fast < 0.5 * slow, f"{kind}: fast path {fast * 1e6:.2f} µs vs pythonfmu {slow * 1e6:.2f} µs"


def test_the_engine_pattern_never_enters_python(loader_dirs):
    """One satellite-step as the FMU engine does it: the state set (C), s read (C: stage 1, the
    native refresh), the coordination set (C), the torque read (C: stage 2), doStep (C), the
    dynamics' torque set (C) and doStep (C: its native step)."""
    m = run(loader_dirs, r'''
ctl, dyn = Inst("AttitudeController", "ctl").start(), Inst("SatelliteDynamics", "dyn").start()
for k in range(10):
    st, x = dyn.get(V3("sigma_BN") + V3("omega_BN_B"))
    assert st == 0
    assert ctl.set(STATE, x + [-0.5, -0.4, 0.3, 0.1, 0.0, -0.1, 0.0, -0.002, 0.0]) == 0
    assert ctl.get(V3("s"))[0] == 0
    assert ctl.get(V3("s"))[0] == 0                      # fresh now: served in C
    assert ctl.set(COORD, [18.0, 0.01, -0.02, 0.03, 0.004]) == 0
    st, u = ctl.get(V3("torque_B"))
    assert st == 0 and dyn.set(V3("torque_B"), u) == 0
    assert dyn.step(k * 0.01, 0.01) == 0 and ctl.step(k * 0.01, 0.01) == 0
out = {"ctl": ctl.stats(), "dyn": dyn.stats(), "log": LOG}
''')
    assert m["log"] == []
    assert m["ctl"] == {"registered": 2, "get_fast": 30, "set_fast": 20, "step_fast": 10,
                        "get_fwd": 0, "set_fwd": 0, "step_fwd": 0}
    assert m["dyn"] == {"registered": 2, "get_fast": 10, "set_fast": 10, "step_fast": 10,
                        "get_fwd": 0, "set_fwd": 0, "step_fwd": 0}


def test_values_set_through_the_fast_path_are_what_the_slave_sees(loader_dirs):
    m = run(loader_dirs, r'''
ctl = Inst("AttitudeController", "ctl").start()
out["status"] = [ctl.set(STATE, %r), ctl.set(COORD, %r)]
out["s"], out["u"] = ctl.get(V3("s"))[1], ctl.get(V3("torque_B"))[1]
out["inputs"] = ctl.get(STATE + COORD)[1]
assert ctl.set(["coord_Phi", "coord_K"], [float("nan"), float("-inf")]) == 0    # inputs take any double
state = ctl.fmu.getFMUstate()
seen = json.loads(bytes(ctl.fmu.serializeFMUstate(state)).decode())["r"]      # the slave's own self.r
out["seen"] = [seen[ctl.vr[n]] for n in STATE + COORD]
out["stats"], out["log"] = ctl.stats(), LOG
''' % (STATE_B, COORD))
    assert m["status"] == [OK, OK] and m["log"] == [] and m["stats"]["set_fast"] == 3
    s, u = controller(STATE_B, COORD)
    assert bits(m["s"]) == bits(s) and bits(m["u"]) == bits(u)
    assert bits(m["inputs"]) == bits(STATE_B + COORD)
    expected = STATE_B + [-math.inf] + COORD[1:4] + [math.nan]
    assert bits(m["seen"]) == bits(expected)


def test_a_get_after_a_set_of_a_feedthrough_input_is_recomputed(loader_dirs):
    m = run(loader_dirs, r'''
ctl = Inst("AttitudeController", "ctl").start()
res = []
for state in (%r, %r):
    ctl.set(STATE, state)
    res.append([ctl.get(V3("s"))[1], ctl.get(V3("torque_B"))[1]])
ctl.set(COORD, %r)                                       # stage 2 only: s stays, the torque follows
res.append([ctl.get(V3("s"))[1], ctl.get(V3("torque_B"))[1]])
out["ctl"] = res
dyn = Inst("SatelliteDynamics", "dyn").start({"torque_bias_B[1]": 0.01})
out["applied"] = []
for u in ([0.1, 0.2, 0.3], [-0.5, 0.0, 0.25]):
    dyn.set(V3("torque_B"), u)
    out["applied"].append(dyn.get(V3("torque_applied_B"))[1])
whl = Inst("ReactionWheels", "whl").start()
out["wheels"] = []
for u in ([0.1, 0.2, 0.3], [-0.5, 0.0, 0.25]):
    whl.set(V3("torque_cmd_B") + V3("omega_BN_B"), u + [0.01, 0.02, 0.03])
    out["wheels"].append(whl.get(V3("torque_B") + V3("h_dot_B") + V3("saturation"))[1])
assert whl.step(0.0, 0.01) == 0
out["h"] = whl.get(V3("h_B"))[1]
out["stats"] = [ctl.stats(), dyn.stats(), whl.stats()]
out["log"] = LOG
''' % (STATE_A, STATE_B, COORD))
    assert m["log"] == []
    (s_a, u_a), (s_b, u_b), (s_c, u_c) = m["ctl"]
    assert [s_a, u_a] == list(controller(STATE_A))
    assert [s_b, u_b] == list(controller(STATE_B))
    assert s_c == s_b and u_c == controller(STATE_B, COORD)[1] != u_b
    assert m["applied"] == [[0.1 + 0.01, 0.2, 0.3], [-0.5 + 0.01, 0.0, 0.25]]
    w = ReactionWheels(instance_name="w")
    w.setup_experiment(0.0)
    w.enter_initialization_mode()
    w.exit_initialization_mode()
    for u, got in zip(([0.1, 0.2, 0.3], [-0.5, 0.0, 0.25]), m["wheels"]):
        w.set_real(list(range(w.vr_u, w.vr_u + 6)), u + [0.01, 0.02, 0.03])
        assert got == w.get_real(list(range(w.vr_tau, w.vr_tau + 3)) + list(range(w.vr_hdot, w.vr_sat + 3)))
    w.do_step(0.0, 0.01)
    assert m["h"] == w.get_real(list(range(w.vr_h, w.vr_h + 3)))
    ctl, *others = m["stats"]                  # the controller's stages computed in C (its native refresh)
    assert ctl["registered"] == 2 and ctl["set_fast"] == 3 and (ctl["get_fast"], ctl["get_fwd"]) == (6, 0)
    for st in others:
        assert st["registered"] == 2 and st["set_fast"] >= 2 and st["get_fwd"] >= 2


def test_a_set_on_an_output_or_a_parameter_in_step_complete_is_still_refused(loader_dirs):
    m = run(loader_dirs, r'''
res = []
for names, values in (([ "torque_B[2]"], [5.0]), (["a"], [0.7]), (["coord_K", "s[1]"], [9.0, 1.0])):
    ctl = Inst("AttitudeController", "ctl").start()
    n0 = len(LOG)
    st = ctl.set(names, values)
    res.append({"status": st, "log": LOG[n0:], "after": ctl.get(["coord_K", "torque_B[2]", "a"]),
                "stats": ctl.stats()})
    ctl.free()
out["res"] = res
''')
    needles = [["ctl: fmi2SetReal: torque_B[2] is an output: only inputs and parameters can be set"],
               ["ctl: fmi2SetReal: a is a fixed parameter: it can be set only before fmi2ExitInitializationMode"],
               ["ctl: fmi2SetReal: s[1] is an output"]]
    for r, messages in zip(m["res"], needles):
        assert r["status"] == ERROR and [s for s, _ in r["log"]] == [ERROR], r
        assert all(x in r["log"][0][1] for x in messages), r["log"]
        assert r["after"] == [OK, [0.0, 0.0, 0.6]]                  # nothing stored; gets in Error: Python
        assert r["stats"]["set_fast"] == 0 and r["stats"]["set_fwd"] == 1 and r["stats"]["get_fwd"] == 1


def test_fmu_state_save_restore_and_reset_keep_the_fast_path_right(loader_dirs):
    m = run(loader_dirs, r'''
ctl = Inst("AttitudeController", "ctl").start()
ctl.set(STATE, %r)
ctl.set(COORD, %r)
saved = ctl.fmu.getFMUstate()
blob = ctl.fmu.serializeFMUstate(saved)
a = ctl.get(V3("s") + V3("torque_B"))[1]
ctl.set(STATE, %r)
b = ctl.get(V3("s") + V3("torque_B"))[1]
ctl.fmu.setFMUstate(saved)
a2 = ctl.get(V3("s") + V3("torque_B"))[1]
a3 = ctl.get(V3("s") + V3("torque_B"))[1]
ctl.set(STATE, %r)
b2 = ctl.get(V3("s") + V3("torque_B"))[1]
ctl.fmu.setFMUstate(ctl.fmu.deSerializeFMUstate(blob))
a4 = ctl.get(STATE + V3("s") + V3("torque_B"))[1]
out["ctl"] = [a, b, a2, a3, b2, a4]
out["ctl_stats"] = ctl.stats()
ctl.fmu.reset()
out["after_reset"] = ctl.stats()["registered"]
ctl.start()
out["reset"] = [ctl.get(STATE + V3("s"))[1], ctl.stats()]
dyn = Inst("SatelliteDynamics", "dyn").start({"omega0[1]": 0.3})
dyn.set(V3("torque_B"), [0.1, 0.0, 0.0])
dyn.step(0.0, 0.01)
saved = dyn.fmu.getFMUstate()
dyn.set(V3("torque_B"), [0.2, 0.0, 0.0])               # stale torque_applied_B: computed at the get
x1 = dyn.get(V3("omega_BN_B") + V3("torque_applied_B"))[1]
dyn.step(0.01, 0.01)
dyn.fmu.setFMUstate(saved)
dyn.set(V3("torque_B"), [0.2, 0.0, 0.0])
x2 = dyn.get(V3("omega_BN_B") + V3("torque_applied_B"))[1]
out["dyn"] = [x1, x2, dyn.stats()]
out["log"] = LOG
''' % (STATE_A, COORD, STATE_B, STATE_B))
    assert m["log"] == []
    a, b, a2, a3, b2, a4 = m["ctl"]
    assert a == [*controller(STATE_A, COORD)[0], *controller(STATE_A, COORD)[1]] and a != b
    assert a2 == a3 == a and b2 == b and a4 == STATE_A + a
    assert m["ctl_stats"]["registered"] == 2 and m["ctl_stats"]["get_fast"] >= 2
    assert m["after_reset"] == 2
    values, st = m["reset"]
    assert values == [0.0] * 18 and st["registered"] == 2
    x1, x2, st = m["dyn"]
    assert x1 == x2 and x1[3:] == [0.2, 0.0, 0.0] and st["registered"] == 2


def test_instances_and_fmus_in_one_process_do_not_share_buffers(loader_dirs):
    m = run(loader_dirs, r'''
c1, c2 = Inst("AttitudeController", "c1").start(), Inst("AttitudeController", "c2").start()
d1 = Inst("SatelliteDynamics", "d1").start()
r1 = Inst("AttitudeReference", "r1").start({"sigma0[1]": 0.25})
c1.set(STATE, %r)
c2.set(STATE, %r)
d1.set(V3("torque_B"), [0.5, 0.6, 0.7])
res = [c1.get(STATE + V3("s"))[1], c2.get(STATE + V3("s"))[1], d1.get(V3("torque_B"))[1],
       r1.get(V3("sigma_RN"))[1]]
c1.free()                                              # the other instances keep theirs
res.append(c2.get(V3("s"))[1])
c3 = Inst("AttitudeController", "c3").start()
res.append(c3.get(STATE + V3("s"))[1])
out["res"], out["stats"] = res, [c2.stats(), c3.stats(), d1.stats(), r1.stats()]
out["log"] = LOG
''' % (STATE_A, STATE_B))
    assert m["log"] == []
    c1, c2, d1, r1, c2_again, c3 = m["res"]
    assert c1 == STATE_A + controller(STATE_A)[0]
    assert c2 == STATE_B + controller(STATE_B)[0] and c2_again == c2[15:]
    assert d1 == [0.5, 0.6, 0.7] and r1 == [0.25, 0.0, 0.0]
    assert c3 == [0.0] * 18
    assert all(st["registered"] == 2 and st["get_fast"] >= 1 for st in m["stats"])


def test_a_state_of_another_fmu_is_refused_not_fatal(loader_dirs):
    m = run(loader_dirs, r'''
ref, ctl = Inst("AttitudeReference", "ref").start(), Inst("AttitudeController", "ctl").start()
blob = ref.fmu.serializeFMUstate(ref.fmu.getFMUstate())
n0 = len(LOG)
try:
    ctl.fmu.setFMUstate(ctl.fmu.deSerializeFMUstate(blob))
    out["status"] = 0
except Exception as e:
    out["status"] = getattr(e, "status", repr(e))
out["log"], out["stats"] = LOG[n0:], ctl.stats()
''')
    assert m["status"] == ERROR and len(m["log"]) == 1 and "not a state of this FMU" in m["log"][0][1]
    assert m["stats"]["registered"] == 2


def test_null_arrays_bad_value_references_and_stray_registrations_never_crash(loader_dirs):
    m = run(loader_dirs, r'''
dyn = Inst("SatelliteDynamics", "dyn").start()
res = []
def call(f, vr, n, v):
    n0 = len(LOG)
    res.append([f(dyn.c, vr, n, v), [s for s, _ in LOG[n0:]]])
vr, v, n = dyn.arrays(V3("sigma_BN"))
call(dyn._get, None, 3, v)
call(dyn._get, vr, 3, None)
call(dyn._set, None, 3, v)
call(dyn._get, vr, 0, None)                             # n = 0: fine, with or without arrays
call(dyn._set, vr, 0, None)
out["status"] = res
out["registered"] = dyn.stats()["registered"]
fake = (c_double * 4)()
ctl = (c_uint * 12)(0x53574650, 4, 3, 0)
reg = fn(dyn.lib, "swarm_fmu_loader_register", c_void_p, c_void_p, c_uint)
out["stray"] = reg(ctypes.addressof(fake), ctypes.addressof(ctl), 4)   # not while instantiating: refused
out["unknown"] = [dyn.get([4294967295]), dyn.get([len(dyn.vr)]), dyn.get([len(dyn.vr) + 1000])]
out["stats"] = dyn.stats()
''')
    assert m["status"] == [[ERROR, [ERROR]], [ERROR, [ERROR]], [ERROR, [ERROR]], [OK, []], [OK, []]]
    assert m["registered"] == 2 and m["stray"] == 0
    first, *later = m["unknown"]
    assert first[0] == ERROR and all(s == ERROR for s, _ in later)
    assert m["stats"]["get_fast"] == 0
