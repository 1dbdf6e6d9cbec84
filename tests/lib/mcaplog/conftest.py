"""Shared inputs for the MCAP recorder tests: a 3-satellite swarm with known, awkward values.

Test modules are imported with --import-mode=importlib, so helpers are handed out as the
``swarm`` fixture rather than imported.
"""
from types import SimpleNamespace

import pytest

from swarm_fmu.mcaplog import McapRecorder

SATS = ("sat1", "sat2", "sat3")
LINKS = (("sat2", "sat1"), ("sat3", "sat1"), ("sat1", "sat3"))
H_NS = 10_000_000  # 0.01 s
AWKWARD = (0.1, 1e-300, -0.0, 5e-324, 1.7976931348623157e308, 1 / 3, -2.5e-310,
           1.2345678901234567e-20, 0.30000000000000004, -123456789.12345679)


def step(k: int):
    """(t_ns, states, reference, pairs, links) for step k; every float from AWKWARD."""
    counter = iter(range(10_000))

    def num():
        return AWKWARD[(3 * k + next(counter)) % len(AWKWARD)]

    def vec():
        return [num(), num(), num()]

    states = []
    for j in range(len(SATS)):
        sigma_BN = [0.1 * (j + 1), -0.0, 0.05 * k]  # moderate: the /tf quaternion stays finite
        states.append((sigma_BN, vec(), vec(), vec(), num(), vec(), vec(), vec()))
    reference = ([0.3, -0.0, 0.1 * k], vec())
    pairs = [num() for _ in range(3)]
    links = [(num(), float(j + k), bool((j + k) % 2), j == 1) for j in range(len(LINKS))]
    return k * H_NS, states, reference, pairs, links


def record(path, steps=4, **kw):
    """Write steps 0..steps-1 to path and close "ok"; returns the final path."""
    with McapRecorder(path, SATS, LINKS, **kw) as rec:
        for k in range(steps):
            rec.write_step(*step(k))
    return rec.close()


@pytest.fixture
def swarm():
    return SimpleNamespace(SATS=SATS, LINKS=LINKS, H_NS=H_NS, AWKWARD=AWKWARD, step=step, record=record)
