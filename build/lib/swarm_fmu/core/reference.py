"""The reference (desired) attitude motion: omega_d,k(t) = A_k cos(t/P_k + phi_k), sigma_d integrated.

omega_d is expressed in the reference frame R (the paper's D); sigma_RN is integrated with the
same RK4 as the satellites (with omega_d evaluated at the stage times) and kept in the short set.
"""
import math
from typing import NamedTuple

from .linalg3 import Vec3
from .mrp import G_times
from .rigid_body import switch_to_shadow


class ReferenceMotion(NamedTuple):
    amplitude: Vec3   # rad/s
    period: Vec3      # s
    phase: Vec3       # rad

    def omega(self, t: float) -> Vec3:
        a, p, f = self.amplitude, self.period, self.phase
        return (a[0] * math.cos(t / p[0] + f[0]),
                a[1] * math.cos(t / p[1] + f[1]),
                a[2] * math.cos(t / p[2] + f[2]))

    def omega_dot(self, t: float) -> Vec3:
        a, p, f = self.amplitude, self.period, self.phase
        return (-a[0] / p[0] * math.sin(t / p[0] + f[0]),
                -a[1] / p[1] * math.sin(t / p[1] + f[1]),
                -a[2] / p[2] * math.sin(t / p[2] + f[2]))

    def omega_max(self) -> float:
        """Bound on |omega_d| (rad/s)."""
        return math.sqrt(sum(x * x for x in self.amplitude))

    def omega_dot_max(self) -> float:
        """Bound on |omega_dot_d| (rad/s^2)."""
        return math.sqrt(sum((a / p) ** 2 for a, p in zip(self.amplitude, self.period)))


def propagate(motion: ReferenceMotion, sigma, t: float, h: float, substeps=1):
    """Advance sigma_RN from t to t + h; returns (sigma, n_switches)."""
    dt = h / substeps
    switches = 0
    hh = 0.5 * dt
    h6 = dt / 6.0
    for n in range(substeps):
        t0 = t + n * dt
        s1, s2, s3 = sigma
        a1, a2, a3 = G_times(sigma, motion.omega(t0))
        wm = motion.omega(t0 + 0.5 * dt)
        b1, b2, b3 = G_times((s1 + hh * a1, s2 + hh * a2, s3 + hh * a3), wm)
        c1, c2, c3 = G_times((s1 + hh * b1, s2 + hh * b2, s3 + hh * b3), wm)
        d1, d2, d3 = G_times((s1 + dt * c1, s2 + dt * c2, s3 + dt * c3), motion.omega(t0 + dt))
        sigma = (s1 + h6 * (a1 + 2.0 * (b1 + c1) + d1), s2 + h6 * (a2 + 2.0 * (b2 + c2) + d2),
                 s3 + h6 * (a3 + 2.0 * (b3 + c3) + d3))
        sigma, sw = switch_to_shadow(sigma)
        switches += sw
    return sigma, switches
