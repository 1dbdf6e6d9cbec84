"""The paper's variants are paper.yaml plus exactly the stated change (loader-level, no runs)."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu.scenario.loader import ScenarioError, load_scenario

SCEN = Path(__file__).resolve().parents[3] / "scenarios"


def load(name):
    return load_scenario(SCEN / f"{name}.yaml")


@pytest.fixture(scope="module")
def base():
    return load("paper")


def _kj_amplitude(sc):
    return float(np.max(sc.network.evaluate(np.linspace(0, 100, 1001))["k_j"]))


def test_dist2_doubles_every_disturbance_only(base):
    sc = load("paper-dist2")
    for a, b in zip(base.satellites, sc.satellites):
        assert np.allclose(np.array(b.disturbance), 2 * np.array(a.disturbance))
        assert (a.J0, a.dJ, a.sigma0, a.omega0) == (b.J0, b.dJ, b.sigma0, b.omega0)
    assert sc.network.evaluate([1.0])["k_j"].tolist() == base.network.evaluate([1.0])["k_j"].tolist()


def test_ab_changes_a_and_b_only(base):
    sc = load("paper-ab")
    c0, c = base.satellites[0].controller, sc.satellites[0].controller
    assert (c.a, c.b) == (1.2, 1.6) and (c.alpha, c.d0, c.u_max) == (c0.alpha, c0.d0, c0.u_max)


@pytest.mark.parametrize("name, k_i, k_j", [("paper-k3-2", 3, 2), ("paper-k6-3", 6, 3), ("paper-k6-4", 6, 4)])
def test_weight_cases(base, name, k_i, k_j):
    sc = load(name)
    t = np.linspace(0, 100, 10001)
    ev, ev0 = sc.network.evaluate(t), base.network.evaluate(t)
    assert np.all(ev["k_i"] == k_i)
    assert _kj_amplitude(sc) == k_j
    # same switching pattern and delays as Scenario 1, k_s = k_j / 100
    assert np.array_equal(ev["k_j"] > 0, ev0["k_j"] > 0)
    assert np.array_equal(ev["delay"], ev0["delay"])
    assert np.allclose(ev["k_s"], ev["k_j"] / 100)


def test_k_i_zero_is_refused_so_k0_has_no_links(base):
    with pytest.raises(ScenarioError, match="k_i > 0"):
        load_scenario(SCEN / "paper.yaml", ["network.link_defaults.k_i=0"])
    assert load("paper-k0").network.links == ()


@pytest.mark.parametrize("name", ["paper", "paper-dist2", "paper-ab", "paper-k0", "paper-k3-2",
                                  "paper-k6-3", "paper-k6-4", "paper-h1ms"])
def test_nolimit_twin_differs_only_in_u_max(name):
    a, b = load(name), load(name.replace("paper", "paper-nolimit", 1))
    assert all(s.controller.u_max == 1.0 for s in a.satellites)
    assert all(s.controller.u_max is None for s in b.satellites)
    assert [dataclasses.replace(s.controller, u_max=None) for s in a.satellites] == \
        [s.controller for s in b.satellites]
    assert a.simulation == b.simulation and len(a.network.links) == len(b.network.links)


def test_h1ms(base):
    sc = load("paper-h1ms")
    assert sc.simulation.h == 0.001 and sc.simulation.t_end == base.simulation.t_end
    assert sc.simulation.h * sc.simulation.log_every == pytest.approx(base.simulation.h * base.simulation.log_every)
