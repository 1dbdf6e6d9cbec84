"""Performance measures used by the CLI summary, the notebooks and the reproduction report."""
import math

import numpy as np

from .core.mrp import relative, principal_angle


def settling_times(t, err, tol: float) -> np.ndarray:
    """Settling time of each column of `err` (steps, ...) into `tol`: the last sample time at
    which err > tol; 0.0 where err never exceeds tol, inf ("not settled") where the last sample
    is still above tol. The one settling rule; ``settling_time`` is its scalar form."""
    err = np.asarray(err, dtype=float)
    t = np.asarray(t, dtype=float)
    above = err > tol
    n = err.shape[0]
    last = n - 1 - np.argmax(above[::-1], axis=0)
    return np.where(~above.any(axis=0), 0.0, np.where(last == n - 1, math.inf, t[last]))


def settling_time(t, err, tol: float):
    """settling_times for one series: a float, or None ("not settled")."""
    x = float(settling_times(t, np.asarray(err, dtype=float).reshape(-1), tol))
    return None if math.isinf(x) else x


def pair_angles_deg(sigmas) -> list[float]:
    """theta_ij (deg) between every pair i < j of body attitudes sigma_BN, in pair order."""
    n = len(sigmas)
    return [math.degrees(principal_angle(relative(sigmas[j], sigmas[i])))
            for i in range(n) for j in range(i + 1, n)]


def pair_names(names) -> list[str]:
    return [f"{a}-{b}" for i, a in enumerate(names) for b in names[i + 1:]]


def relative_angle_deg(sigma_a, sigma_b) -> np.ndarray:
    """Principal angle (deg) of B relative to A for arrays of MRPs (..., 3), vectorised.

    The same rotation as core.mrp.relative via Euler parameters: q_BA = q_B (x) q_A^-1."""
    a = np.asarray(sigma_a, dtype=float)
    b = np.asarray(sigma_b, dtype=float)
    na = np.sum(a * a, axis=-1)
    nb = np.sum(b * b, axis=-1)
    # scalar part of the relative quaternion: q0 = a0 b0 + qa . qb
    a0, b0 = (1 - na) / (1 + na), (1 - nb) / (1 + nb)
    qa, qb = 2 * a / (1 + na)[..., None], 2 * b / (1 + nb)[..., None]
    q0 = np.abs(a0 * b0 + np.sum(qa * qb, axis=-1))
    # |vector part| = |a0 qb - b0 qa +- qb x qa|; the cross term is orthogonal to the rest,
    # so its sign (the composition order) does not change the norm. atan2 keeps tiny angles exact.
    lin = a0[..., None] * qb - b0[..., None] * qa
    qv = np.sqrt(np.sum(lin * lin, axis=-1) + np.sum(np.cross(qb, qa) ** 2, axis=-1))
    return np.degrees(2.0 * np.arctan2(qv, q0))


def pair_angles_deg_array(sigmas) -> np.ndarray:
    """theta_ij (deg) for every pair i < j, for sigmas of shape (steps, n, 3): (steps, pairs)."""
    sig = np.asarray(sigmas, dtype=float)
    n = sig.shape[1]
    cols = [relative_angle_deg(sig[:, i], sig[:, j]) for i in range(n) for j in range(i + 1, n)]
    return np.stack(cols, axis=1) if cols else np.zeros((sig.shape[0], 0))
