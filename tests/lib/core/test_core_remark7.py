"""Remark 7's closed forms against an independent numerical integration of the scalar dynamics."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from swarm_fmu.core.remark7 import t_fsm, t_lsm, t_tsm


def numeric_time(rhs, x0, mu):
    ev = lambda t, x: x[0] - mu
    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(lambda t, x: [rhs(x[0])], (0, 1e4), [x0], events=ev, rtol=1e-13, atol=1e-15,
                    method="DOP853")
    return sol.t_events[0][0]


@pytest.mark.parametrize("x0,mu", [(1.0, 1e-2), (5.0, 1e-3), (0.3, 1e-5), (20.0, 0.5)])
@pytest.mark.parametrize("a,b,alpha", [(0.6, 0.8, 5 / 7), (1.0, 1.0, 0.6), (1.2, 1.6, 0.9)])
def test_closed_forms_match_integration(x0, mu, a, b, alpha):
    sig = lambda x: np.sign(x) * abs(x) ** alpha
    assert t_fsm(x0, mu, a, b, alpha) == pytest.approx(numeric_time(lambda x: -(a * x + b * sig(x)), x0, mu), rel=1e-8)
    assert t_lsm(x0, mu, a) == pytest.approx(numeric_time(lambda x: -a * x, x0, mu), rel=1e-8)
    assert t_tsm(x0, mu, b, alpha) == pytest.approx(numeric_time(lambda x: -b * sig(x), x0, mu), rel=1e-8)


def test_fsm_is_fastest_on_a_grid():
    for a, b, alpha in [(0.6, 0.8, 5 / 7), (1.0, 1.0, 5 / 7)]:
        for mu in 10.0 ** -np.arange(1, 8):
            for x0 in np.geomspace(mu * 1.0001, 1e3, 60):
                tf = t_fsm(x0, mu, a, b, alpha)
                assert tf < t_lsm(x0, mu, a)
                assert tf < t_tsm(x0, mu, b, alpha)
