"""Comparing runs of a swarm: the recorded columns and a few distances between two runs.

A run is a table with one row per grid time and the columns of :func:`state_record`: for every
satellite sigma_BN[1..3], omega_BN_B[1..3] (its dynamics' outputs), then the reference's
sigma_RN[1..3].
"""
from __future__ import annotations

import numpy as np

from ..analysis import relative_angle_deg
from ..wiring import DYNAMICS, REFERENCE, V3


def state_record(wiring) -> list[tuple[str, str]]:
    """(element, variable) of every dynamics' state, in system order, then sigma_RN."""
    dyn = [c.name for c in wiring.components if c.model == DYNAMICS]
    ref = [c.name for c in wiring.components if c.model == REFERENCE]
    return ([(el, v) for el in dyn for v in V3("sigma_BN") + V3("omega_BN_B")]
            + [(el, v) for el in ref for v in V3("sigma_RN")])


def _sats(a) -> int:
    return (np.asarray(a).shape[1] - 3) // 6


def attitude_gap_deg(a, b, rows=slice(None)) -> float:
    """Largest angle (deg) between the two runs' body frames, over satellites and rows."""
    return max(float(relative_angle_deg(a[rows, 6 * i:6 * i + 3], b[rows, 6 * i:6 * i + 3]).max())
               for i in range(_sats(a)))


def rate_gap(a, b, rows=slice(None)) -> float:
    """Largest |omega_a - omega_b| component (rad/s) over satellites and rows."""
    return max(float(np.abs(a[rows, 6 * i + 3:6 * i + 6] - b[rows, 6 * i + 3:6 * i + 6]).max())
               for i in range(_sats(a)))


def tracking_error_deg(a, row=-1) -> list[float]:
    """theta_e (deg) of every satellite with respect to the reference, at one row."""
    ref = a[row, -3:]
    return [float(relative_angle_deg(ref, a[row, 6 * i:6 * i + 3])) for i in range(_sats(a))]
