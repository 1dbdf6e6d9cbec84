"""Performance measures used by the CLI summary, the notebooks and the reproduction report."""
import math

import numpy as np

from .core.mrp import relative, principal_angle


#: default hold (s): a run counts as settled only if, after its settling time, the error stays
#: inside the tolerance for at least this long before the end of the run
HOLD_S = 1.0

#: the convention in words, for every header that prints a settling time
SETTLING_RULE = ("settling = time of the last step with error > tol (the next step is the first inside it "
                 "for good), evaluated on every step; 'not settled' unless the error then stays <= tol "
                 "for at least {hold:g} s before the end of the run")


def settling_rule(hold: float = HOLD_S) -> str:
    """SETTLING_RULE with its hold filled in: the sentence printed next to settling times."""
    return SETTLING_RULE.format(hold=hold)


def settling_times(t, err, tol: float, hold: float = HOLD_S) -> np.ndarray:
    """Settling time of each column of `err` (steps, ...) into `tol`.

    The settling time is the last sample time at which err > tol (so the following sample is
    the first one inside the tolerance for good); 0.0 where err never exceeds tol. A column
    counts as settled only if it then stays <= tol for at least `hold` seconds before the last
    sample, t[-1] - t_settle >= hold; otherwise the result is inf ("not settled"). So a run
    whose error enters the band at 59.97 s of 60 s is not settled, and a run still above tol at
    its last sample never is. `hold` = 0 gives the bare rule (settled unless the last sample is
    above tol). The one settling rule; ``settling_time`` is its scalar form, and the swarm-run
    summary, the sweep rows and the reproduction all call it with the default `HOLD_S`.
    """
    err = np.asarray(err, dtype=float)
    t = np.asarray(t, dtype=float)
    if not hold >= 0:
        raise ValueError(f"hold must be >= 0 s, got {hold!r}")
    above = err > tol
    n = err.shape[0]
    last = n - 1 - np.argmax(above[::-1], axis=0)
    t_last = t[last]
    held = (last < n - 1) & (t[-1] - t_last >= hold * (1 - 1e-9))
    return np.where(~above.any(axis=0), 0.0, np.where(held, t_last, math.inf))


def settling_time(t, err, tol: float, hold: float = HOLD_S):
    """settling_times for one series: a float, or None ("not settled")."""
    x = float(settling_times(t, np.asarray(err, dtype=float).reshape(-1), tol, hold))
    return None if math.isinf(x) else x


def pair_angles_deg(sigmas, pairs=None) -> list[float]:
    """theta_ij (deg) between body attitudes sigma_BN: of every pair i < j in pair order, or of
    the pairs ``(i, j)`` given (a log's ``output.pairs`` subset), in their order."""
    n = len(sigmas)
    if pairs is None:
        pairs = ((i, j) for i in range(n) for j in range(i + 1, n))
    return [math.degrees(principal_angle(relative(sigmas[j], sigmas[i]))) for i, j in pairs]


def pair_angles_deg_of(sigmas, i, j) -> np.ndarray:
    """pair_angles_deg's floats, bit for bit, for the pairs (i[k], j[k]) of ``sigmas`` (n, 3),
    all pairs at once: core.mrp.relative then principal_angle, the same operations in the same
    order on every component (IEEE arithmetic and sqrt: exact), math.atan for the arctangent
    (numpy's may differ in the last bit), and a pair that relative() takes through the shadow
    set (|den| < 1e-9) computed by pair_angles_deg itself. Faster than pair_angles_deg from
    about 128 pairs on here (numpy's cost per call: mcaplog.gathered.NUMPY_PAIRS_FROM)."""
    r, b = sigmas[i], sigmas[j]                 # relative(s_BN = sigma_j, s_RN = sigma_i)
    with np.errstate(all="ignore"):
        rr, bb = r * r, b * b
        nr = rr[:, 0] + rr[:, 1] + rr[:, 2]
        nb = bb[:, 0] + bb[:, 1] + bb[:, 2]
        rb = r * b
        den = 1.0 + nr * nb + 2.0 * (rb[:, 0] + rb[:, 1] + rb[:, 2])
        # x_k = (cr b_k - cb r_k + 2 (b_k+1 r_k+2 - b_k+2 r_k+1)) / den, k = 1, 2, 3 (cyclic)
        x = (1.0 - nr)[:, None] * b - (1.0 - nb)[:, None] * r
        x += 2.0 * (b[:, _NEXT] * r[:, _AFTER] - b[:, _AFTER] * r[:, _NEXT])
        x /= den[:, None]
        xx = x * x
        n = xx[:, 0] + xx[:, 1] + xx[:, 2]
        flip = n > 1.0                          # relative()'s short set: -x / n
        if flip.any():
            x = np.where(flip[:, None], -x / n[:, None], x)
            xx = x * x
        m = np.sqrt(xx[:, 0] + xx[:, 1] + xx[:, 2])
        np.divide(1.0, m, out=m, where=m > 1.0)
    out = np.fromiter(map(math.atan, m.tolist()), float, len(m))
    out *= 4.0
    out *= _DEGREES
    for k in np.flatnonzero(np.abs(den) < 1e-9).tolist():
        out[k] = pair_angles_deg(sigmas.tolist(), [(int(i[k]), int(j[k]))])[0]
    return out


_NEXT, _AFTER = [1, 2, 0], [2, 0, 1]
#: math.degrees' factor (CPython: x * (180.0 / pi))
_DEGREES = 180.0 / math.pi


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
