"""The one settling rule (analysis.settling_times) against a plain loop written from its definition."""
import math

import numpy as np

from swarm_fmu.analysis import settling_time, settling_times


def naive(t, err, tol):
    """Last sample time above tol; 0 if never above; inf if the last sample is above."""
    last = None
    for k, e in enumerate(err):
        if e > tol:
            last = k
    if last is None:
        return 0.0
    return math.inf if last == len(err) - 1 else float(t[last])


def test_columns_agree_with_the_definition_and_the_scalar_form():
    rng = np.random.default_rng(0)
    t = np.arange(50) * 0.1
    err = np.abs(rng.normal(0, 1, (50, 6))) * np.exp(-t)[:, None]
    err[:, 4] = 0.0                           # never above
    err[-1, 5] = 9.0                          # above at the end: not settled
    for tol in (0.01, 0.1, 0.5):
        got = settling_times(t, err, tol)
        want = [naive(t, err[:, c], tol) for c in range(6)]
        assert got.tolist() == want
        assert [settling_time(t, err[:, c], tol) for c in range(6)] == [None if math.isinf(w) else w for w in want]
    assert settling_times(t, err, 0.1)[4] == 0.0 and math.isinf(settling_times(t, err, 0.1)[5])
