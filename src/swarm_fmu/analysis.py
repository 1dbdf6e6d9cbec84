"""Performance measures used by the CLI summary, the notebooks and the reproduction report."""
import math

import numpy as np

from .core.mrp import relative, principal_angle


def settling_time(t, err, tol: float):
    """Settling time of `err` into `tol`: the last sample time at which err > tol.

    0.0 if err never exceeds tol; None ("not settled") if the last sample is still above tol.
    """
    err = np.asarray(err, dtype=float)
    above = np.flatnonzero(err > tol)
    if above.size == 0:
        return 0.0
    if above[-1] == err.size - 1:
        return None
    return float(np.asarray(t, dtype=float)[above[-1]])


def pair_angles_deg(sigmas) -> list[float]:
    """theta_ij (deg) between every pair i < j of body attitudes sigma_BN, in pair order."""
    n = len(sigmas)
    return [math.degrees(principal_angle(relative(sigmas[j], sigmas[i])))
            for i in range(n) for j in range(i + 1, n)]


def pair_names(names) -> list[str]:
    return [f"{a}-{b}" for i, a in enumerate(names) for b in names[i + 1:]]
