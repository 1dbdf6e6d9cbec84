"""Sliding manifolds of the paper (eq. 7 and the LSM/TSM it is compared with, Remark 7).

    FSM: s = sigma_dot + a sigma + b sig(sigma)^alpha     (the paper's fast terminal manifold)
    LSM: s = sigma_dot + a sigma
    TSM: s = sigma_dot + b sig(sigma)^alpha

sig(x)^alpha = sgn(x)|x|^alpha has an unbounded derivative at x = 0 (Remark 6). Inside |x| < eps
it is replaced by the C1 patch r1 x + r2 x|x|, r1 = (2 - alpha) eps^(alpha-1),
r2 = (alpha - 1) eps^(alpha-2), whose derivative r1 + 2 r2 |x| is used in Q, so s and its
derivative stay consistent (a reading: docs/model.md, "Sliding manifolds").
"""
import math
from typing import NamedTuple

KINDS = ("fsm", "lsm", "tsm")


class Manifold(NamedTuple):
    kind: str       # fsm | lsm | tsm
    a: float        # linear gain (fsm, lsm), 1/s
    b: float        # terminal gain (fsm, tsm)
    alpha: float    # terminal exponent, 0.5 < alpha < 1
    eps: float      # patch radius for sig(x)^alpha

    @property
    def lin(self) -> float:
        """The coefficient of the linear term (0 for TSM)."""
        return 0.0 if self.kind == "tsm" else self.a

    @property
    def term(self) -> float:
        """The coefficient of the terminal term (0 for LSM)."""
        return 0.0 if self.kind == "lsm" else self.b


def sig(x: float, alpha: float, eps: float) -> float:
    """sgn(x)|x|^alpha, C1-patched inside |x| < eps."""
    ax = abs(x)
    if ax >= eps:
        return math.copysign(ax ** alpha, x)
    r1 = (2.0 - alpha) * eps ** (alpha - 1.0)
    r2 = (alpha - 1.0) * eps ** (alpha - 2.0)
    return r1 * x + r2 * x * ax


def dsig(x: float, alpha: float, eps: float) -> float:
    """d/dx of sig(x)^alpha as patched: alpha |x|^(alpha-1), or r1 + 2 r2 |x| inside eps."""
    ax = abs(x)
    if ax >= eps:
        return alpha * ax ** (alpha - 1.0)
    r1 = (2.0 - alpha) * eps ** (alpha - 1.0)
    r2 = (alpha - 1.0) * eps ** (alpha - 2.0)
    return r1 + 2.0 * r2 * ax


def sig_dsig(x: float, alpha: float, eps: float):
    """(sig(x)^alpha, its derivative) in one go, as patched (the controller's hot path)."""
    ax = abs(x)
    if ax >= eps:
        p = ax ** (alpha - 1.0)
        return (p * x, alpha * p)
    r1 = (2.0 - alpha) * eps ** (alpha - 1.0)
    r2 = (alpha - 1.0) * eps ** (alpha - 2.0)
    return (r1 * x + r2 * x * ax, r1 + 2.0 * r2 * ax)


def surface(m: Manifold, sigma, sigma_dot):
    """s = sigma_dot + lin sigma + term sig(sigma)^alpha (3-vector)."""
    lin, term, al, ep = m.lin, m.term, m.alpha, m.eps
    return tuple(sigma_dot[k] + lin * sigma[k] + term * sig(sigma[k], al, ep) for k in range(3))


def surface_rate_terms(m: Manifold, sigma, sigma_dot):
    """lin sigma_dot + term dsig(sigma) sigma_dot: the part of s_dot that is not G omega_dot + G_dot omega."""
    lin, term, al, ep = m.lin, m.term, m.alpha, m.eps
    return tuple((lin + term * dsig(sigma[k], al, ep)) * sigma_dot[k] for k in range(3))


def scalar_surface_rhs(m: Manifold, x: float) -> float:
    """x_dot on the manifold s = 0 for a scalar x: -(lin x + term sig(x)^alpha) (Remark 7)."""
    return -(m.lin * x + m.term * sig(x, m.alpha, m.eps))
