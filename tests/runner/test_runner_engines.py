"""The master on the paper's scenario: FMU engine == direct engine, sampled-data semantics."""
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu.network.make import make_network
from swarm_fmu_runner.assemble import make_plant
from swarm_fmu_runner.master import run



class Trace:
    """A sink keeping everything the master shows at every step."""

    def __init__(self):
        self.rows, self.s, self.coord = [], [], []

    def __call__(self, k, t, plant, network, s):
        self.rows.append([v for x in plant.x for v in x] + [v for o in plant.out for v in o] + list(plant.ref))
        self.s.append([list(v) for v in s])
        self.coord.append(network.coordination_rows(k))


def trace(scenario, engine, fmu_dir=None):
    plant = make_plant(scenario, engine, fmu_dir)
    tr = Trace()
    try:
        run(scenario, plant, make_network(scenario), [tr])
    finally:
        plant.close()
    return np.array(tr.rows), tr


@pytest.mark.parametrize("u_max", ["1.0", "null"])
def test_fmu_engine_agrees_with_direct_engine_over_20_s(fmu_dir, paper, u_max):
    sc = load_scenario(paper, overrides=["simulation.t_end=20", f"controller.u_max={u_max}"])
    a, _ = trace(sc, "fmu", fmu_dir)
    b, _ = trace(sc, "direct")
    assert a.shape == (2001, 4 * 6 + 4 * 13 + 9)
    assert np.max(np.abs(a - b)) <= 1e-9


def test_zero_delay_link_sees_the_same_instant():
    # With a zero delay the receiver's coordination inputs use s_j(t_k) of the *same* step: no lag.
    sc = load_scenario(Path(__file__).parent / "data" / "two_zero_delay.yaml")
    _, tr = trace(sc, "direct")
    for k in range(len(tr.s)):
        s2 = np.array(tr.s[k][1])
        K, S1, S2, S3, Phi = tr.coord[k][0]
        assert K == 6.0
        np.testing.assert_array_equal([S1, S2, S3], 4.0 * s2)
        assert Phi == pytest.approx(0.04 * np.sqrt(np.linalg.norm(s2)), rel=1e-15)
        assert tr.coord[k][1] == [0.0, 0.0, 0.0, 0.0, 0.0]      # sat2 receives nothing


def test_delayed_neighbour_value_is_interpolated_from_the_history(paper):
    sc = load_scenario(paper, overrides=["simulation.t_end=3", "controller.u_max=null"])
    _, tr = trace(sc, "direct")
    h = sc.simulation.h
    t = np.arange(sc.simulation.n_steps + 1) * h
    ev = sc.network.evaluate(t)
    s = np.array(tr.s)                       # (steps, n, 3)
    links = sc.network.links
    k = 250                                  # t = 2.5 s
    for r in range(4):
        want = np.zeros(3)
        for i, l in enumerate(links):
            if l.receiver != r:
                continue
            tau = max(t[k] - max(ev["delay"][k, i], 0.0), 0.0)
            sj = np.array([np.interp(tau, t[:k + 1], s[:k + 1, l.sender, c]) for c in range(3)])
            want += ev["k_j"][k, i] * sj
        np.testing.assert_allclose(tr.coord[k][r][1:4], want, rtol=1e-9, atol=1e-12)
