"""The time grid every part of a run shares: the integer clock t_k = k h.

One rule for "on the grid": a time within ``SNAP`` steps of a grid time t_k *is* t_k. The
network block reads a delayed sample at that grid time exactly, a fault that starts at x acts
from the first step with t_k >= x, and an FMU told a communication point accepts it as step k.
"""
import math

SNAP = 1e-9  #: in steps (fractions of h): the one on-grid tolerance


def first_step_at_or_after(x: float, h: float) -> int:
    """Index of the first grid step with t_k >= x (within SNAP steps), never below 0."""
    return max(0, math.ceil(x / h - SNAP))


def step_index(t: float, h: float):
    """k if t is the grid time t_k (within SNAP steps), else None."""
    k = round(t / h)
    return k if abs(t / h - k) <= SNAP else None
