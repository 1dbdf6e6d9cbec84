"""MRP algebra against scipy's Rotation (an independent implementation) and against identities."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from swarm_fmu.core import mrp

rng = np.random.default_rng(7)
ROTS = Rotation.random(200, random_state=11)

mrp_vec = st.tuples(*[st.floats(-3.0, 3.0, allow_nan=False)] * 3).filter(lambda s: 1e-6 < mrp.norm2(s) < 9.0)


def test_dcm_is_transpose_of_scipy_active_matrix():
    # scipy's matrix rotates vectors (active); C_BN maps N components to B components (passive).
    for r in ROTS:
        s = tuple(r.as_mrp())
        np.testing.assert_allclose(np.array(mrp.dcm(s)), r.as_matrix().T, atol=1e-13)


def test_round_trips_dcm_and_quaternion():
    for r in ROTS:
        s = tuple(r.as_mrp())                      # scipy returns the short set
        np.testing.assert_allclose(mrp.from_dcm(mrp.dcm(s)), s, atol=1e-12)
        np.testing.assert_allclose(mrp.from_quat(mrp.to_quat(s)), s, atol=1e-14)
        x, y, z, w = r.as_quat()                    # scipy: scalar last, same Euler parameters
        q = mrp.to_quat(s)
        sign = 1.0 if q[0] * w >= 0 else -1.0
        np.testing.assert_allclose(q, sign * np.array([w, x, y, z]), atol=1e-14)


def test_compose_matches_dcm_product_and_scipy():
    for r1, r2 in zip(ROTS[:100], ROTS[100:]):
        s_bn, s_fb = tuple(r1.as_mrp()), tuple(r2.as_mrp())
        s_fn = mrp.compose(s_bn, s_fb)
        assert mrp.norm2(s_fn) <= 1.0 + 1e-12
        np.testing.assert_allclose(np.array(mrp.dcm(s_fn)),
                                   np.array(mrp.dcm(s_fb)) @ np.array(mrp.dcm(s_bn)), atol=1e-12)
        # C_FN^T = R1 R2 in scipy's active convention: the rotation r1 * r2
        np.testing.assert_allclose(s_fn, (r1 * r2).as_mrp(), atol=1e-12)


def test_relative_is_compose_with_inverse():
    for r1, r2 in zip(ROTS[:100], ROTS[100:]):
        s_bn, s_rn = tuple(r1.as_mrp()), tuple(r2.as_mrp())
        s_br = mrp.relative(s_bn, s_rn)
        np.testing.assert_allclose(np.array(mrp.dcm(s_br)),
                                   np.array(mrp.dcm(s_bn)) @ np.array(mrp.dcm(s_rn)).T, atol=1e-12)
        np.testing.assert_allclose(s_br, mrp.compose(mrp.inverse(s_rn), s_bn), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(mrp_vec)
def test_compose_with_inverse_is_identity(s):
    np.testing.assert_allclose(mrp.compose(s, mrp.inverse(s)), (0, 0, 0), atol=1e-12)
    np.testing.assert_allclose(mrp.relative(s, s), (0, 0, 0), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(mrp_vec)
def test_shadow_set_is_the_same_rotation(s):
    sh = mrp.shadow(s)
    np.testing.assert_allclose(np.array(mrp.dcm(sh)), np.array(mrp.dcm(s)), atol=1e-11)
    np.testing.assert_allclose(mrp.shadow(sh), s, rtol=1e-12, atol=1e-12)
    assert mrp.principal_angle(s) == pytest.approx(mrp.principal_angle(sh), abs=1e-12)
    # relative attitude to the shadow of itself is still the identity (the 360 deg guard)
    np.testing.assert_allclose(mrp.relative(s, sh), (0, 0, 0), atol=1e-9)


def test_principal_angle_against_scipy_magnitude():
    for r in ROTS:
        assert mrp.principal_angle(tuple(r.as_mrp())) == pytest.approx(r.magnitude(), abs=1e-12)


def test_G_kinematics_match_dcm_kinematics():
    # C_dot = -[w x] C; sigma_dot = G(sigma) w must reproduce it to first order.
    for r in ROTS[:50]:
        s = np.array(r.as_mrp())
        w = rng.normal(size=3)
        dt = 1e-6
        sd = np.array(mrp.G_times(tuple(s), tuple(w)))
        c0 = np.array(mrp.dcm(tuple(s)))
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        c_fd = (np.array(mrp.dcm(tuple(s + dt * sd))) - np.array(mrp.dcm(tuple(s - dt * sd)))) / (2 * dt)
        np.testing.assert_allclose(c_fd, -wx @ c0, atol=1e-8)


def test_G_inverse_and_GtG_identity():
    for r in ROTS[:50]:
        s = tuple(r.as_mrp())
        G = np.array(mrp.G_matrix(s))
        n2 = mrp.norm2(s)
        np.testing.assert_allclose(G.T @ G, ((1 + n2) / 4) ** 2 * np.eye(3), atol=1e-14)
        v = tuple(rng.normal(size=3))
        np.testing.assert_allclose(mrp.G_times(s, mrp.Ginv_times(s, v)), v, atol=1e-13)


def test_Gdot_is_the_time_derivative_of_G():
    for r in ROTS[:50]:
        s = np.array(r.as_mrp())
        sd = rng.normal(size=3)
        w = tuple(rng.normal(size=3))
        dt = 1e-6
        fd = (np.array(mrp.G_times(tuple(s + dt * sd), w)) - np.array(mrp.G_times(tuple(s - dt * sd), w))) / (2 * dt)
        np.testing.assert_allclose(mrp.Gdot_times(tuple(s), tuple(sd), w), fd, atol=1e-8)


def test_shadow_of_a_long_rotation_is_short():
    s = (0.0, 0.0, math.tan(math.radians(216) / 4))    # 216 deg, like satellite 1 of the example
    assert mrp.norm2(s) > 1
    assert math.degrees(mrp.principal_angle(s)) == pytest.approx(144.0)
    assert mrp.norm2(mrp.short(s)) < 1
