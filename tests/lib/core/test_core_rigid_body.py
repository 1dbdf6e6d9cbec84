"""Rigid body: invariants of torque-free motion and the order of the RK4 integrator."""
import math

import numpy as np
import pytest

from swarm_fmu.core import rigid_body as rb
from swarm_fmu.core.linalg3 import norm

J = ((10.0, 1.0, 0.5), (1.0, 15.0, 2.0), (0.5, 2.0, 20.0))   # asymmetric, off-diagonal terms
BODY = rb.Body.from_inertia(J)
ZERO = (0.0, 0.0, 0.0)


def run(sigma, omega, h, t_end, torque=ZERO):
    n = round(t_end / h)
    switches = 0
    for _ in range(n):
        sigma, omega, sw = rb.propagate(BODY, sigma, omega, torque, h)
        switches += sw
    return sigma, omega, switches


def test_torque_free_energy_and_momentum_conserved_over_1000_s():
    sigma0, omega0 = (0.1, -0.2, 0.3), (0.2, -0.15, 0.25)
    T0 = rb.kinetic_energy(BODY, omega0)
    H0 = rb.inertial_momentum(BODY, sigma0, omega0)
    sigma, omega, switches = run(sigma0, omega0, 0.01, 1000.0)
    assert switches > 10                                   # it tumbles through many shadow switches
    assert abs(rb.kinetic_energy(BODY, omega) - T0) / T0 <= 1e-8
    H = rb.inertial_momentum(BODY, sigma, omega)
    assert norm(tuple(H[i] - H0[i] for i in range(3))) / norm(H0) <= 1e-8


def test_rk4_global_error_ratio_is_fourth_order():
    sigma0, omega0 = (0.1, -0.2, 0.3), (0.6, -0.45, 0.75)
    ref = np.concatenate(run(sigma0, omega0, 0.1 / 32, 10.0)[:2])
    e1 = np.linalg.norm(np.concatenate(run(sigma0, omega0, 0.1, 10.0)[:2]) - ref)
    e2 = np.linalg.norm(np.concatenate(run(sigma0, omega0, 0.05, 10.0)[:2]) - ref)
    assert 14.0 <= e1 / e2 <= 18.0


def test_constant_torque_spin_up_about_a_principal_axis():
    body = rb.Body.from_inertia(((10.0, 0, 0), (0, 15.0, 0), (0, 0, 20.0)))
    sigma, omega = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for _ in range(100):
        sigma, omega, _ = rb.propagate(body, sigma, omega, (0.0, 0.0, 2.0), 0.01)
    # omega_z = (u/J) t, angle = u t^2 / (2 J): closed form at t = 1 s
    assert omega[2] == pytest.approx(0.1, rel=1e-12)
    assert 4 * math.atan(sigma[2]) == pytest.approx(0.05, rel=1e-10)


def test_substeps_equal_smaller_steps():
    a = rb.propagate(BODY, (0.1, 0.2, 0.3), (0.3, 0.2, 0.1), (0.1, 0, 0), 0.02, substeps=4)
    s, w = (0.1, 0.2, 0.3), (0.3, 0.2, 0.1)
    for _ in range(4):
        s, w, _ = rb.propagate(BODY, s, w, (0.1, 0, 0), 0.005)
    np.testing.assert_allclose(a[0], s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a[1], w, rtol=0, atol=1e-15)
