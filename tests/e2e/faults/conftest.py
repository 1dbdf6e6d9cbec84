"""Fixtures and helpers for the fault tests."""
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


class Trace:
    """A sink keeping everything the master shows at every step."""

    def __init__(self):
        self.rows, self.coord, self.links = [], [], []

    def __call__(self, k, t, plant, network, s):
        self.rows.append([v for x in plant.x for v in x] + [v for o in plant.out for v in o] + list(plant.ref))
        self.coord.append(network.coordination_rows(k))
        self.links.append(tuple(a.tolist() for a in network.link_state(k) + network.link_faults(k)))


def trace(scenario, engine, fmu_dir=None):
    """(rows (steps, 6n + 13n + 9), Trace) of a whole run."""
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    plant = make_plant(scenario, engine, fmu_dir)
    tr = Trace()
    try:
        run(scenario, plant, make_network(scenario), [tr])
    finally:
        plant.close()
    return np.array(tr.rows), tr


def outputs(rows, n):
    """The controller outputs (steps, n, 13) of a trace: torque_cmd(3) torque(3) sigma_BR(3) omega_BR(3) theta."""
    return rows[:, 6 * n:6 * n + 13 * n].reshape(len(rows), n, 13)
