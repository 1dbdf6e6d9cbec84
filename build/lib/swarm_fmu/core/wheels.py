"""A reaction-wheel assembly: three wheels along the body axes (body frame B, plain 3-tuples).

    h       wheel angular momentum, body frame (N m s); |h_i| <= h_max
    h_dot   its rate (N m): what the motors do; |h_dot_i| <= tau_max
    tau_B   torque the wheels apply to the body:  tau_B = -(h_dot + omega x h)

The body's equation J omega_dot = -omega x J omega + tau_B + d is then the whole spacecraft's
(body plus wheels) momentum balance. For a commanded body torque u_cmd the wheel rate change that
realizes it is h_dot = -u_cmd - omega x h. Per wheel, that is clamped to +-tau_max (torque
limit), and set to 0 when the wheel is at its momentum limit and would go further (momentum
limit). Where no limit acts on a wheel the applied torque is u_cmd's component itself: exactly,
not the rounded -(h_dot + (omega x h)), so that unlimited wheels change nothing in a run.

Over a step of length dt the motors hold h_dot, so h(t + dt) = h + h_dot dt (exact), clamped to
+-h_max. In the step in which a wheel reaches its limit the body still receives the step's full
torque: the momentum the clamp removes, at most tau_max dt per wheel, is not given to the body.
"""
from typing import NamedTuple

NONE, TORQUE_LIMIT, MOMENTUM_LIMIT = 0, 1, 2     #: saturation code of a wheel


class Wheels(NamedTuple):
    """The assembly's limits, per wheel: h_max (N m s), tau_max (N m)."""
    h_max: float
    tau_max: float


def problems(w: Wheels) -> list[str]:
    """Why these limits are not a wheel assembly's ([] if they are)."""
    out = []
    if not w.h_max > 0.0:
        out.append(f"h_max: must be > 0, got {w.h_max}")
    if not w.tau_max > 0.0:
        out.append(f"tau_max: must be > 0, got {w.tau_max}")
    return out


def gyroscopic(omega, h):
    """omega x h (N m)."""
    return (omega[1] * h[2] - omega[2] * h[1], omega[2] * h[0] - omega[0] * h[2], omega[0] * h[1] - omega[1] * h[0])


def clamp_momentum(w: Wheels, h):
    """h with each component clamped to +-h_max."""
    m = w.h_max
    return tuple(m if x > m else -m if x < -m else x for x in h)


def command(w: Wheels, h, u_cmd, omega):
    """(h_dot, tau_B, saturation) for the commanded body torque u_cmd at body rate omega and wheel
    momentum h: the wheel rates, the torque they apply to the body, and per wheel NONE,
    TORQUE_LIMIT or MOMENTUM_LIMIT (the momentum limit wins when both act)."""
    c = gyroscopic(omega, h)
    t, m = w.tau_max, w.h_max
    h_dot, tau, sat = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [NONE, NONE, NONE]
    for i in range(3):
        d = -u_cmd[i] - c[i]
        s = NONE
        if d > t:
            d, s = t, TORQUE_LIMIT
        elif d < -t:
            d, s = -t, TORQUE_LIMIT
        if (d > 0.0 and h[i] >= m) or (d < 0.0 and h[i] <= -m):
            d, s = 0.0, MOMENTUM_LIMIT
        h_dot[i], sat[i] = d, s
        tau[i] = float(u_cmd[i]) if s == NONE else -(d + c[i])
    return tuple(h_dot), tuple(tau), tuple(sat)


def advance(w: Wheels, h, h_dot, dt: float):
    """The momentum after dt with h_dot held: h + h_dot dt, clamped to +-h_max."""
    return clamp_momentum(w, (h[0] + h_dot[0] * dt, h[1] + h_dot[1] * dt, h[2] + h_dot[2] * dt))
