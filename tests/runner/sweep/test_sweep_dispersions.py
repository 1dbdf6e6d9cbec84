"""Dispersions: every dispersed inertia symmetric, positive definite and physical; uniform
attitudes on SO(3); disturbance, delay and `set` dispersions do what they say."""
import math

import numpy as np
import pytest

from swarm_fmu.scenario import load_scenario, ScenarioError
from swarm_fmu.scenario.draws import Draw, inertia_ok, random_mrp, scale_dJ, scale_moments, stream
from swarm_fmu_runner.sweep.plan import Planner, PlanError


def physical(J):
    J = np.asarray(J)
    lam = np.linalg.eigvalsh(J)
    return np.array_equal(J, J.T) and lam[0] > 0 and lam[2] <= lam[0] + lam[1]


PAPER_J0 = [np.array(m, dtype=float) for m in (
    [[10, 0, 4], [0, 15, 0], [4, 0, 20]], [[12, 1, 0.5], [1, 14, 3], [0.5, 3, 22]],
    [[15, 0.8, 2], [0.8, 19, 1], [2, 1, 21]], [[13, 0.4, 0], [0.4, 14, 0.8], [0, 0.8, 18]])]


def test_scaled_moments_and_dJ_are_always_physical():
    rng = stream(1, 0)
    wide = Draw("uniform", 0.3, 1.7)            # wide enough that many raw draws are not physical
    for k in range(400):
        J0 = PAPER_J0[k % 4]
        J, drawn = scale_moments(J0 * 1.3, wide, 45.0, rng)
        assert physical(J) and inertia_ok(J) and 0 <= drawn["rotate_deg"] <= 45
        J, drawn = scale_dJ(J0, np.diag([-5.0, 3.0, 9.0]), Draw("uniform", 0.0, 3.0), rng)
        assert physical(J)
    thin = np.diag([1.0, 1.0, 1.99])             # nearly a rod: scale up the long axis and it breaks
    with pytest.raises(ValueError, match="no physical inertia"):
        scale_dJ(thin, np.diag([0.0, 0.0, 1.0]), Draw("uniform", 1.0, 2.0), rng)


def test_random_attitudes_are_uniform_on_so3():
    rng = stream(3, 0)
    sig = np.array([random_mrp(rng) for _ in range(20000)])
    assert np.all(np.linalg.norm(sig, axis=1) <= 1 + 1e-15)             # the short set
    theta = 4 * np.arctan(np.linalg.norm(sig, axis=1))                   # principal angle in [0, pi]
    # Haar measure: P(theta <= x) = (x - sin x) / pi
    for x in (0.5, 1.0, 2.0, 2.8):
        assert np.mean(theta <= x) == pytest.approx((x - math.sin(x)) / math.pi, abs=0.015)
    assert np.allclose(sig.mean(axis=0), 0, atol=0.01)


SWEEP = """\
runs: 24
seed: 5
disperse:
  - inertia: {{{inertia}}}
  - disturbance: {{scale: [0.5, 1.5], per: component}}
  - attitude: uniform
  - delay: {{scale: [0.5, 2.0]}}
  - {{set: satellites.*.omega0, uniform: {{low: [-0.1, -0.2, -0.3], high: [0.1, 0.2, 0.3]}}}}
  - {{set: controller.b, normal: [0.8, 0.01]}}
"""


@pytest.mark.parametrize("inertia", ["dJ_scale: [0.7, 1.3]", "moments: [0.6, 1.4], rotate_deg: 30"])
def test_every_dispersed_run_is_a_valid_physical_scenario(sweep_file, inertia):
    base_sc = load_scenario(sweep_file(SWEEP.format(inertia=inertia)))
    planner = Planner(base_sc)
    base = planner.base(0)
    seen = set()
    for k in range(24):
        plan = planner.plan(k)
        sc = planner.load(plan)                          # validated like any scenario
        assert sc.sweep is None and sc.simulation.seed == plan.seed
        for s, s0 in zip(sc.satellites, base.satellites):
            assert physical(np.asarray(s.J)) and s.J0 == s0.J0              # the controller's J0 kept
            assert s.controller.d0 == s0.controller.d0                       # redesign_d0: false
            f = [plan.values[f"disturbance_scale.{s.name}[{i}]"] for i in (1, 2, 3)]
            assert all(0.5 <= x <= 1.5 for x in f)
            assert np.allclose(s.disturbance, np.multiply(s0.disturbance, f), rtol=0, atol=1e-15)
            assert np.linalg.norm(s.sigma0) <= 1
            assert all(abs(w) <= b for w, b in zip(s.omega0, (0.1, 0.2, 0.3)))
            if "dJ_scale" in inertia:
                f = plan.values[f"dJ_scale.{s.name}"]
                assert 0.7 <= f <= 1.3 and np.allclose(s.dJ, f * np.asarray(s0.dJ), rtol=1e-14)
            seen.add(s.J)
        f = plan.values["delay_scale"]
        t = np.linspace(0, 0.5, 11)
        assert np.allclose(sc.network.evaluate(t)["delay"], f * base.network.evaluate(t)["delay"], rtol=1e-14)
        assert sc.satellites[0].controller.b == plan.values["controller.b"]
    assert len(seen) == 24 * 4                                                # all different


def test_redesign_d0_lets_auto_follow_the_draws(sweep_file):
    sc = load_scenario(sweep_file(SWEEP.format(inertia="dJ_scale: [0.7, 1.3]") + "redesign_d0: true\n"))
    planner = Planner(sc)
    run = planner.load(planner.plan(0))
    assert run.satellites[0].controller.d0 != planner.base(0).satellites[0].controller.d0


def test_per_link_delays_need_explicit_links(sweep_file):
    sc = load_scenario(sweep_file("disperse:\n  - delay: {scale: [0.5, 1.5], per: link}\n",
                                  extra="network: {links: null, topology: {kind: ring}, link_defaults: {k_j: 4}}\n"))
    with pytest.raises(PlanError, match="per: link needs explicit"):
        Planner(sc).plan(0)


@pytest.mark.parametrize("entry,where,message", [
    ("- {set: controler.a, uniform: [0, 1]}", "sweep.disperse.0.set", "not a scenario path"),
    ("- {set: controller.a, uniform: [2, 1]}", "sweep.disperse.0.uniform", "low > high"),
    ("- {set: controller.a, normal: {mean: 1, std: -1}}", "sweep.disperse.0.normal", "std < 0"),
    ("- {set: controller.*.a, uniform: [0, 1]}", "sweep.disperse.0.set", "every satellite"),
    ("- {inertia: {dJ_scale: [0.7, 1.3], moments: [1, 2]}}", "sweep.disperse.0.inertia", "exactly one"),
    ("- {disturbance: {scale: [0.5, 1.5], per: axis}}", "sweep.disperse.0.disturbance.per", "unknown"),
    ("- {attitude: gaussian}", "sweep.disperse.0.attitude", "got string"),
    ("- {attitude: uniform, delay: {scale: [1, 2]}}", "sweep.disperse.0", "one kind"),
    ("- {delay: {scale: {normal: {mean: [1, 1], std: 0}}}}", "sweep.disperse.0.delay.scale", "one number"),
])
def test_bad_dispersions_are_located(sweep_file, entry, where, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario(sweep_file(f"disperse:\n  {entry}\n"))
    probs = info.value.problems
    assert any(p.key_path == where and message in p.message for p in probs), "\n".join(map(str, probs))
    assert all(p.line > 0 and p.file.endswith("sw.yaml") for p in probs)


def test_grid_forms(sweep_file):
    sc = load_scenario(sweep_file("grid: {controller.a: [0.6, 1.2], controller.b: [0.8, 1.6]}\n"))
    assert sc.sweep.total == 4 and sc.sweep.grid[1] == (("controller.a", 0.6), ("controller.b", 1.6))
    sc = load_scenario(sweep_file("runs: 3\ngrid:\n  - {controller.a: 0.6, controller.b: 0.8}\n"
                                  "  - {controller.a: 1.2, controller.b: 1.6, controller.u_max: null}\n"))
    assert sc.sweep.total == 6 and sc.sweep.grid_point(4) == (("controller.a", 1.2), ("controller.b", 1.6),
                                                              ("controller.u_max", None))
    planner = Planner(sc)
    assert planner.load(planner.plan(5)).satellites[2].controller.a == 1.2
