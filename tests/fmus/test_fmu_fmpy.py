"""Stage 2: the built FMUs through fmpy: validation, equality with the core, independence,
state rollback, and a deliberately failing parameter set."""
import math

import pytest
from pathlib import Path
from fmpy.validation import validate_fmu

from swarm_fmu.core import rigid_body, reference, control
from swarm_fmu.core.sliding import Manifold
from swarm_fmu_runner.fmi import Fmu, Instance, FmuError

J0 = ((10.0, 0.0, 4.0), (0.0, 15.0, 0.0), (4.0, 0.0, 20.0))
AMP, PER, PHA = (0.1, 0.1, -0.1), (40.0, 50.0, 60.0), (0.0, math.pi / 2, 0.0)
V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
H = 0.01


def flat(name, m):
    return {f"{name}[{i + 1}]": x for i, x in enumerate(v for row in m for v in row)}


def vec(name, v):
    return dict(zip(V3(name), v))


def make_loop(dirs, tag, sigma0, omega0, scale=0.3, u_max=1.0):
    fm = {k: Fmu(d) for k, d in dirs.items()}
    J = tuple(tuple((1 + scale) * x for x in row) for row in J0)
    ref = Instance(fm["AttitudeReference"], f"ref{tag}")
    dyn = Instance(fm["SatelliteDynamics"], f"dyn{tag}")
    ctl = Instance(fm["AttitudeController"], f"ctl{tag}")
    for inst in (ref, dyn, ctl):
        inst.setup(0.0)
    ref.set_parameters({**vec("amplitude", AMP), **vec("period", PER), **vec("phase", PHA),
                        **vec("sigma0", (-0.5, -0.4, 0.3))})
    dyn.set_parameters({**flat("J", J), **vec("sigma0", sigma0), **vec("omega0", omega0),
                        **vec("disturbance_B", (0.12, -0.16, 0.12))})
    ctl.set_parameters({**flat("J0", J0), "a": 0.6, "b": 0.8, "alpha": 5 / 7, "d0": 0.02867, "u_max": u_max})
    for inst in (ref, dyn, ctl):
        inst.exit_initialization()
    return ref, dyn, ctl


def run_fmu(ref, dyn, ctl, n, k0=0):
    rref = ref.real_reader(V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R"))
    rdyn = dyn.real_reader(V3("sigma_BN") + V3("omega_BN_B"))
    wctl = ctl.real_writer(V3("sigma_BN") + V3("omega_BN_B") + V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R"))
    rctl = ctl.real_reader(V3("torque_B") + V3("s"))
    wdyn = dyn.real_writer(V3("torque_B"))
    steps = [i.stepper() for i in (ref, dyn, ctl)]
    trace = []
    for k in range(k0, k0 + n):
        t = k * H
        x = rdyn()
        wctl(x + rref())
        out = rctl()
        wdyn(out[:3])
        trace.append(x + out)
        for st in steps:
            st(t, H)
    return trace


def run_core(n, sigma0, omega0, scale=0.3, u_max=1.0):
    J = tuple(tuple((1 + scale) * x for x in row) for row in J0)
    body = rigid_body.Body.from_inertia(J)
    motion = reference.ReferenceMotion(AMP, PER, PHA)
    p = control.ControlParams(J0, Manifold("fsm", 0.6, 0.8, 5 / 7, 1e-4), 0.02867, u_max, 0.0)
    s, w, sd = sigma0, omega0, (-0.5, -0.4, 0.3)
    trace = []
    for k in range(n):
        t = k * H
        wd, wdd = (motion.omega(t), motion.omega_dot(t)) if k == 0 else (motion.omega(tp + H), motion.omega_dot(tp + H))
        tr = control.tracking(p, s, w, sd, wd, wdd)
        _, u = control.torque(p, tr, 0.0, (0.0, 0.0, 0.0), 0.0)
        trace.append(list(s) + list(w) + list(u) + list(tr.s))
        sd, _ = reference.propagate(motion, sd, t, H)
        s, w, _ = rigid_body.propagate(body, s, w, tuple(u[i] + (0.12, -0.16, 0.12)[i] for i in range(3)), H)
        tp = t
    return trace


def test_fmpy_validation_is_clean(fmu_dirs):
    paths, _ = fmu_dirs
    for name, p in paths.items():
        assert validate_fmu(str(p)) == [], name


def test_closed_loop_through_fmpy_equals_core(fmu_dirs):
    _, dirs = fmu_dirs
    loop = make_loop(dirs, "A", (0.2, 0.2, -0.2), (0.45, -0.43, 0.77))
    fmu = run_fmu(*loop, 300)
    core = run_core(300, (0.2, 0.2, -0.2), (0.45, -0.43, 0.77))
    worst = max(abs(a - b) for ra, rb in zip(fmu, core) for a, b in zip(ra, rb))
    assert worst <= 1e-12
    assert max(abs(x) for row in fmu for x in row[6:9]) == pytest.approx(1.0)   # it saturates
    for inst in loop:
        inst.terminate_and_free()


def test_four_instances_of_each_stay_independent(fmu_dirs):
    _, dirs = fmu_dirs
    inits = [((0.2, 0.2, -0.2), (0.45, -0.43, 0.77)), ((0.3, 0.2, 0.3), (0.52, -0.26, 0.33)),
             ((-0.2, 0.1, -0.1), (-0.26, 0.22, -0.13)), ((0.4, -0.2, 0.1), (-0.37, -0.19, -0.23))]
    loops = [make_loop(dirs, str(i), s, w, scale=0.1 * i) for i, (s, w) in enumerate(inits)]
    traces = [[] for _ in loops]
    for chunk in range(4):                 # interleave the four loops
        for i, loop in enumerate(loops):
            traces[i] += run_fmu(*loop, 25, k0=25 * chunk)
    for i, (s, w) in enumerate(inits):
        assert traces[i] == run_core(100, s, w, scale=0.1 * i)
    for loop in loops:
        for inst in loop:
            inst.terminate_and_free()


def test_state_rollback_gives_identical_outputs(fmu_dirs):
    _, dirs = fmu_dirs
    loop = make_loop(dirs, "R", (0.2, 0.2, -0.2), (0.45, -0.43, 0.77))
    run_fmu(*loop, 50)
    states = [inst.get_state() for inst in loop]
    first = run_fmu(*loop, 50, k0=50)
    for inst, st in zip(loop, states):
        inst.set_state(st)
    second = run_fmu(*loop, 50, k0=50)
    assert first == second
    for inst, st in zip(loop, states):
        inst.free_state(st)
        inst.terminate_and_free()


def test_failing_parameters_give_an_error_status_and_the_process_survives(fmu_dirs):
    _, dirs = fmu_dirs
    if not any((Path(dirs["SatelliteDynamics"]) / "binaries" / "linux64").glob("*_pythonfmu.so")):
        pytest.skip("built without the native loader: pythonfmu's binary alone returns fmi2OK here")
    dyn = Instance(Fmu(dirs["SatelliteDynamics"]), "bad")
    dyn.setup(0.0)
    dyn.set_parameters({**flat("J", ((10, 0, 0), (0, 10, 0), (0, 0, 30)))})   # violates the triangle inequality
    with pytest.raises(FmuError) as err:   # fmi2Error, passed on by the native loader
        dyn.exit_initialization()
    assert err.value.instance == "bad" and err.value.status == 3
    assert err.value.function == "fmi2ExitInitializationMode"
    assert "triangle inequality" in str(err.value)
    assert not dyn.fatal
    dyn.terminate_and_free()               # safe: the instance did not go fatal
    ok = make_loop(dirs, "after", (0.2, 0.2, -0.2), (0.45, -0.43, 0.77))
    assert len(run_fmu(*ok, 5)) == 5       # the process and other instances carry on
    for inst in ok:
        inst.terminate_and_free()
