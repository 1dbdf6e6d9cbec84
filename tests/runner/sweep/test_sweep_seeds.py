"""Seed derivation: run k depends on (master seed, k) only, and run K alone reproduces row K."""
import json

import numpy as np
import pandas as pd
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.scenario import load_scenario
from swarm_fmu.scenario.draws import stream
from swarm_fmu_runner.cli.swarm_run import main as sweep_main
from swarm_fmu_runner.sweep.plan import Planner, run_seed

SWEEP = """\
runs: 4
seed: 7
disperse:
  - inertia: {moments: [0.8, 1.2], rotate_deg: 10}
  - attitude: uniform
  - delay: {scale: [0.5, 1.5], per: link}
  - {set: satellites.*.omega0, normal: {mean: [0, 0, 0], std: 0.2}}
"""


def test_run_seed_is_the_spawned_child():
    children = np.random.SeedSequence(2013).spawn(10)
    for k in (0, 3, 9):
        assert run_seed(2013, k) == children[k].generate_state(1, np.uint32)[0]
        a = stream(2013, k).random(5)
        assert np.array_equal(a, np.random.default_rng(children[k]).random(5))
    assert run_seed(2013, 1) != run_seed(2013, 2) and run_seed(1, 0) != run_seed(2, 0)


def test_a_plan_depends_on_its_index_only(sweep_file):
    sc = load_scenario(sweep_file(SWEEP))
    all_plans = [Planner(sc).plan(k) for k in range(4)]
    alone = Planner(sc).plan(2)
    assert alone == all_plans[2]
    assert len({p.seed for p in all_plans}) == 4
    # more runs, a different grid or a new dispersion at the end do not change run 2's draws
    more = load_scenario(sweep_file(SWEEP.replace("runs: 4", "runs: 40")
                                    + "  - disturbance: {scale: [0.5, 1.5]}\n", name="more"))
    p = Planner(more).plan(2)
    assert {k: v for k, v in p.values.items() if not k.startswith("disturbance")} == alone.values
    assert p.seed == alone.seed


def test_run_k_alone_reproduces_row_k(sweep_file, fmu_dir, tmp_path, swarm_run, table):
    path = sweep_file(SWEEP)
    out = tmp_path / "out"
    assert swarm_run(path, "--workers", 0, "-o", out, "--fmu-dir", fmu_dir, "-q") == 0
    full = table(out / "summary.csv")
    first = pd.read_csv(out / "summary.csv")
    mcap2 = read_mcap(out / "run-0002.mcap")["/sat/sat2/state"]
    # --set sweep.only=K (swarm-run as it is) and --run-index K (swarm-run --run-index)
    assert swarm_run(path, "--set", "sweep.only=2", "-o", out, "--fmu-dir", fmu_dir, "-q") == 0
    only = table(out / "summary-only.csv")
    pd.testing.assert_frame_equal(only.reset_index(drop=True), full.iloc[[2]].reset_index(drop=True),
                                  check_exact=True)
    assert sweep_main([str(path), "--run-index", "3", "--run-index", "1", "-o", str(out),
                       "--fmu-dir", str(fmu_dir), "-q"]) == 0
    only = table(out / "summary-only.csv")
    pd.testing.assert_frame_equal(only, full.iloc[[1, 3]].reset_index(drop=True), check_exact=True)
    assert pd.read_csv(out / "summary.csv").equals(first)              # the full table is kept
    pd.testing.assert_frame_equal(read_mcap(out / "run-0002.mcap")["/sat/sat2/state"], mcap2, check_exact=True)


def test_the_overrides_column_remakes_the_run_with_plain_swarm_run(sweep_file, fmu_dir, tmp_path, swarm_run):
    path = sweep_file(SWEEP)
    out = tmp_path / "out"
    assert swarm_run(path, "--set", "sweep.only=1", "-o", out, "--fmu-dir", fmu_dir, "-q") == 0
    row = pd.read_csv(out / "summary-only.csv").iloc[0]
    sets = [a for o in json.loads(row["overrides"]) for a in ("--set", o)]
    assert sets[1] == "sweep=null"
    assert swarm_run(path, *sets, "-o", tmp_path / "plain.mcap", "--fmu-dir", fmu_dir, "-q") == 0
    a = read_mcap(out / "run-0001.mcap")
    b = read_mcap(tmp_path / "plain.mcap")
    for topic in ("/sat/sat1/state", "/sat/sat4/state", "/pairs"):
        pd.testing.assert_frame_equal(a[topic], b[topic], check_exact=True)


@pytest.mark.parametrize("text,where", [
    ("runs: 2\nonly: 5\n", "sweep.only"),
    ("runs: 0\n", "sweep.runs"),
    ("seed: -1\n", "sweep.seed"),
])
def test_bad_run_counts_and_indices(sweep_file, text, where):
    from swarm_fmu.scenario import ScenarioError
    with pytest.raises(ScenarioError) as info:
        load_scenario(sweep_file(text))
    assert [p.key_path for p in info.value.problems] == [where]
