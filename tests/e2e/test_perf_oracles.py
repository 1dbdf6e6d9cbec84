"""Independent oracles for the benchmarks (issue 15): the monolithic numpy model of
benchmarks/monolith.py against the direct engine, and Basilisk's spacecraft hub against the
SatelliteDynamics FMU."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _module(name):
    spec = importlib.util.spec_from_file_location(f"_bench_{name}", ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_monolith_matches_the_direct_engine_over_1_s():
    paper = ROOT / "scenarios" / "paper.yaml"
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.master import run
    sc = load_scenario(paper, ["simulation.t_end=1"])
    rows = []
    run(sc, make_plant(sc, "direct"), make_network(sc),
        [lambda k, t, p, n, s: rows.append([v for x in p.x for v in x])])
    direct = np.array(rows).reshape(len(rows), 4, 6)
    mono = _module("monolith")
    for network in ("paper", None):        # the paper's formulas coded there; the scenario's tables
        k, s, w = mono.simulate(sc, network=network)
        assert k.tolist() == list(range(101))
        assert np.max(np.abs(np.concatenate([s, w], axis=2) - direct)) <= 1e-9
