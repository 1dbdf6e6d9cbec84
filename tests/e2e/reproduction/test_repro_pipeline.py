"""`make reproduce` without its 5 minutes: the job list, and every sweep figure and table drawn from
results shaped like the real ones (one tiny run standing in for every job)."""
import copy

import pytest

from pathlib import Path

from swarm_fmu_runner.reproduce import cases as rc

SCEN = Path(__file__).resolve().parents[3] / "scenarios"


def test_job_list_is_complete_and_unique():
    jobs = rc.all_jobs(SCEN)
    keys = [j.key for j in jobs]
    assert len(keys) == len(set(keys))
    assert all(j.path.is_file() for j in jobs)
    cases = {j.key for j in jobs if j.group == "case"}
    assert cases == set(rc.CASES) | {c.replace("paper", "paper-nolimit", 1) for c in rc.CASES}
    for stem, _, _, names in rc.PAPER_FIGURES:
        assert set(names) <= cases
    assert {j.group for j in jobs} == {"case", "umax", "h", "d0", "ki", "reading", "dist2-d0", "engine", "band"}
    assert {0.01, 0.03, 0.1} <= {j.param for j in jobs if j.group == "ki"}     # the weak-coordination end
    bands = [j for j in jobs if j.group == "band"]
    assert len(bands) == len(rc.BAND_KEYS) * len(rc.ENSEMBLE)
    assert {j.meta["base"] for j in bands} == set(rc.BAND_KEYS)


@pytest.fixture(scope="module")
def deduped():
    return rc.dedupe(rc.all_jobs(SCEN))


def test_identical_runs_are_run_once_and_only_those(deduped):
    unique, aliases = deduped
    jobs = {j.key: j for j in rc.all_jobs(SCEN)}
    assert not any(jobs[k].mcap for k in aliases)                 # every case writes its own log
    assert aliases["ki:paper-nolimit:3"] == "paper-nolimit-k3-2"  # the --set form is the file
    assert aliases["h:paper:0.001"] == "paper-h1ms"
    assert "paper-k6-4" not in aliases and "umax:paper:None" not in aliases
    assert len(unique) + len(aliases) == len(jobs)


def test_budget_of_the_job_list(deduped):
    # ~1.5-2 s of one core per 1e4 steps on the direct engine: keep `make reproduce` well under
    # 10 min on 2 cores even when the machine is shared (3.7e6 with the ensembles: 276 s of runs
    # measured on 2 shared cores).
    assert sum(j.cost() for j in deduped[0]) < 4.5e6


@pytest.fixture(scope="module")
def fake_results(tiny_mcap):
    _, tiny = tiny_mcap
    results = {}
    for j in rc.all_jobs(SCEN):
        r = copy.deepcopy(tiny)
        r.update(key=j.key, group=j.group, param=j.param, meta=j.meta, scenario_file=j.scenario)
        results[j.key] = r
    return results


def test_sweep_figures_and_tables(fake_results, tmp_path):
    from swarm_fmu_runner.reproduce import __main__ as reproduce
    from swarm_fmu_runner.reproduce.demand import demand_table
    from swarm_fmu_runner.reproduce.tables import write_tables
    from swarm_fmu.scenario.loader import load_scenario
    written = reproduce.sweep_figures(fake_results, tmp_path)
    assert [p.name for p in written] == ["sweep_umax.png", "sweep_h.png", "sweep_d0.png", "sweep_ki.png", "tolerance.png"]
    assert all(p.stat().st_size > 10_000 for p in written)
    md = tmp_path / "tables.md"
    write_tables(fake_results, md, rc.TOLERANCES, reproduce.tolerance_keys(), reproduce.REMARK7_CANDIDATES,
                 demand_table(load_scenario(SCEN / "paper.yaml")), 1.0)
    text = md.read_text()
    assert "## Torque-limit sweep" in text and "| sat4 |" in text and "identical measures" in text
    assert "## How robust each settling time is" in text and "for at least 1 s before the end" in text


def test_manifold_demand_exceeds_what_one_newton_metre_can_give():
    # The cause of the saturated non-settling: on s = 0 the manifold asks for ~3 rad/s at t = 0,
    # and reaching that at |u_k| <= 1 N m takes longer than 40 s for every satellite.
    from swarm_fmu_runner.reproduce.demand import demand, manifold_rate
    from swarm_fmu.scenario.loader import load_scenario
    rows = demand(load_scenario(SCEN / "paper.yaml"))
    assert all(r["omega_req0"] > 2.5 and r["t_reach_bound_s"] > 40 for r in rows)
    assert float(manifold_rate(1.0, 0.6, 0.8, 5 / 7)) == pytest.approx(2.8)
