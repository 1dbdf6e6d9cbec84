"""The plant as the master sees it: the FMU engine or the direct engine, behind three calls.

Every step the master calls ``sliding(t)`` (returns every s_i(t): n rows of 3, as lists, or
one (n, 3) array across processes), ``actuate(rows)`` (the network's coordination rows in,
the torque into the dynamics) and ``advance(t, h)``. After
``sliding`` a plant exposes ``x`` (per satellite [sigma_BN(3), omega_BN_B(3)]) and ``ref``
([sigma_RN(3), omega_RN_R(3), omega_dot_RN_R(3)]); after ``actuate`` it exposes ``out``, per
satellite the controller's outputs in the order of ``swarm_fmu.wiring.CTL_OUT``; read them
with the names below, never with bare indices. Each is a sequence of per-satellite rows
(lists or tuples, by engine): read them, never change them in place.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

#: fields of a satellite's row in plant.out (swarm_fmu.wiring.CTL_OUT order)
TORQUE_CMD = slice(0, 3)    #: u_i, the commanded torque before the limit, N.m
TORQUE = slice(3, 6)        #: the torque applied to the body (after limit and actuator fault), N.m
SIGMA_BR = slice(6, 9)      #: tracking error sigma_e
OMEGA_BR = slice(9, 12)     #: tracking rate error omega_e, rad/s
THETA = 12                  #: principal angle of the tracking error, deg
#: fields of a satellite's row in plant.x
SIGMA = slice(0, 3)
OMEGA = slice(3, 6)


class Plant(Protocol):
    engine: str
    x: Sequence
    ref: Sequence
    out: Sequence

    def sliding(self, t: float) -> Sequence: ...
    def actuate(self, coordination) -> None: ...
    def advance(self, t: float, h: float) -> None: ...
    def close(self) -> None: ...
    def logs(self) -> dict: ...
