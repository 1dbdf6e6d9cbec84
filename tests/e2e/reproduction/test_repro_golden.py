"""Golden numbers of the cases that settle robustly, so that a change that moves them fails.

All at the scenarios' h = 0.01 s, direct engine (bit-identical to the FMU engine), settling by
swarm_fmu.analysis.settling_time on every step, as docs/reproduction-tables.md reports them.

Tolerances, and why they are tight enough:
- settling +-0.02 s = two control periods. The settling instant is a grid time, so rounding
  noise cannot move it unless a crossing is marginal; every real change we tried moves it by
  far more (d0 x 2: 6.13 -> 5.16 s; k^j 4 -> 3: 6.13 -> 4.09 s; h 0.01 -> 0.02: 6.13 -> 6.14 s is
  the smallest effect seen, and even that shows up in the floors).
- floors (max error over the last 10 s) within a factor 2: the floor is sgn chattering, its
  max over a window fluctuates by some 10-30 % between neighbouring settings, while the
  effects it must catch are larger (floor ~ h^1.5: h x 2 gives x 2.8; d0 x 2 gives x 2.4).
- The saturated coordinated cases are not here on purpose: they are chaotic in h and d0
  (docs/reproduction.md), a golden number for them would pin noise.
"""
from pathlib import Path

import pytest

from swarm_fmu_runner.reproduce.measures import swarm_floor, swarm_settling, worst

SCEN = Path(__file__).resolve().parents[3] / "scenarios"

TOLS = ("1.0", "0.1", "0.01")

# satellite -> settling at 1 / 0.1 / 0.01 deg (s)
GOLDEN = {
    "paper-nolimit": {
        "sats": {"sat1": (3.38, 5.02, 5.73), "sat2": (3.20, 4.54, 5.56),
                 "sat3": (3.72, 5.12, 6.13), "sat4": (3.60, 4.89, 5.87)},
        "pairs_worst": (3.55, 4.95, 6.11), "floor_e": 0.00231, "floor_ij": 0.00175},
    "paper-nolimit-k0": {
        "sats": {"sat1": (38.11, 38.61, 38.82), "sat2": (33.02, 33.50, 33.71),
                 "sat3": (66.08, 67.00, 67.21), "sat4": (59.81, 60.48, 60.69)},
        "pairs_worst": (66.08, 67.00, 67.21), "floor_e": 0.00166, "floor_ij": 0.00187},
    # the paper's literal no-coordination case (|u| <= 1): settles, and is robust in h
    # (83.22-83.27 s for h = 0.02 ... 0.001)
    "paper-k0": {
        "sats": {"sat1": (50.78, 51.86, 52.21), "sat2": (20.52, 22.63, 22.94),
                 "sat3": (81.80, 82.72, 83.25), "sat4": (50.79, 52.17, 52.38)},
        "pairs_worst": (81.80, 82.72, 83.25), "floor_e": 0.00113, "floor_ij": 0.00128},
}
SETTLE_TOL = 0.02
FLOOR_FACTOR = 2.0


@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_settling_times_per_satellite(run_result, case):
    r = run_result(case)
    assert r["status"] == "ok" and r["h"] == 0.01
    for sat, expected in GOLDEN[case]["sats"].items():
        got = [r["satellites"][sat]["settling"][t] for t in TOLS]
        assert None not in got, (sat, got)
        assert got == pytest.approx(expected, abs=SETTLE_TOL), (case, sat)


@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_settling_times_of_the_pairs(run_result, case):
    r = run_result(case)
    got = [worst(r, "pairs", "settling", float(t)) for t in TOLS]
    assert got == pytest.approx(GOLDEN[case]["pairs_worst"], abs=SETTLE_TOL)


@pytest.mark.parametrize("case", sorted(GOLDEN))
def test_error_floors(run_result, case):
    r = run_result(case)
    for group, key in (("satellites", "floor_e"), ("pairs", "floor_ij")):
        got, want = swarm_floor(r, group), GOLDEN[case][key]
        assert want / FLOOR_FACTOR <= got <= want * FLOOR_FACTOR, (case, group, got, want)


def test_coordination_is_what_makes_the_unlimited_swarm_fast(run_result):
    # The paper's qualitative claim (coordination shortens settling, 55 -> 38 s) holds without
    # the limit, by an order of magnitude more than the paper says.
    fast = worst(run_result("paper-nolimit"), "satellites", "settling", 0.01)
    slow = worst(run_result("paper-nolimit-k0"), "satellites", "settling", 0.01)
    assert slow > 5 * fast


def test_literal_scenario_1_does_not_settle_in_100_s(run_result):
    # The measured headline mismatch: with |u_k| <= 1 N m the coordinated swarm is still
    # tumbling at t = 100 s, the torque saturated at (nearly) every step.
    r = run_result("paper")
    assert all(m["settling"]["1.0"] is None for m in r["satellites"].values())
    assert min(m["saturated_share"] for m in r["satellites"].values()) > 0.95


def _weak_coordination(ki):
    return ("simulation.t_end=300.0", f"network.link_defaults.k_i={ki!r}",
            f"network.definitions.k212={2 * ki / 3:.6g}*(mod(t, 7) <= 6)")


def test_weak_coordination_under_the_limit_is_the_papers_38_s(run_result):
    # k^i = 0.1 on every link (k^j = 2/3 k^i) under |u| <= 1 N m: 38.47 s to 0.01 deg, robust
    # (38.47-38.52 s over h = 0.02, 2 substeps, 1e-12 changes of initial states), faster than no
    # coordination (83.25 s) and than the paper's k^i = 6 (about 199 s, not robust).
    r = run_result("paper", *_weak_coordination(0.1))
    assert r["status"] == "ok"
    assert swarm_settling(r, 0.01) == pytest.approx(38.47, abs=0.1)
    assert swarm_settling(r, 1.0) == pytest.approx(37.33, abs=0.1)
    assert swarm_settling(r, 0.01) < swarm_settling(run_result("paper-k0"), 0.01) / 2


def test_the_hold_rule_refuses_an_entry_at_the_end_of_the_run(run_result):
    # d0 x 4 without coordination: the floor (9e-3 deg) sits just under 0.01 deg, and the last
    # excursion above it is at 99.88 s of 100 s. Without the hold that read "settled at 99.88 s".
    from swarm_fmu_runner.reproduce.cases import d0_overrides
    r = run_result("paper-nolimit-k0", *d0_overrides(SCEN, "paper-nolimit-k0.yaml", 4))
    assert swarm_settling(r, 0.1) == pytest.approx(18.47, abs=SETTLE_TOL)
    assert swarm_settling(r, 0.01) is None
