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


def test_basilisk_hub_and_the_dynamics_fmu_agree_over_100_s(fmu_dir):
    # Basilisk (bsk 2.12.1, test extra) integrates its spacecraft hub with RK4 and switches the
    # MRP to the shadow set after each step, as SatelliteDynamics does: under the same torque,
    # held over every step, and the same disturbance they must agree to rounding.
    pytest.importorskip("Basilisk", reason="bsk (Basilisk) is not installed: pip install --no-deps bsk==2.12.1 colorama==0.4.6, as make test does")
    from Basilisk.simulation import extForceTorque, spacecraft
    from Basilisk.utilities import SimulationBaseClass, macros
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    J = [[10.0, 0.0, 4.0], [0.0, 15.0, 0.0], [4.0, 0.0, 20.0]]     # the paper's J01
    sigma0, omega0 = [0.2, 0.2, -0.2], [0.45, -0.43, 0.77]
    u, d = [0.01, -0.02, 0.015], [0.12, -0.16, 0.12]
    h, n = 0.01, 10_000

    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("dyn").addTask(sim.CreateNewTask("step", macros.sec2nano(h)))
    hub = spacecraft.Spacecraft()
    hub.hub.mHub = 1.0
    hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    hub.hub.IHubPntBc_B = J
    hub.hub.sigma_BNInit = [[x] for x in sigma0]
    hub.hub.omega_BN_BInit = [[x] for x in omega0]
    ext = extForceTorque.ExtForceTorque()
    ext.extTorquePntB_B = [[a + b] for a, b in zip(u, d)]
    hub.addDynamicEffector(ext)
    rec = hub.scStateOutMsg.recorder()
    for m in (hub, ext, rec):
        sim.AddModelToTask("step", m)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(n * h))
    sim.ExecuteSimulation()
    bsk = np.concatenate([np.array(rec.sigma_BN), np.array(rec.omega_BN_B)], axis=1)
    assert bsk.shape == (n + 1, 6)

    unzip = extract(str(Path(fmu_dir) / "SatelliteDynamics.fmu"))
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="dynamics")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        params = {**{f"J[{i + 1}]": x for i, x in enumerate(v for row in J for v in row)},
                  **{f"sigma0[{i + 1}]": x for i, x in enumerate(sigma0)},
                  **{f"omega0[{i + 1}]": x for i, x in enumerate(omega0)},
                  **{f"disturbance_B[{i + 1}]": x for i, x in enumerate(d)},
                  **{f"torque_B[{i + 1}]": x for i, x in enumerate(u)}}
        fmu.setReal([vr[k] for k in params], list(params.values()))
        fmu.exitInitializationMode()
        out = [vr[f"sigma_BN[{i}]"] for i in (1, 2, 3)] + [vr[f"omega_BN_B[{i}]"] for i in (1, 2, 3)]
        ours = [fmu.getReal(out)]
        for k in range(n):
            fmu.doStep(k * h, h)
            ours.append(fmu.getReal(out))
        switches = fmu.getInteger([vr["shadow_switches"]])[0]
        fmu.terminate()
    finally:
        fmu.freeInstance()
    assert switches >= 1                      # the shadow-set rule is exercised
    assert np.max(np.abs(np.array(ours) - bsk)) <= 1e-11


@pytest.mark.parametrize("count, given, want, n_pairs", [
    (4, None, "all", 6), (16, None, "all", 120), (17, None, "links", 17), (17, "all", "all", 136),
    (64, None, "links", 64), (8, "links", "links", 8), (8, "none", "none", 0)])
def test_output_pairs_selects_the_logged_and_tabled_pairs(tmp_path, count, given, want, n_pairs):
    from swarm_fmu.mcaplog import McapRecorder
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.sinks import McapSink
    from swarm_fmu_runner.summary_sink import SummarySink, selected_pair_names
    sets = [f"satellites.generate.count={count}", "simulation.t_end=0.02"]
    sc = load_scenario(ROOT / "scenarios" / "ring-64.yaml", sets + ([f"output.pairs={given}"] if given else []))
    assert sc.output.pairs == want
    names = selected_pair_names(sc)
    assert len(names) == n_pairs and len(SummarySink(sc).table_pairs) == n_pairs
    rec = McapRecorder(tmp_path / "x.mcap", satellites=[s.name for s in sc.satellites],
                       links=[(l.sender_name, l.receiver_name) for l in sc.network.links], pairs=names)
    assert list(rec.pair_names) == names
    assert (McapSink(rec, 1, 2).pairs is None) == (want == "all")
    rec.close("ok")
