"""Stage 1: the slave classes called directly (no FMI), against the core."""
import math

import pytest

from swarm_fmu.core import rigid_body, reference, control
from swarm_fmu.core.sliding import Manifold
from swarm_fmu_fmus.swarm_fmu_dynamics import SatelliteDynamics
from swarm_fmu_fmus.swarm_fmu_controller import AttitudeController
from swarm_fmu_fmus.swarm_fmu_reference import AttitudeReference

J = ((10.0, 0.0, 4.0), (0.0, 15.0, 0.0), (4.0, 0.0, 20.0))


def set_named(slave, values):
    """The FMI sequence up to Initialization Mode, then the values through the variables' setters."""
    slave.setup_experiment(0.0)
    slave.enter_initialization_mode()
    by_name = {v.name: v for v in slave.vars.values()}
    for name, x in values.items():
        by_name[name].setter(x)


def flat(m):
    return {f"J[{i + 1}]": x for i, x in enumerate(v for row in m for v in row)}


def test_dynamics_slave_matches_core():
    dyn = SatelliteDynamics(instance_name="d")
    set_named(dyn, {**flat(J), "sigma0[1]": 0.2, "sigma0[2]": 0.2, "sigma0[3]": -0.2,
                    "omega0[1]": 0.45, "omega0[2]": -0.43, "omega0[3]": 0.77, "disturbance_B[1]": 0.12})
    dyn.substeps = 3
    dyn.exit_initialization_mode()
    assert dyn.invalid is None
    dyn.set_real(list(range(dyn.vr_u, dyn.vr_u + 3)), [0.1, -0.2, 0.3])
    assert dyn.do_step(0.0, 0.01)
    s, w, _ = rigid_body.propagate(rigid_body.Body.from_inertia(J), (0.2, 0.2, -0.2), (0.45, -0.43, 0.77),
                                   (0.22, -0.2, 0.3), 0.01, 3)
    assert dyn.get_real(list(range(dyn.vr_sigma, dyn.vr_sigma + 3))) == list(s)
    assert dyn.get_real(list(range(dyn.vr_omega, dyn.vr_omega + 3))) == list(w)


@pytest.mark.parametrize("params,needle", [
    ({"J[2]": 1.0}, "J: not symmetric"),
    ({"J[1]": -10.0}, "J: not positive definite"),
    ({"J[1]": 1.0, "J[3]": 0.0, "J[7]": 0.0, "J[5]": 1.0, "J[9]": 30.0}, "J: principal moments"),
])
def test_dynamics_refuses_bad_inertia_and_names_it(params, needle):
    dyn = SatelliteDynamics(instance_name="d")
    set_named(dyn, {**flat(J), **params})
    dyn.exit_initialization_mode()
    assert needle in dyn.invalid
    assert dyn.do_step(0.0, 0.01) is False
    assert any(needle in m.msg for m in dyn.log_queue)


@pytest.mark.parametrize("name,value,needle", [("alpha", 1.0, "alpha"), ("alpha", 0.5, "alpha"),
                                               ("a", 0.0, "a: must be > 0"), ("b", -1.0, "b: must be > 0"),
                                               ("u_max", 0.0, "u_max"), ("eps", 0.0, "eps")])
def test_controller_refuses_bad_parameters(name, value, needle):
    c = AttitudeController(instance_name="c")
    set_named(c, {**{f"J0[{i + 1}]": x for i, x in enumerate(v for row in J for v in row)}, name: value})
    c.exit_initialization_mode()
    assert needle in c.invalid
    assert c.do_step(0.0, 0.01) is False


def test_controller_feedthrough_s_before_coordination_and_torque_after():
    c = AttitudeController(instance_name="c")
    set_named(c, {f"J0[{i + 1}]": x for i, x in enumerate(v for row in J for v in row)})
    c.exit_initialization_mode()
    inputs = [0.2, 0.2, -0.2, 0.45, -0.43, 0.77, -0.5, -0.4, 0.3, 0.1, 0.0, -0.1, 0.0, -0.002, 0.0]
    c.set_real(list(range(c.vr_in, c.vr_in + 15)), inputs)
    s = c.get_real([c.vr_s, c.vr_s + 1, c.vr_s + 2])
    p = control.ControlParams(J, Manifold("fsm", 0.6, 0.8, 5 / 7, 1e-4), 0.02, 1.0, 0.0)
    tr = control.tracking(p, tuple(inputs[0:3]), tuple(inputs[3:6]), tuple(inputs[6:9]), tuple(inputs[9:12]),
                          tuple(inputs[12:15]))
    assert s == list(tr.s)
    c.set_real(list(range(c.vr_coord, c.vr_coord + 5)), [18.0, 0.1, 0.2, 0.3, 0.05])
    u = c.get_real([c.vr_ucmd, c.vr_ucmd + 1, c.vr_ucmd + 2])
    assert u == list(control.torque(p, tr, 18.0, (0.1, 0.2, 0.3), 0.05)[0])
    assert c.get_real([c.vr_s]) == [tr.s[0]]          # coordination inputs do not move s


def test_reference_slave_matches_core():
    ref = AttitudeReference(instance_name="r")
    set_named(ref, {"amplitude[1]": 0.1, "amplitude[2]": 0.1, "amplitude[3]": -0.1, "period[1]": 40.0,
                    "period[2]": 50.0, "period[3]": 60.0, "phase[2]": math.pi / 2, "sigma0[1]": -0.5,
                    "sigma0[2]": -0.4, "sigma0[3]": 0.3})
    ref.exit_initialization_mode()
    ref.do_step(0.0, 0.01)
    m = reference.ReferenceMotion((0.1, 0.1, -0.1), (40.0, 50.0, 60.0), (0.0, math.pi / 2, 0.0))
    s, _ = reference.propagate(m, (-0.5, -0.4, 0.3), 0.0, 0.01)
    assert ref.get_real(list(range(ref.vr_sigma, ref.vr_sigma + 3))) == list(s)
    assert ref.get_real(list(range(ref.vr_omega, ref.vr_omega + 3))) == list(m.omega(0.01))


def test_state_capture_includes_internal_state():
    dyn = SatelliteDynamics(instance_name="d")
    set_named(dyn, {**flat(J), "omega0[1]": 0.3})
    dyn.exit_initialization_mode()
    dyn.do_step(0.0, 0.1)
    snap = dyn._get_fmu_state()
    before = (dyn.sigma, dyn.omega)
    for k in range(5):
        dyn.do_step(0.1 * (k + 1), 0.1)
    dyn._set_fmu_state(dyn._fmu_state_from_bytes(dyn._fmu_state_to_bytes(snap)))   # through JSON
    assert (dyn.sigma, dyn.omega) == before
