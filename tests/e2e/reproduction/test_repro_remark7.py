"""Remark 7 / Figs. 1-2: the figure data from the closed forms, and the axis fit the report states."""
import numpy as np
import pytest

from swarm_fmu.core.remark7 import t_fsm, t_lsm, t_tsm
from swarm_fmu.plots import PAPER_REMARK7_TOP, remark7_data

MUS = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)
PARAMS = [(1, 1, 5 / 7), (0.6, 0.8, 5 / 7), (1.2, 1.6, 5 / 7), (1, 1, 0.51), (1, 1, 0.99), (0.05, 3, 0.6), (4, 0.1, 0.8)]


@pytest.mark.parametrize("a, b, alpha", PARAMS)
def test_fsm_is_faster_than_lsm_and_tsm_over_the_whole_grid(a, b, alpha):
    x = np.concatenate([np.geomspace(1e-7, 1, 200), np.linspace(1, 100, 400)])
    for kind in ("l", "t"):
        for mu, (xs, diff) in remark7_data(kind, a, b, alpha, MUS, x=x).items():
            assert xs.size and np.all(xs > mu)
            assert np.all(diff > 0), (kind, mu, a, b, alpha, float(diff.min()))


def test_figure_data_is_the_closed_forms():
    (xs, d), = remark7_data("l", 0.6, 0.8, 5 / 7, (1e-3,)).values()
    k = len(xs) // 2
    assert d[k] == pytest.approx(t_lsm(xs[k], 1e-3, 0.6) - t_fsm(xs[k], 1e-3, 0.6, 0.8, 5 / 7), rel=1e-12)
    (xs, d), = remark7_data("t", 1, 1, 5 / 7, (1e-5,)).values()
    assert d[-1] == pytest.approx(t_tsm(100, 1e-5, 1, 5 / 7) - t_fsm(100, 1e-5, 1, 1, 5 / 7), rel=1e-12)


def _max(kind, a, b, alpha):
    return max(float(np.max(d)) for _, d in remark7_data(kind, a, b, alpha, (1e-1, 1e-3, 1e-5, 1e-7)).values())


def test_a_b_1_fits_the_paper_axes_and_the_example_gains_do_not():
    # Fig. 1's axis tops at 20 s, Fig. 2's at 10 s (paper text). a = b = 1, alpha = 5/7 fills both
    # (15.3 s and 7.6 s); the example's a = 0.6, b = 0.8 overflows Fig. 1 (26.8 s at mu = 1e-7).
    assert 10 < _max("l", 1, 1, 5 / 7) <= PAPER_REMARK7_TOP["l"]
    assert 5 < _max("t", 1, 1, 5 / 7) <= PAPER_REMARK7_TOP["t"]
    assert _max("l", 0.6, 0.8, 5 / 7) > PAPER_REMARK7_TOP["l"]


def test_paper_text_trends_hold_for_a_b_1():
    # "Fig. 1: for a fixed x(0) the difference grows as mu decreases; for a fixed mu it grows
    # slowly with x(0). Fig. 2: slight variety with mu; grows obviously with x(0)."
    data_l = remark7_data("l", 1, 1, 5 / 7, (1e-1, 1e-7), x=np.array([50.0, 100.0]))
    data_t = remark7_data("t", 1, 1, 5 / 7, (1e-1, 1e-7), x=np.array([10.0, 100.0]))
    assert data_l[1e-7][1][0] > data_l[1e-1][1][0] + 10
    assert 0 < data_l[1e-7][1][1] - data_l[1e-7][1][0] < 1
    assert abs(data_t[1e-7][1][1] - data_t[1e-1][1][1]) < 0.5
    assert data_t[1e-7][1][1] - data_t[1e-7][1][0] > 4


@pytest.mark.parametrize("alpha", [0.8, 0.9])
def test_other_alphas_fit_the_axes_too_so_the_match_is_only_consistency(alpha):
    # docs/reproduction.md says "consistent with a = b = 1, alpha = 5/7": the paper's text has the
    # figures' axes, not their curves, and these alphas pass the same axis checks.
    assert 10 < _max("l", 1, 1, alpha) <= PAPER_REMARK7_TOP["l"]
    assert 5 < _max("t", 1, 1, alpha) <= PAPER_REMARK7_TOP["t"]
