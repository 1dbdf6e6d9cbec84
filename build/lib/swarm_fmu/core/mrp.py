"""Modified Rodrigues parameters (Schaub & Junkins conventions).

sigma = n tan(theta/4) describes frame B relative to frame N. The direction cosine matrix
C_BN = dcm(sigma_BN) maps N-frame components to B-frame components (passive). Quaternions are
scalar-first (q0, q1, q2, q3) with sigma = q_vec / (1 + q0).
"""
import math

from .linalg3 import Vec3, Mat3


def norm2(s) -> float:
    return s[0] * s[0] + s[1] * s[1] + s[2] * s[2]


def shadow(s) -> Vec3:
    """The shadow set -sigma/|sigma|^2: the same rotation, the other way round."""
    n2 = norm2(s)
    return (-s[0] / n2, -s[1] / n2, -s[2] / n2)


def short(s) -> Vec3:
    """The set with |sigma| <= 1 (principal rotation angle <= 180 deg)."""
    return shadow(s) if norm2(s) > 1.0 else (float(s[0]), float(s[1]), float(s[2]))


def principal_angle(s) -> float:
    """Principal rotation angle in radians, 4 atan(|sigma|), of the short set: in [0, pi]."""
    n = math.sqrt(norm2(s))
    if n > 1.0:
        n = 1.0 / n
    return 4.0 * math.atan(n)


def dcm(s) -> Mat3:
    """C_BN for sigma_BN: I + (8 [s x]^2 - 4 (1 - s^2) [s x]) / (1 + s^2)^2."""
    s1, s2, s3 = s
    n2 = s1 * s1 + s2 * s2 + s3 * s3
    d = (1.0 + n2) ** 2
    a = 4.0 * (1.0 - n2) / d
    b = 8.0 / d
    # [s x]^2 = s s^T - n2 I
    return ((1.0 + b * (s1 * s1 - n2), b * s1 * s2 + a * s3, b * s1 * s3 - a * s2),
            (b * s2 * s1 - a * s3, 1.0 + b * (s2 * s2 - n2), b * s2 * s3 + a * s1),
            (b * s3 * s1 + a * s2, b * s3 * s2 - a * s1, 1.0 + b * (s3 * s3 - n2)))


def from_dcm(c) -> Vec3:
    """Short-set MRP of a direction cosine matrix (via Sheppard's quaternion method)."""
    tr = c[0][0] + c[1][1] + c[2][2]
    cand = (tr, c[0][0], c[1][1], c[2][2])
    k = max(range(4), key=lambda i: cand[i])
    if k == 0:
        q0 = 0.5 * math.sqrt(1.0 + tr)
        q = (q0, (c[1][2] - c[2][1]) / (4 * q0), (c[2][0] - c[0][2]) / (4 * q0), (c[0][1] - c[1][0]) / (4 * q0))
    elif k == 1:
        q1 = 0.5 * math.sqrt(1.0 + 2 * c[0][0] - tr)
        q = ((c[1][2] - c[2][1]) / (4 * q1), q1, (c[0][1] + c[1][0]) / (4 * q1), (c[2][0] + c[0][2]) / (4 * q1))
    elif k == 2:
        q2 = 0.5 * math.sqrt(1.0 + 2 * c[1][1] - tr)
        q = ((c[2][0] - c[0][2]) / (4 * q2), (c[0][1] + c[1][0]) / (4 * q2), q2, (c[1][2] + c[2][1]) / (4 * q2))
    else:
        q3 = 0.5 * math.sqrt(1.0 + 2 * c[2][2] - tr)
        q = ((c[0][1] - c[1][0]) / (4 * q3), (c[2][0] + c[0][2]) / (4 * q3), (c[1][2] + c[2][1]) / (4 * q3), q3)
    return from_quat(q)


def to_quat(s) -> tuple[float, float, float, float]:
    """Scalar-first Euler parameters of sigma: q0 = (1 - s^2)/(1 + s^2), q_vec = 2 s/(1 + s^2)."""
    n2 = norm2(s)
    d = 1.0 + n2
    return ((1.0 - n2) / d, 2.0 * s[0] / d, 2.0 * s[1] / d, 2.0 * s[2] / d)


def from_quat(q) -> Vec3:
    """Short-set MRP of a scalar-first quaternion (either sign)."""
    q0, q1, q2, q3 = q
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    if q0 < 0.0:
        n = -n
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    d = 1.0 + q0
    return (q1 / d, q2 / d, q3 / d)


def compose(s_BN, s_FB) -> Vec3:
    """sigma_FN of the rotation N->B followed by B->F (C_FN = C_FB C_BN), short set."""
    n1 = norm2(s_BN)
    n2 = norm2(s_FB)
    den = 1.0 + n1 * n2 - 2.0 * (s_BN[0] * s_FB[0] + s_BN[1] * s_FB[1] + s_BN[2] * s_FB[2])
    if abs(den) < 1e-9:
        # the result is a 360 deg rotation in this set: use the other set of one factor
        return compose(shadow(s_BN), s_FB)
    cx = (s_FB[1] * s_BN[2] - s_FB[2] * s_BN[1],
          s_FB[2] * s_BN[0] - s_FB[0] * s_BN[2],
          s_FB[0] * s_BN[1] - s_FB[1] * s_BN[0])
    out = tuple(((1.0 - n1) * s_FB[i] + (1.0 - n2) * s_BN[i] - 2.0 * cx[i]) / den for i in range(3))
    return short(out)


def inverse(s) -> Vec3:
    """sigma_NB of sigma_BN."""
    return (-s[0], -s[1], -s[2])


def relative(s_BN, s_RN) -> Vec3:
    """sigma_BR (C_BR = C_BN C_RN^T), short set: the error of B with respect to R."""
    r1, r2, r3 = s_RN
    b1, b2, b3 = s_BN
    nr = r1 * r1 + r2 * r2 + r3 * r3
    nb = b1 * b1 + b2 * b2 + b3 * b3
    den = 1.0 + nr * nb + 2.0 * (r1 * b1 + r2 * b2 + r3 * b3)
    if abs(den) < 1e-9:
        return relative(s_BN, shadow(s_RN))
    cr = 1.0 - nr
    cb = 1.0 - nb
    x1 = (cr * b1 - cb * r1 + 2.0 * (b2 * r3 - b3 * r2)) / den
    x2 = (cr * b2 - cb * r2 + 2.0 * (b3 * r1 - b1 * r3)) / den
    x3 = (cr * b3 - cb * r3 + 2.0 * (b1 * r2 - b2 * r1)) / den
    n = x1 * x1 + x2 * x2 + x3 * x3
    if n > 1.0:
        return (-x1 / n, -x2 / n, -x3 / n)
    return (x1, x2, x3)


def G_times(s, w) -> Vec3:
    """G(sigma) w = 1/4 [(1 - s^2) w + 2 s x w + 2 s (s . w)]: sigma_dot for body rate w."""
    s1, s2, s3 = s
    w1, w2, w3 = w
    n2 = s1 * s1 + s2 * s2 + s3 * s3
    sw = s1 * w1 + s2 * w2 + s3 * w3
    c = 1.0 - n2
    return (0.25 * (c * w1 + 2.0 * (s2 * w3 - s3 * w2) + 2.0 * s1 * sw),
            0.25 * (c * w2 + 2.0 * (s3 * w1 - s1 * w3) + 2.0 * s2 * sw),
            0.25 * (c * w3 + 2.0 * (s1 * w2 - s2 * w1) + 2.0 * s3 * sw))


def Ginv_times(s, v) -> Vec3:
    """G(sigma)^-1 v = 16/(1 + s^2)^2 G^T v, with G^T v = 1/4 [(1 - s^2) v - 2 s x v + 2 s (s . v)]."""
    s1, s2, s3 = s
    v1, v2, v3 = v
    n2 = s1 * s1 + s2 * s2 + s3 * s3
    sv = s1 * v1 + s2 * v2 + s3 * v3
    c = 1.0 - n2
    k = 4.0 / ((1.0 + n2) * (1.0 + n2))
    return (k * (c * v1 - 2.0 * (s2 * v3 - s3 * v2) + 2.0 * s1 * sv),
            k * (c * v2 - 2.0 * (s3 * v1 - s1 * v3) + 2.0 * s2 * sv),
            k * (c * v3 - 2.0 * (s1 * v2 - s2 * v1) + 2.0 * s3 * sv))


def Gdot_times(s, sdot, w) -> Vec3:
    """(dG/dt) w for sigma_dot = sdot: 1/4 [-2 (s . sdot) w + 2 sdot x w + 2 sdot (s . w) + 2 s (sdot . w)]."""
    s1, s2, s3 = s
    d1, d2, d3 = sdot
    w1, w2, w3 = w
    ssd = s1 * d1 + s2 * d2 + s3 * d3
    sw = s1 * w1 + s2 * w2 + s3 * w3
    dw = d1 * w1 + d2 * w2 + d3 * w3
    return (0.5 * (-ssd * w1 + (d2 * w3 - d3 * w2) + d1 * sw + s1 * dw),
            0.5 * (-ssd * w2 + (d3 * w1 - d1 * w3) + d2 * sw + s2 * dw),
            0.5 * (-ssd * w3 + (d1 * w2 - d2 * w1) + d3 * sw + s3 * dw))


def G_matrix(s) -> Mat3:
    """G(sigma) as a matrix (for tests and documentation; the hot path uses G_times)."""
    cols = [G_times(s, e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
    return tuple(tuple(cols[j][i] for j in range(3)) for i in range(3))
