"""The control law: the closed-form reaching law on the nominal model, saturation, inertia checks."""
import math

import numpy as np
import pytest

from swarm_fmu.core import rigid_body as rb, reference as refm, mrp
from swarm_fmu.core.control import ControlParams, tracking, torque, default_d0
from swarm_fmu.core.inertia import inertia_problems
from swarm_fmu.core.sliding import Manifold, sig, dsig

J0 = ((10.0, 0.0, 4.0), (0.0, 15.0, 0.0), (4.0, 0.0, 20.0))
REF = refm.ReferenceMotion((0.1, 0.1, -0.1), (40.0, 50.0, 60.0), (0.0, math.pi / 2, 0.0))
FSM = Manifold("fsm", 0.6, 0.8, 5 / 7, 1e-4)


def params(manifold=FSM, d0=0.05, u_max=None, bl=0.0):
    return ControlParams(J0, manifold, d0, u_max, bl)


def closed_loop(p, t_end, h, sigma=(0.2, 0.2, -0.2), omega=(0.05, -0.03, 0.07)):
    """Nominal plant (J = J0), no disturbance, no coordination; records s at every step."""
    body = rb.Body.from_inertia(J0)
    sd = (-0.5, -0.4, 0.3)
    out = []
    for k in range(round(t_end / h)):
        t = k * h
        tr = tracking(p, sigma, omega, sd, REF.omega(t), REF.omega_dot(t))
        _, u = torque(p, tr, 0.0, (0.0, 0.0, 0.0), 0.0)
        out.append((t, tr))
        sigma, omega, _ = rb.propagate(body, sigma, omega, u, h)
        sd, _ = refm.propagate(REF, sd, t, h)
    return out


def test_omega_d_of_the_paper():
    t = 13.7
    assert REF.omega(t) == pytest.approx((0.1 * math.cos(t / 40), -0.1 * math.sin(t / 50), -0.1 * math.cos(t / 60)))


@pytest.mark.parametrize("kind", ["fsm", "lsm", "tsm"])
def test_sliding_variable_follows_the_reaching_law_closed_form(kind):
    # On the exact nominal model the law gives s_dot = -d0 sgn(s): |s_k| falls linearly at rate d0.
    d0, h = 0.05, 1e-3
    p = params(Manifold(kind, 0.6, 0.8, 5 / 7, 1e-4), d0=d0)
    run = closed_loop(p, 1.5, h)
    s0 = np.array(run[0][1].s)
    assert np.all(np.abs(s0) > 0.08)                        # starts well off the manifold
    worst = 0.0
    for t, tr in run:
        expected = np.sign(s0) * np.maximum(np.abs(s0) - d0 * t, 0.0)
        worst = max(worst, np.max(np.abs(np.array(tr.s) - expected)))
    assert worst < 2 * d0 * h                               # sampled-data error is O(d0 h)


def test_sliding_motion_converges_after_reaching():
    run = closed_loop(params(d0=0.05), 40.0, 0.01)
    theta = [tr.theta_deg for _, tr in run]
    assert theta[0] > 30
    assert theta[-1] < 0.05
    assert max(abs(x) for x in run[-1][1].s) < 2 * 0.05 * 0.01 * 10


def test_saturation_clips_each_component_and_keeps_the_command():
    p = params(u_max=0.1)
    tr = tracking(p, (0.2, 0.2, -0.2), (0.45, -0.43, 0.77), (-0.5, -0.4, 0.3), REF.omega(0), REF.omega_dot(0))
    u_cmd, u = torque(p, tr, 18.0, (0.0, 0.0, 0.0), 0.0)
    assert max(abs(x) for x in u_cmd) > 0.1
    for c, x in zip(u_cmd, u):
        assert x == pytest.approx(max(-0.1, min(0.1, c)))


def test_coordination_term_is_minus_P0_times_the_network_sums():
    p = params()
    tr = tracking(p, (0.2, 0.2, -0.2), (0.45, -0.43, 0.77), (-0.5, -0.4, 0.3), REF.omega(0), REF.omega_dot(0))
    base, _ = torque(p, tr, 0.0, (0, 0, 0), 0.0)
    K, S, Phi = 18.0, (0.3, -0.2, 0.1), 0.07
    full, _ = torque(p, tr, K, S, Phi)
    sgn = np.sign(tr.s)
    v = K * np.array(tr.s) - np.array(S) + Phi * sgn
    expected = -np.array(J0) @ np.array(mrp.Ginv_times(tr.sigma_e, tuple(v)))
    np.testing.assert_allclose(np.array(full) - np.array(base), expected, atol=1e-12)


def test_boundary_layer_replaces_sgn_with_saturation():
    p_exact, p_bl = params(), params(bl=10.0)
    tr = tracking(p_exact, (0.2, 0.2, -0.2), (0.45, -0.43, 0.77), (-0.5, -0.4, 0.3), REF.omega(0), REF.omega_dot(0))
    u0, _ = torque(p_exact, tr, 0, (0, 0, 0), 0)
    u1, _ = torque(p_bl, tr, 0, (0, 0, 0), 0)
    v = p_exact.d0 * (np.array(tr.s) / 10.0 - np.sign(tr.s))
    np.testing.assert_allclose(np.array(u1) - np.array(u0), -np.array(J0) @ np.array(mrp.Ginv_times(tr.sigma_e, tuple(v))), atol=1e-13)


def test_sig_patch_is_c1_at_eps():
    al, ep = 5 / 7, 1e-4
    for x in (ep, -ep):
        inside = x * (1 - 1e-12)
        assert sig(inside, al, ep) == pytest.approx(sig(x, al, ep), rel=1e-9)
        assert dsig(inside, al, ep) == pytest.approx(dsig(x, al, ep), rel=1e-9)
    assert sig(0.0, al, ep) == 0.0
    # the derivative agrees with a finite difference everywhere
    for x in (-3e-4, -5e-5, 1e-6, 7e-5, 2e-3, 0.5):
        d = 1e-9 * max(abs(x), 1e-5)
        fd = (sig(x + d, al, ep) - sig(x - d, al, ep)) / (2 * d)
        assert dsig(x, al, ep) == pytest.approx(fd, rel=1e-5)


def test_default_d0_for_the_paper_example():
    J0s = [J0, ((12, 1, 0.5), (1, 14, 3), (0.5, 3, 22)), ((15, 0.8, 2), (0.8, 19, 1), (2, 1, 21)),
           ((13, 0.4, 0), (0.4, 14, 0.8), (0, 0.8, 18))]
    scale = [0.3, 0.4, 0.25, 0.35]
    dist = [(0.12, -0.16, 0.12), (0.14, -0.12, 0.17), (0.11, -0.08, 0.12), (0.09, -0.15, 0.1)]
    got = [default_d0(j, [[s * x for x in r] for r in j], d, REF.omega_max(), REF.omega_dot_max())
           for j, s, d in zip(J0s, scale, dist)]
    np.testing.assert_allclose(got, [0.02867, 0.02623, 0.01371, 0.01843], atol=5e-6)


def test_inertia_problems():
    assert inertia_problems(J0) == []
    assert "symmetric" in inertia_problems(((10, 1, 0), (0, 10, 0), (0, 0, 10)))[0]
    assert "positive definite" in inertia_problems(((10, 0, 0), (0, -1, 0), (0, 0, 10)))[0]
    assert "triangle" in inertia_problems(((1, 0, 0), (0, 1, 0), (0, 0, 3)))[0]
