"""scenarios/paper.yaml is Scenario 1 of the paper exactly (its numerical example)."""
import dataclasses
import math

import numpy as np
import pytest

from swarm_fmu.scenario import load_scenario

T = np.linspace(0.0, 100.0, 10001)
T12 = 0.8 + 0.5 * np.sin(T / 10) * np.cos(T / 5)


def k212(t):
    return np.where(np.mod(t, 7) <= 6, 4.0, 0.0)


@pytest.fixture(scope="module")
def sc():
    from pathlib import Path
    return load_scenario(Path(__file__).resolve().parents[3] / "scenarios" / "paper.yaml")


def test_top_level(sc):
    assert sc.name == "paper" and "Scenario 1" in sc.description
    assert [s.name for s in sc.satellites] == ["sat1", "sat2", "sat3", "sat4"]
    assert sc.output.path is None and sc.output_path == "out/paper.mcap"
    assert sc.source_path.endswith("scenarios/paper.yaml") and "Liang, Sun, Wang" in sc.source_text
    assert sc.overrides == () and "T12: 0.8 + 0.5*sin(t/10)*cos(t/5)" in sc.effective_text


def test_inertias_uncertainty_disturbances(sc):
    s1, s2, s3, s4 = sc.satellites
    assert s1.J0 == ((10, 0, 4), (0, 15, 0), (4, 0, 20))
    assert s2.J0 == ((12, 1, 0.5), (1, 14, 3), (0.5, 3, 22))
    assert s3.J0[0] == (15, 0.8, 2) and s4.J0[2] == (0, 0.8, 18)
    for s, scale in zip(sc.satellites, (0.3, 0.4, 0.25, 0.35)):
        np.testing.assert_allclose(s.dJ, scale * np.asarray(s.J0), rtol=1e-15)
        np.testing.assert_allclose(s.J, (1 + scale) * np.asarray(s.J0), rtol=1e-15)
    assert s1.disturbance == (0.12, -0.16, 0.12) and s2.disturbance == (0.14, -0.12, 0.17)
    assert s3.disturbance == (0.11, -0.08, 0.12) and s4.disturbance == (0.09, -0.15, 0.1)


def test_initial_states(sc):
    s1, s2, s3, s4 = sc.satellites
    assert s1.omega0 == (0.45, -0.43, 0.77) and s1.sigma0 == (0.2, 0.2, -0.2)
    assert s2.omega0 == (0.52, -0.26, 0.33) and s2.sigma0 == (0.3, 0.2, 0.3)
    assert s3.omega0 == (-0.26, 0.22, -0.13) and s3.sigma0 == (-0.2, 0.1, -0.1)
    assert s4.omega0 == (-0.37, -0.19, -0.23) and s4.sigma0 == (0.4, -0.2, 0.1)


def test_controller_and_auto_d0(sc):
    for s in sc.satellites:
        c = s.controller
        assert (c.manifold, c.a, c.b, c.eps, c.u_max, c.boundary_layer) == ("fsm", 0.6, 0.8, 1e-4, 1.0, 0.0)
        assert c.alpha == pytest.approx(5 / 7, rel=1e-15)
    d0 = [s.controller.d0 for s in sc.satellites]
    np.testing.assert_allclose(d0, [0.02867, 0.02623, 0.01371, 0.01843], atol=5e-6)


def test_auto_d0_matches_equations_section_5(sc):
    wmax, wdot = 0.1 * math.sqrt(3), math.sqrt((0.1 / 40) ** 2 + (0.1 / 50) ** 2 + (0.1 / 60) ** 2)
    for s in sc.satellites:
        nu = max(abs(x) for x in s.disturbance)
        dj = np.linalg.eigvalsh(np.asarray(s.dJ))[-1]
        lam = np.linalg.eigvalsh(np.asarray(s.J0))[0]
        ref = (2 / 4) * (math.sqrt(3) * nu + dj * (wmax ** 2 + wdot)) / lam
        assert s.controller.d0 == pytest.approx(ref, rel=1e-12)


def test_reference(sc):
    r = sc.reference
    assert r.sigma0 == (-0.5, -0.4, 0.3)
    want = np.stack([0.1 * np.cos(T / 40), -0.1 * np.sin(T / 50), -0.1 * np.cos(T / 60)], axis=-1)
    np.testing.assert_allclose(r.omega_d(T), want, atol=1e-15)
    dwant = np.stack([-0.1 / 40 * np.sin(T / 40), -0.1 / 50 * np.cos(T / 50),
                      0.1 / 60 * np.sin(T / 60)], axis=-1)
    np.testing.assert_allclose(r.omega_dot_d(T), dwant, atol=1e-15)
    assert r.omega_d_max == pytest.approx(0.1 * math.sqrt(3), rel=1e-15)
    assert r.omega_dot_d_max == pytest.approx(
        math.sqrt((0.1 / 40) ** 2 + (0.1 / 50) ** 2 + (0.1 / 60) ** 2), rel=1e-15)


# (sender, receiver) -> (delay offset w.r.t. T12, time shift of k212), from the paper's example
TABLE = {
    (2, 1): (0.0, 0.0), (3, 1): (-0.1, 1.0), (4, 1): (0.1, 1.3), (1, 2): (-0.2, 2.2),
    (3, 2): (-0.3, 0.3), (4, 2): (-0.5, 0.6), (1, 3): (0.4, 2.0), (2, 3): (-0.6, 0.4),
    (4, 3): (0.3, 2.6), (1, 4): (0.2, 3.0), (2, 4): (-0.4, 1.7), (3, 4): (-0.7, 0.8),
}


def test_all_twelve_links_delays_and_weights(sc):
    net = sc.network
    pairs = [(lk.sender + 1, lk.receiver + 1) for lk in net.links]
    assert sorted(pairs) == sorted(TABLE) and len(pairs) == 12
    for lk in net.links:
        assert lk.sender_name == f"sat{lk.sender + 1}" and lk.receiver_name == f"sat{lk.receiver + 1}"
    v = net.evaluate(T)
    assert set(v) == {"delay", "k_i", "k_j", "k_s"} and all(a.shape == (T.size, 12) for a in v.values())
    for col, (j, i) in enumerate(pairs):
        off, shift = TABLE[(j, i)]
        np.testing.assert_allclose(v["delay"][:, col], T12 + off, atol=1e-15, err_msg=f"T{i}{j}")
        np.testing.assert_array_equal(v["k_j"][:, col], k212(T - shift), err_msg=f"k^{j}_{i}{j}")
    np.testing.assert_array_equal(v["k_i"], 6.0)
    np.testing.assert_allclose(v["k_s"], v["k_j"] / 100, rtol=1e-15)


def test_spot_checks_T41_and_k4_34(sc):
    links = {(lk.sender_name, lk.receiver_name): lk for lk in sc.network.links}
    t41 = links[("sat1", "sat4")].evaluate(T)["delay"]
    np.testing.assert_allclose(t41, T12 + 0.2, atol=1e-15)       # T41(t) = T12(t) + 0.2
    k434 = links[("sat4", "sat3")].evaluate(T)["k_j"]
    np.testing.assert_array_equal(k434, k212(T - 2.6))           # k^4_34(t) = k^2_12(t - 2.6)
    assert k434[0] == 4.0 and k434[int(round(9.0 / 0.01))] == 0.0  # mod(6.4, 7) <= 6 fails at t = 9
    k313 = links[("sat3", "sat1")].evaluate(np.array([6.5, 7.5, 8.5]))["k_j"]
    assert k313.tolist() == [4.0, 0.0, 4.0]                      # k^3_13(t) = k^2_12(t - 1)
    # k^1_21(t) = k^2_12(t - 2.2): on at t = 0 (mod(-2.2, 7) = 4.8), off for t - 2.2 in (6, 7)
    assert links[("sat1", "sat2")].evaluate(np.array([0.0, 8.1, 8.7, 9.3]))["k_j"].tolist() == [4, 4, 0, 4]


def test_simulation(sc):
    s = sc.simulation
    assert (s.t_end, s.h, s.substeps, s.log_every, s.seed) == (100, 0.01, 1, 10, 0)
    assert s.tolerances_deg == (1, 0.1, 0.01) and s.n_steps == 10000
    np.testing.assert_allclose(s.times()[[0, 1, -1]], [0.0, 0.01, 100.0])


def test_warnings_are_the_negative_delays_only(sc):
    assert len(sc.warnings) == 4, sc.warnings
    for link in ("sat4 -> sat2", "sat2 -> sat3", "sat2 -> sat4", "sat3 -> sat4"):
        assert any(link in w and "clamped to 0" in w for w in sc.warnings), link
    assert all("paper.yaml:" in w for w in sc.warnings)


def test_records_are_frozen(sc):
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.satellites[0].controller.a = 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.simulation.h = 1.0
    with pytest.raises(TypeError):
        sc.network.definitions["T12"] = "0"
    assert isinstance(sc.satellites, tuple) and isinstance(sc.network.links, tuple)
    hash(sc.satellites[0])
    assert dict(sc.network.definitions) == {"T12": "0.8 + 0.5*sin(t/10)*cos(t/5)",
                                            "k212": "4*(mod(t, 7) <= 6)"}


def test_loading_twice_gives_equal_records(sc, paper_path):
    again = load_scenario(paper_path)
    assert again.satellites == sc.satellites and again.network.links == sc.network.links
