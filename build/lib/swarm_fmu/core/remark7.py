"""Remark 7: closed-form times for the scalar sliding dynamics to reach |x| <= mu from |x0| > mu.

On s = 0 a scalar error obeys x_dot = -(a x + b sig(x)^alpha) (FSM), -a x (LSM), -b sig(x)^alpha (TSM).
"""
import math


def t_fsm(x0: float, mu: float, a: float, b: float, alpha: float) -> float:
    """T_f = 1/(a(1 - alpha)) ln((a |x0|^(1-alpha) + b) / (a mu^(1-alpha) + b))."""
    e = 1.0 - alpha
    return math.log((a * abs(x0) ** e + b) / (a * mu ** e + b)) / (a * e)


def t_lsm(x0: float, mu: float, a: float) -> float:
    """T_l = (1/a) ln(|x0| / mu)."""
    return math.log(abs(x0) / mu) / a


def t_tsm(x0: float, mu: float, b: float, alpha: float) -> float:
    """T_t = (|x0|^(1-alpha) - mu^(1-alpha)) / (b (1 - alpha))."""
    e = 1.0 - alpha
    return (abs(x0) ** e - mu ** e) / (b * e)
