"""Rigid-body attitude dynamics with MRP kinematics and a fixed-step RK4.

    J omega_dot = -omega x J omega + u + d        (body frame B, N m, kg m^2, rad/s)
    sigma_dot   = G(sigma) omega                  (sigma = sigma_BN)

The torque u + d is held constant over a step (sampled-data control). After every RK4
substep the MRP is switched to its shadow set when |sigma| > 1 (Schaub & Junkins), so the
parameters stay bounded and away from the 360 deg singularity.
"""
import math
from typing import NamedTuple

from .linalg3 import Mat3, Vec3, inverse, matvec, dot, transpose
from .mrp import dcm


class Body(NamedTuple):
    """Inertia J (kg m^2, body frame) and its inverse, precomputed once."""
    J: Mat3
    Jinv: Mat3

    @classmethod
    def from_inertia(cls, J) -> "Body":
        J = tuple(tuple(float(x) for x in row) for row in J)
        return cls(J, inverse(J))


def derivatives(body: Body, sigma, omega, torque):
    """(sigma_dot, omega_dot) for the total body torque `torque` (N m)."""
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = body.J
    (i11, i12, i13), (i21, i22, i23), (i31, i32, i33) = body.Jinv
    s1, s2, s3 = sigma
    w1, w2, w3 = omega
    h1 = j11 * w1 + j12 * w2 + j13 * w3
    h2 = j21 * w1 + j22 * w2 + j23 * w3
    h3 = j31 * w1 + j32 * w2 + j33 * w3
    r1 = torque[0] - (w2 * h3 - w3 * h2)
    r2 = torque[1] - (w3 * h1 - w1 * h3)
    r3 = torque[2] - (w1 * h2 - w2 * h1)
    n2 = s1 * s1 + s2 * s2 + s3 * s3
    sw = s1 * w1 + s2 * w2 + s3 * w3
    c = 1.0 - n2
    return ((0.25 * (c * w1 + 2.0 * (s2 * w3 - s3 * w2) + 2.0 * s1 * sw),
             0.25 * (c * w2 + 2.0 * (s3 * w1 - s1 * w3) + 2.0 * s2 * sw),
             0.25 * (c * w3 + 2.0 * (s1 * w2 - s2 * w1) + 2.0 * s3 * sw)),
            (i11 * r1 + i12 * r2 + i13 * r3,
             i21 * r1 + i22 * r2 + i23 * r3,
             i31 * r1 + i32 * r2 + i33 * r3))


def rk4_step(body: Body, sigma, omega, torque, h: float):
    """One classical RK4 step of length h with constant torque; returns (sigma, omega) unswitched."""
    s1, s2, s3 = sigma
    w1, w2, w3 = omega
    hh = 0.5 * h
    (a1, a2, a3), (b1, b2, b3) = derivatives(body, sigma, omega, torque)
    (c1, c2, c3), (d1, d2, d3) = derivatives(body, (s1 + hh * a1, s2 + hh * a2, s3 + hh * a3),
                                   (w1 + hh * b1, w2 + hh * b2, w3 + hh * b3), torque)
    (e1, e2, e3), (g1, g2, g3) = derivatives(body, (s1 + hh * c1, s2 + hh * c2, s3 + hh * c3),
                                   (w1 + hh * d1, w2 + hh * d2, w3 + hh * d3), torque)
    (p1, p2, p3), (q1, q2, q3) = derivatives(body, (s1 + h * e1, s2 + h * e2, s3 + h * e3),
                                   (w1 + h * g1, w2 + h * g2, w3 + h * g3), torque)
    h6 = h / 6.0
    return ((s1 + h6 * (a1 + 2.0 * (c1 + e1) + p1), s2 + h6 * (a2 + 2.0 * (c2 + e2) + p2),
             s3 + h6 * (a3 + 2.0 * (c3 + e3) + p3)),
            (w1 + h6 * (b1 + 2.0 * (d1 + g1) + q1), w2 + h6 * (b2 + 2.0 * (d2 + g2) + q2),
             w3 + h6 * (b3 + 2.0 * (d3 + g3) + q3)))


def switch_to_shadow(sigma):
    """(sigma', switched): the shadow set -sigma/|sigma|^2 when |sigma| > 1."""
    n2 = sigma[0] * sigma[0] + sigma[1] * sigma[1] + sigma[2] * sigma[2]
    if n2 > 1.0:
        return (-sigma[0] / n2, -sigma[1] / n2, -sigma[2] / n2), True
    return sigma, False


def propagate(body: Body, sigma, omega, torque, h: float, substeps=1):
    """Advance (sigma, omega) by h in `substeps` RK4 steps; returns (sigma, omega, n_switches)."""
    dt = h / substeps
    switches = 0
    for _ in range(substeps):
        sigma, omega = rk4_step(body, sigma, omega, torque, dt)
        sigma, sw = switch_to_shadow(sigma)
        switches += sw
    return sigma, omega, switches


def finite(sigma, omega) -> bool:
    """False once the motion diverged (a non-finite attitude or rate): both engines stop there."""
    return math.isfinite(sigma[0] + sigma[1] + sigma[2] + omega[0] + omega[1] + omega[2])


def kinetic_energy(body: Body, omega) -> float:
    """T = 1/2 omega^T J omega (J)."""
    return 0.5 * dot(omega, matvec(body.J, omega))


def inertial_momentum(body: Body, sigma, omega) -> Vec3:
    """Angular momentum in N components, C_BN^T J omega (N m s)."""
    return matvec(transpose(dcm(sigma)), matvec(body.J, omega))
