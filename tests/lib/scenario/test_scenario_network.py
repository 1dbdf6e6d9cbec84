"""Generated topologies, link-local names, grid evaluation and Theorem 1 warnings."""
import textwrap

import numpy as np
import pytest

from swarm_fmu.scenario import load_scenario

SAT = "  - {{name: {n}, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], sigma0: [0, 0, 0], omega0: [0, 0, 0]}}\n"


def scenario(network: str, n_sats=4, sim="{t_end: 10, h: 0.01}") -> str:
    sats = "".join(SAT.format(n=f"s{k}") for k in range(1, n_sats + 1))
    return (f"name: net\nsatellites:\n{sats}"
            "controller: {a: 1, b: 1, alpha: 0.75, d0: 0.1}\n"
            "reference: {sigma0: [0, 0, 0], omega: {amplitude: [0, 0, 0], period: [1, 1, 1]}}\n"
            f"simulation: {sim}\n" + textwrap.dedent(network))


def pairs(sc):
    return [(lk.sender_name, lk.receiver_name) for lk in sc.network.links]


NET = """\
network:
  topology: {{kind: {kind}}}
  link_defaults: {{k_i: 6, k_j: 4, k_s: k_j/100, delay: 0.1*i + 0.01*j}}
"""


def test_ring(write):
    sc = load_scenario(write(scenario(NET.format(kind="ring"))))
    assert pairs(sc) == [("s1", "s2"), ("s2", "s3"), ("s3", "s4"), ("s4", "s1")]


def test_ring_of_two_and_of_one(write):
    assert pairs(load_scenario(write(scenario(NET.format(kind="ring"), n_sats=2)))) == [("s1", "s2"), ("s2", "s1")]
    assert pairs(load_scenario(write(scenario(NET.format(kind="ring"), n_sats=1)))) == []


def test_star(write):
    sc = load_scenario(write(scenario(NET.format(kind="star"))))
    assert sorted(pairs(sc)) == sorted([("s1", "s2"), ("s2", "s1"), ("s1", "s3"), ("s3", "s1"),
                                        ("s1", "s4"), ("s4", "s1")])


def test_complete_and_i_j_are_one_based_receiver_sender(write):
    sc = load_scenario(write(scenario(NET.format(kind="complete"))))
    assert len(sc.network.links) == 12 and len(set(pairs(sc))) == 12
    v = sc.network.evaluate(np.array([0.0, 5.0]))
    for col, lk in enumerate(sc.network.links):
        i, j = lk.receiver + 1, lk.sender + 1
        np.testing.assert_allclose(v["delay"][:, col], 0.1 * i + 0.01 * j)
    np.testing.assert_allclose(v["k_s"], 0.04)


def test_unknown_topology_and_missing_defaults(write, problems_of):
    probs = problems_of(write(scenario("network:\n  topology: {kind: mesh}\n")))
    assert len(probs) == 1 and "unknown topology 'mesh'" in str(probs[0]) and probs[0].key_path == "network.topology.kind"
    probs = problems_of(write(scenario("network:\n  topology: {kind: ring}\n  link_defaults: {k_j: 1}\n")))
    assert [p.key_path for p in probs] == ["network.link_defaults.k_i"]
    assert "generated links take it from link_defaults" in probs[0].message
    probs = problems_of(write(scenario("network:\n  topology: {shape: ring}\n")))
    assert {p.key_path for p in probs} == {"network.topology.shape", "network.topology"}


def test_link_keys_default_delay_and_k_s_zero(write):
    sc = load_scenario(write(scenario("network:\n  links:\n    - {from: s1, to: s2, k_i: 1, k_j: 0.5}\n")))
    lk = sc.network.links[0]
    assert (lk.sender, lk.receiver) == (0, 1) and lk.delay.source == "0" and lk.k_s.source == "0"
    assert sc.warnings == ()


def test_missing_k_i_on_a_link(write, only_problem):
    p = only_problem(write(scenario("network:\n  links:\n    - {from: s1, to: s2, k_j: 0.5}\n")))
    assert p.key_path == "network.links.0.k_i" and p.message == "missing required key"


def test_rate_warning_and_theorem_1_warning(write):
    net = """\
        network:
          links:
            - {from: s1, to: s2, k_i: 6, k_j: 4, delay: 2*t}
            - {from: s2, to: s1, k_i: 3, k_j: 4, delay: 0.5}
            - {from: s3, to: s1, k_i: 6, k_j: 4, delay: 0.6*t}
        """
    sc = load_scenario(write(scenario(net)))
    rate = [w for w in sc.warnings if "dT/dt reaches" in w]
    assert len(rate) == 1 and "link s1 -> s2: dT/dt reaches 2" in rate[0] and "needs dT/dt < 1" in rate[0]
    thm = [w for w in sc.warnings if "Theorem 1 gain condition" in w]
    assert len(thm) == 1
    # s1 -> s2: (1-2)*36 = -36 < 16 is the worst; s2 -> s1: 9 < 16; s3 -> s1: 0.4*36 = 14.4 < 16
    assert "fails on 3 links; worst: s1 -> s2" in thm[0] and "k_j^2 = 16" in thm[0]
    assert ":12:7: network.links.0:" in thm[0]


def test_gain_condition_boundary(write):
    ok = "network:\n  links:\n    - {from: s1, to: s2, k_i: 4, k_j: 4, delay: 0}\n"
    assert load_scenario(write(scenario(ok))).warnings == ()      # (1 - 0) 16 >= 16
    bad = "network:\n  links:\n    - {from: s1, to: s2, k_i: 3.99, k_j: 4, delay: 0}\n"
    (w,) = load_scenario(write(scenario(bad))).warnings
    assert "fails on 1 link;" in w and "= 15.92 < k_j^2 = 16" in w
    off = "network:\n  links:\n    - {from: s1, to: s2, k_i: 1, k_j: 4*(t > 20), delay: 0}\n"
    assert load_scenario(write(scenario(off))).warnings == ()     # k_j = 0 on the whole grid [0, 10]


def test_negative_delay_warning_and_shared_default_grouping(write):
    net = """\
        network:
          link_defaults: {k_i: 6, k_j: 4, delay: 0.5*sin(t)}
          topology: {kind: ring}
        """
    sc = load_scenario(write(scenario(net)))
    (w,) = sc.warnings
    assert "delay is negative on" in w and "clamped to 0" in w and "(and on 3 more links)" in w
    assert "network.link_defaults.delay" in w


def test_delay_rate_uses_the_clamped_delay(write):
    net = "network:\n  links:\n    - {from: s1, to: s2, k_i: 6, k_j: 4, delay: 5 - 2*t}\n"
    warnings = load_scenario(write(scenario(net))).warnings
    assert len(warnings) == 1 and "negative" in warnings[0]   # falling delay: dT/dt = -2 or 0


def test_large_grid_is_sampled(write):
    net = "network:\n  links:\n    - {from: s1, to: s2, k_i: 6, k_j: 4, delay: 0.1}\n"
    sc = load_scenario(write(scenario(net, n_sats=2, sim="{t_end: 2000, h: 0.001}")))
    assert sc.simulation.n_steps == 2_000_000
    assert any("sampled on 200001 of the 2000001 grid points" in w for w in sc.warnings)


def test_network_evaluate_shapes_and_link_evaluate(write):
    sc = load_scenario(write(scenario(NET.format(kind="ring"))))
    t = np.linspace(0, 10, 11)
    v = sc.network.evaluate(t)
    assert all(v[k].shape == (11, 4) and v[k].dtype == np.float64 for k in ("delay", "k_i", "k_j", "k_s"))
    one = sc.network.links[2].evaluate(t)
    np.testing.assert_array_equal(one["delay"], v["delay"][:, 2])
    empty = load_scenario(write(scenario(""))).network
    assert empty.links == () and empty.evaluate(t)["k_i"].shape == (11, 0)


def test_definitions_can_be_numbers_and_use_each_other(write):
    net = """\
        network:
          definitions: {K: 6, half: K/2, wave: half*(1 + sin(t))}
          links:
            - {from: s1, to: s2, k_i: K, k_j: wave(t - 1), delay: 0}
        """
    sc = load_scenario(write(scenario(net)))
    v = sc.network.evaluate(np.array([1.0, 1 + np.pi / 2]))
    np.testing.assert_allclose(v["k_j"][:, 0], [3.0, 6.0])
    assert dict(sc.network.definitions) == {"K": "6", "half": "K/2", "wave": "half*(1 + sin(t))"}


@pytest.mark.parametrize("bad, fragment", [
    ("definitions: {2k: 1}", "not a valid definition name"),
    ("definitions: {pi: 3}", "reserved"),
    ("definitions: {a: [1]}", "a number or an expression"),
    ("definitions: [1]", "a mapping name: expression"),
    ("link_defaults: 3", "expected a mapping"),
])
def test_bad_definitions_section(write, problems_of, bad, fragment):
    probs = problems_of(write(scenario(f"network:\n  {bad}\n")))
    assert any(fragment in str(p) for p in probs), probs
