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


def propagate(motion: ReferenceMotion, sigma, t: float, h: float, substeps: int = 1):
    """Advance sigma_RN from t to t + h; returns (sigma, n_switches)."""
    dt = h / substeps
    switches = 0
    for n in range(substeps):
        t0 = t + n * dt
        s = sigma
        k1 = G_times(s, motion.omega(t0))
        k2 = G_times(tuple(s[i] + 0.5 * dt * k1[i] for i in range(3)), motion.omega(t0 + 0.5 * dt))
        k3 = G_times(tuple(s[i] + 0.5 * dt * k2[i] for i in range(3)), motion.omega(t0 + 0.5 * dt))
        k4 = G_times(tuple(s[i] + dt * k3[i] for i in range(3)), motion.omega(t0 + dt))
        sigma = tuple(s[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(3))
        sigma, sw = switch_to_shadow(sigma)
        switches += sw
    return sigma, switches
