"""The time grid as arrays: t_k = k h for a run, or a block of it (the rules: core/grid.py)."""
import numpy as np

from .core.grid import SNAP, first_step_at_or_after, step_index

__all__ = ["SNAP", "first_step_at_or_after", "step_index", "times"]


def times(n_steps: int, h: float, start: int = 0, stop: int | None = None) -> np.ndarray:
    """t_k = k h for k = start .. stop - 1 (default: the whole grid, k = 0 .. n_steps)."""
    stop = n_steps + 1 if stop is None else stop
    return np.arange(start, stop) * h
