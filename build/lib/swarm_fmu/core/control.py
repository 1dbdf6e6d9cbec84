"""The fast terminal sliding-mode coordination law of the paper (eqs. 11-13, robust form 30-31).

    u_i   = u_i^t + u_i^c
    u_i^t = -R0_i - P0_i (Q_i + d0_i sgn(s_i))
    u_i^c = -P0_i (K_i s_i - S_i + Phi_i sgn(s_i))

with the network's per-receiver sums K_i = sum_j k^i_ij, S_i = sum_j k^j_ij s_j(t - T_ij) and
Phi_i = sum_j k^s_ij |s_j(t - T_ij)|^(1/2), so the controller does not depend on the swarm size.
P0 = J0 G(sigma_e)^-1 uses the nominal inertia J0 (the controller does not know dJ);
R0 = -omega x J0 omega - J0 (M_e omega_dot_d - omega_e x M_e omega_d);
Q  = G_dot(sigma_e) omega_e + a sigma_e_dot + b alpha diag(|sigma_e|^(alpha-1)) sigma_e_dot.
The commanded torque is clipped per component to |u_k| <= u_max.

The law is split in two stages because s_i is needed by the neighbours *before* the torque:
`tracking()` depends only on the own state and the reference (gives s_i at t_k), `torque()` adds
the coordination inputs.
"""
import math
from typing import NamedTuple, Optional

from .linalg3 import Mat3, Vec3, sym_eigvals, norm
from .mrp import relative, dcm, G_times, Ginv_times, Gdot_times, principal_angle
from .sliding import Manifold, sig_dsig


class ControlParams(NamedTuple):
    J0: Mat3                  # nominal inertia, kg m^2
    manifold: Manifold
    d0: float                 # switching gain, rad/s^2 (per axis, same on all three)
    u_max: Optional[float]    # N m per axis; None = no limit
    boundary_layer: float     # 0 = exact sgn; > 0 = sat(s / boundary_layer)


class Tracking(NamedTuple):
    """Everything at t_k that does not depend on the neighbours."""
    sigma_e: Vec3       # MRP of B relative to the reference R, short set
    omega_e: Vec3       # rad/s, body frame
    s: Vec3             # sliding variable, 1/s
    feedforward: Vec3   # -R0, N m
    q: Vec3             # Q, rad/s^2
    theta_deg: float    # principal error angle, deg


def tracking(p: ControlParams, sigma, omega, sigma_d, omega_d, omega_dot_d) -> Tracking:
    """Error, sliding variable and the own-state terms of the law at one instant."""
    se = relative(sigma, sigma_d)
    me = dcm(se)
    wd_b = (me[0][0] * omega_d[0] + me[0][1] * omega_d[1] + me[0][2] * omega_d[2],
            me[1][0] * omega_d[0] + me[1][1] * omega_d[1] + me[1][2] * omega_d[2],
            me[2][0] * omega_d[0] + me[2][1] * omega_d[1] + me[2][2] * omega_d[2])
    wdd_b = (me[0][0] * omega_dot_d[0] + me[0][1] * omega_dot_d[1] + me[0][2] * omega_dot_d[2],
             me[1][0] * omega_dot_d[0] + me[1][1] * omega_dot_d[1] + me[1][2] * omega_dot_d[2],
             me[2][0] * omega_dot_d[0] + me[2][1] * omega_dot_d[1] + me[2][2] * omega_dot_d[2])
    we = (omega[0] - wd_b[0], omega[1] - wd_b[1], omega[2] - wd_b[2])
    sed = G_times(se, we)
    m = p.manifold
    lin, term, al, ep = m.lin, m.term, m.alpha, m.eps
    if term:
        g1, d1 = sig_dsig(se[0], al, ep)
        g2, d2 = sig_dsig(se[1], al, ep)
        g3, d3 = sig_dsig(se[2], al, ep)
    else:
        g1 = g2 = g3 = d1 = d2 = d3 = 0.0
    s = (sed[0] + lin * se[0] + term * g1, sed[1] + lin * se[1] + term * g2, sed[2] + lin * se[2] + term * g3)
    gd = Gdot_times(se, sed, we)
    q = (gd[0] + (lin + term * d1) * sed[0], gd[1] + (lin + term * d2) * sed[1], gd[2] + (lin + term * d3) * sed[2])
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = p.J0
    w1, w2, w3 = omega
    h1 = j11 * w1 + j12 * w2 + j13 * w3
    h2 = j21 * w1 + j22 * w2 + j23 * w3
    h3 = j31 * w1 + j32 * w2 + j33 * w3
    # acc = M_e omega_dot_d - omega_e x M_e omega_d  (the reference's contribution to omega_e_dot)
    e1, e2, e3 = we
    b1, b2, b3 = wd_b
    c1 = wdd_b[0] - (e2 * b3 - e3 * b2)
    c2 = wdd_b[1] - (e3 * b1 - e1 * b3)
    c3 = wdd_b[2] - (e1 * b2 - e2 * b1)
    # -R0 = omega x J0 omega + J0 acc
    ff = ((w2 * h3 - w3 * h2) + j11 * c1 + j12 * c2 + j13 * c3,
          (w3 * h1 - w1 * h3) + j21 * c1 + j22 * c2 + j23 * c3,
          (w1 * h2 - w2 * h1) + j31 * c1 + j32 * c2 + j33 * c3)
    return Tracking(se, we, s, ff, q, math.degrees(principal_angle(se)))


def _switch(x: float, width: float) -> float:
    if width > 0.0:
        y = x / width
        return 1.0 if y > 1.0 else (-1.0 if y < -1.0 else y)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def torque(p: ControlParams, tr: Tracking, K: float, S, Phi: float):
    """(u_cmd, u): commanded torque and the torque after per-axis saturation (N m)."""
    s1, s2, s3 = tr.s
    q1, q2, q3 = tr.q
    g = p.d0 + Phi
    bl = p.boundary_layer
    v = (q1 + g * _switch(s1, bl) + K * s1 - S[0],
         q2 + g * _switch(s2, bl) + K * s2 - S[1],
         q3 + g * _switch(s3, bl) + K * s3 - S[2])
    x1, x2, x3 = Ginv_times(tr.sigma_e, v)
    (j11, j12, j13), (j21, j22, j23), (j31, j32, j33) = p.J0
    f1, f2, f3 = tr.feedforward
    u_cmd = (f1 - (j11 * x1 + j12 * x2 + j13 * x3),
             f2 - (j21 * x1 + j22 * x2 + j23 * x3),
             f3 - (j31 * x1 + j32 * x2 + j33 * x3))
    um = p.u_max
    if um is None:
        return u_cmd, u_cmd
    c1, c2, c3 = u_cmd
    u = (um if c1 > um else (-um if c1 < -um else c1),
         um if c2 > um else (-um if c2 < -um else c2),
         um if c3 > um else (-um if c3 < -um else c3))
    return u_cmd, u


def default_d0(J0, dJ, disturbance, omega_d_max: float, omega_dot_d_max: float,
               sigma_bar: float = 1.0) -> float:
    """The `d0: auto` reading: a scalar switching gain that dominates the lumped uncertainty.

    See docs/model.md, "Switching gain d0".

    d0 = ((1 + sigma_bar^2)/4) (sqrt(3) nu + |dJ| (omega_d,max^2 + omega_dot_d,max)) / lambda_min(J0)
    with nu = max_k |d_k|, |dJ| the largest eigenvalue magnitude of dJ, sigma_bar = 1 (short set).
    """
    nu = max(abs(float(x)) for x in disturbance)
    dj = max(abs(x) for x in sym_eigvals(dJ))
    lam = sym_eigvals(J0)[0]
    return ((1.0 + sigma_bar ** 2) / 4.0) * (math.sqrt(3.0) * nu
                                            + dj * (omega_d_max ** 2 + omega_dot_d_max)) / lam
