"""swarm_fmu.core.wheels against closed forms: free wheels apply exactly the command, the torque
limit, the momentum limit, the gyroscopic omega x h term, and the held-rate momentum step."""
import math
import random

import pytest

from swarm_fmu.core import wheels
from swarm_fmu.core.linalg3 import cross
from swarm_fmu.core.wheels import NONE, TORQUE_LIMIT, MOMENTUM_LIMIT, Wheels

W = Wheels(h_max=2.0, tau_max=1.0)
Z3 = (0.0, 0.0, 0.0)


def test_free_wheels_apply_exactly_the_command():
    rng = random.Random(7)
    for _ in range(1000):
        u = tuple(rng.uniform(-0.4, 0.4) for _ in range(3))          # |u + omega x h| < tau_max
        w = tuple(rng.uniform(-0.15, 0.15) for _ in range(3))
        h = tuple(rng.uniform(-1.5, 1.5) for _ in range(3))
        h_dot, tau, sat = wheels.command(W, h, u, w)
        assert tau == u and sat == (NONE,) * 3                       # bit for bit
        c = cross(w, h)
        assert h_dot == tuple(-u[i] - c[i] for i in range(3))         # h_dot = -u - omega x h
        assert all(abs(-(h_dot[i] + c[i]) - u[i]) <= 1e-15 for i in range(3))   # = -(h_dot + omega x h)


def test_at_rest_the_wheels_spin_against_the_command():
    h_dot, tau, sat = wheels.command(W, Z3, (0.3, -0.2, 0.1), Z3)
    assert h_dot == (-0.3, 0.2, -0.1) and tau == (0.3, -0.2, 0.1)


def test_the_torque_limit_clips_each_wheel():
    h_dot, tau, sat = wheels.command(W, Z3, (3.0, -0.4, -1.5), Z3)
    assert h_dot == (-1.0, 0.4, 1.0)
    assert tau == (1.0, -0.4, -1.0)
    assert sat == (TORQUE_LIMIT, NONE, TORQUE_LIMIT)


def test_the_gyroscopic_term():
    # omega = (0, 0, 0.1), h = (1, 0, 0): omega x h = (0, 0.1, 0); no command: the wheels hold the body
    w, h = (0.0, 0.0, 0.1), (1.0, 0.0, 0.0)
    assert wheels.gyroscopic(w, h) == (0.0, 0.1, 0.0)
    h_dot, tau, sat = wheels.command(W, h, Z3, w)
    assert h_dot == (0.0, -0.1, 0.0) and tau == (0.0, 0.0, 0.0) and sat == (NONE,) * 3
    # a wheel that cannot follow (tau_max below |omega x h|) leaves the rest of the coupling on the body
    small = Wheels(h_max=2.0, tau_max=0.04)
    h_dot, tau, sat = wheels.command(small, h, Z3, w)
    assert h_dot == (0.0, -0.04, 0.0) and sat == (NONE, TORQUE_LIMIT, NONE)
    assert tau == pytest.approx((0.0, -0.06, 0.0), abs=1e-17)       # -(h_dot + omega x h)
    assert tau == pytest.approx(tuple(-(h_dot[i] + cross(w, h)[i]) for i in range(3)), abs=0)


def test_the_momentum_limit_stops_a_wheel_that_would_go_further():
    h = (2.0, -2.0, 2.0)
    # wheel 1 at +h_max asked to grow (u < 0 -> h_dot > 0): stopped; wheel 2 at -h_max asked to
    # shrink in magnitude (h_dot > 0): free; wheel 3 at +h_max asked to shrink: free
    h_dot, tau, sat = wheels.command(W, h, (-0.5, -0.3, 0.2), Z3)
    assert h_dot == (0.0, 0.3, -0.2)
    assert tau == (0.0, -0.3, 0.2)
    assert sat == (MOMENTUM_LIMIT, NONE, NONE)
    # at -h_max asked to go below it
    h_dot, tau, sat = wheels.command(W, (0.0, -2.0, 0.0), (0.0, 5.0, 0.0), Z3)
    assert h_dot == (0.0, 0.0, 0.0) and sat == (NONE, MOMENTUM_LIMIT, NONE)
    # stopped wheel still couples: tau = -(0 + omega x h)
    w = (0.0, 0.1, 0.0)
    h_dot, tau, sat = wheels.command(W, (2.0, 0.0, 0.0), (-0.5, 0.0, 0.0), w)
    c = cross(w, (2.0, 0.0, 0.0))                                     # (0, 0, -0.2)
    assert h_dot[0] == 0.0 and sat[0] == MOMENTUM_LIMIT
    assert tau == (0.0, 0.0, 0.0) and h_dot[2] == -c[2]              # wheel 3 takes up the coupling


def test_the_momentum_step_holds_the_rate_and_clamps():
    assert wheels.advance(W, (0.5, -0.5, 1.0), (0.5, -0.25, 1.0), 0.5) == (0.75, -0.625, 1.5)
    assert wheels.advance(W, (1.99, -1.99, 0.0), (1.0, -1.0, 0.0), 0.1) == (2.0, -2.0, 0.0)
    # a constant command from rest, no rotation: h = -u t until the wheel saturates at h_max
    h, dt, u = Z3, 0.01, (0.25, 0.0, 0.0)
    stopped = None
    for k in range(1000):
        h_dot, tau, sat = wheels.command(W, h, u, Z3)
        if stopped is None and sat[0] == MOMENTUM_LIMIT:
            stopped = k
        if stopped is None:
            assert tau == u and sat[0] == NONE and h_dot == (-0.25, 0.0, 0.0), k
        else:
            assert tau == (0.0, 0.0, 0.0) and sat[0] == MOMENTUM_LIMIT and h == (-2.0, 0.0, 0.0), k
        h = wheels.advance(W, h, h_dot, dt)
        assert h[0] == pytest.approx(max(-2.0, -0.25 * (k + 1) * dt), abs=1e-12)
    assert stopped in (800, 801)                 # h_max / |u| = 8 s (800 steps, up to rounding of the sum)


def test_total_momentum_is_conserved_while_no_limit_acts():
    """Body plus wheels: with tau = -(h_dot + omega x h) the body's rate change J omega_dot =
    -omega x J omega + tau gives d/dt (J omega + h) = -omega x (J omega + h): |J omega + h| is
    constant. Euler check in one step on the derivative."""
    J = (3.0, 4.0, 5.0)
    w, h = (0.1, -0.2, 0.3), (0.5, 0.2, -0.4)
    h_dot, tau, _ = wheels.command(W, h, (0.0, 0.0, 0.0), w)       # no command: tau = 0
    Jw = tuple(J[i] * w[i] for i in range(3))
    wd = tuple((-cross(w, Jw)[i] + tau[i]) / J[i] for i in range(3))
    H = tuple(Jw[i] + h[i] for i in range(3))
    dH = tuple(J[i] * wd[i] + h_dot[i] for i in range(3))
    assert sum(H[i] * dH[i] for i in range(3)) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("h_max,tau_max,needle", [(0.0, 1.0, "h_max"), (2.0, -1.0, "tau_max"),
                                                  (math.nan, 1.0, "h_max")])
def test_bad_limits_are_named(h_max, tau_max, needle):
    assert any(p.startswith(needle + ":") for p in wheels.problems(Wheels(h_max, tau_max)))
    assert wheels.problems(W) == []


def test_the_initial_momentum_is_clamped():
    assert wheels.clamp_momentum(W, (3.0, -5.0, 1.0)) == (2.0, -2.0, 1.0)
