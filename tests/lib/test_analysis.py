"""The one settling rule (analysis.settling_times) against a plain loop written from its definition,
its hold time, and that every caller (swarm-run's summary, a sweep's row, the reproduction) uses it."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from swarm_fmu.analysis import HOLD_S, settling_rule, settling_time, settling_times


def naive(t, err, tol, hold=HOLD_S):
    """Last sample time above tol; 0 if never above; inf if the error does not then stay <= tol
    for at least `hold` seconds before the last sample."""
    last = None
    for k, e in enumerate(err):
        if e > tol:
            last = k
    if last is None:
        return 0.0
    if last == len(err) - 1 or t[-1] - t[last] < hold - 1e-9:
        return math.inf
    return float(t[last])


def test_columns_agree_with_the_definition_and_the_scalar_form():
    rng = np.random.default_rng(0)
    t = np.arange(50) * 0.1
    err = np.abs(rng.normal(0, 1, (50, 6))) * np.exp(-t)[:, None]
    err[:, 4] = 0.0                           # never above
    err[-1, 5] = 9.0                          # above at the end: not settled
    err[45, 3] = 9.0                          # back out 0.4 s before the end: not held for 1 s
    for hold in (0.0, 0.3, HOLD_S, 2.0):
        for tol in (0.01, 0.1, 0.5):
            got = settling_times(t, err, tol, hold=hold)
            want = [naive(t, err[:, c], tol, hold) for c in range(6)]
            assert got.tolist() == want
            assert [settling_time(t, err[:, c], tol, hold=hold) for c in range(6)] == \
                [None if math.isinf(w) else w for w in want]
    assert settling_times(t, err, 0.1)[4] == 0.0 and math.isinf(settling_times(t, err, 0.1)[5])
    assert math.isinf(settling_times(t, err, 0.1)[3])           # default hold 1 s
    assert settling_times(t, err, 0.1, hold=0.0)[3] == pytest.approx(4.5)


def test_a_run_entering_the_band_just_before_the_end_is_not_settled():
    # the case: still oscillating, inside the band only from 59.97 s of a 60 s run
    t = np.arange(6001) * 0.01
    err = np.where(t < 59.97, 5.0 * np.abs(np.cos(7 * t)) + 1.5, 0.5)
    assert settling_time(t, err, 1.0) is None
    assert settling_time(t, err, 1.0, hold=0.0) == pytest.approx(59.96)
    # the same run entering at 58.5 s holds for 1.5 s >= 1 s: settled, at the last step above
    err2 = np.where(t < 58.5, 5.0, 0.5)
    assert settling_time(t, err2, 1.0) == pytest.approx(58.49)
    # exactly the hold (on a grid whose differences are not exact in binary) counts as held
    err3 = np.where(t <= 59.0 + 1e-9, 5.0, 0.5)
    assert settling_time(t, err3, 1.0) == pytest.approx(59.0)
    assert settling_time(t, err3, 1.0, hold=1.02) is None


def test_hold_default_and_rule_text():
    assert HOLD_S == 1.0
    text = settling_rule()
    assert "last step" in text and "1 s" in text
    assert "0.5 s" in settling_rule(0.5)
    with pytest.raises(ValueError):
        settling_times([0.0, 1.0], [0.0, 0.0], 1.0, hold=-1.0)
    with pytest.raises(ValueError):
        settling_times([0.0, 1.0], [0.0, 0.0], 1.0, hold=math.nan)


def _fake_summary(t, theta):
    """A SummarySink fed `theta` (steps, 2) as two satellites at a fixed attitude (theta_ij = 0):
    paper.yaml's first two satellites (the others at theta = 0), one tolerance, 1 deg."""
    from pathlib import Path
    from swarm_fmu.scenario import load_scenario
    from swarm_fmu_runner.summary_sink import SummarySink
    paper = Path(__file__).resolve().parents[2] / "scenarios" / "paper.yaml"
    sc = load_scenario(paper, [f"simulation.t_end={float(t[-1])!r}", f"simulation.h={float(t[1] - t[0])!r}",
                               "simulation.tolerances_deg=[1.0]"])
    sink = SummarySink(sc, keep_series=False)
    plant = SimpleNamespace(out=[np.zeros(13) for _ in sc.satellites], x=[np.zeros(6) for _ in sc.satellites])
    for k in range(len(t)):
        for i in range(2):
            plant.out[i][12] = theta[k, i]
        sink(k, t[k], plant, None, None)
    return sink


def test_every_caller_applies_the_hold():
    """swarm-run's table (SummarySink.table) and a sweep row (worker.measure) use the default hold."""
    from swarm_fmu_runner.summary_sink import SummarySink
    from swarm_fmu_runner.sweep.worker import measure
    t = np.arange(1001) * 0.01                                  # a 10 s run
    theta = np.zeros((1001, 2))
    theta[:995, 0] = 5.0                                        # in the band from 9.95 s: not held
    theta[:500, 1] = 5.0                                        # from 5.0 s: settled at 4.99 s
    s = _fake_summary(t, theta)
    rows = SummarySink.table(s)
    assert rows[0]["settling"] == [None] and rows[1]["settling"] == [pytest.approx(4.99)]
    assert math.isinf(measure(s, (1.0,))["settle_1deg"])
    theta[:995, 0] = 0.0
    assert measure(_fake_summary(t, theta), (1.0,))["settle_1deg"] == pytest.approx(4.99)
