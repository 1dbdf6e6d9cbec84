"""Worker-side FMU pool: instances re-used through fmi2Reset give the same numbers as fresh ones."""
import numpy as np

from swarm_fmu.scenario import load_scenario
from swarm_fmu.network.make import make_network
from swarm_fmu_runner.fmi import FmuError
from swarm_fmu_runner.master import run
from swarm_fmu_runner.plant_fmu import FmuPlant
from swarm_fmu_runner.summary_sink import SummarySink
from swarm_fmu_runner.sweep.worker import PlantPool, PooledFmuPlant, measure
from swarm_fmu.analysis import settling_time

PAPER = "scenarios/paper-nolimit.yaml"


def simulate(plant_factory, sc):
    plant = plant_factory(sc)
    summary = SummarySink(sc)
    try:
        run(sc, plant, make_network(sc), [summary])
        failure = None
    except FmuError as exc:
        failure = exc
    finally:
        plant.close()
    return summary.theta[:summary.steps].copy(), summary.sigma[:summary.steps].copy(), failure


def test_reset_instances_match_fresh_ones_bit_for_bit(fmu_dir):
    from swarm_fmu_fmus.build import fmu_paths
    root = __import__("pathlib").Path(__file__).resolve().parents[3]
    paths = fmu_paths(fmu_dir)
    scs = [load_scenario(root / PAPER, ov) for ov in (
        ["simulation.t_end=0.5"],
        ["simulation.t_end=0.5", "controller.a=1.2", "satellites.sat2.sigma0=[0.1, -0.7, 0.2]"],
        ["simulation.t_end=3", "simulation.h=0.5"],                   # diverges: a failed run
        ["simulation.t_end=0.5", "satellites.sat4.omega0=[0, 0, 0]", "satellites.sat1.dJ=null"],
    )]
    fresh = [simulate(lambda sc: FmuPlant(sc, paths), sc) for sc in scs]
    assert fresh[2][2] is not None and fresh[0][2] is None
    pool = PlantPool(paths)
    try:
        for rnd in range(3):
            for sc, ref in zip(scs, fresh):
                got = simulate(lambda sc: PooledFmuPlant(sc, paths, pool), sc)
                assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
                assert (got[2] is None) == (ref[2] is None)
                if ref[2] is not None:                    # the same failure, same time, same log
                    assert str(got[2]) == str(ref[2])
        assert pool.created == 9 and pool.reused == 9 * 11 and pool.dropped == 0
    finally:
        pool.close()


def test_measure_takes_the_worst_over_satellites_and_pairs(fmu_dir):
    root = __import__("pathlib").Path(__file__).resolve().parents[3]
    sc = load_scenario(root / PAPER, ["simulation.t_end=4"])
    from swarm_fmu_runner.plant_direct import DirectPlant
    plant, summary = DirectPlant(sc), SummarySink(sc)
    run(sc, plant, make_network(sc), [summary])
    m = measure(summary, sc.simulation.tolerances_deg)
    rows = summary.table()
    sats, pairs = rows[:4], rows[4:]

    def worst(rs, k):
        v = [r["settling"][k] for r in rs]
        return np.inf if None in v else max(v)
    for k, tol in enumerate(sc.simulation.tolerances_deg):
        assert m[f"settle_err_{tol:g}deg"] == worst(sats, k)
        assert m[f"settle_pair_{tol:g}deg"] == worst(pairs, k)
        assert m[f"settle_{tol:g}deg"] == max(worst(sats, k), worst(pairs, k))
    assert m["final_err_deg"] == max(r["final_deg"] for r in sats)
    assert m["final_pair_deg"] == max(r["final_deg"] for r in pairs)
    assert m["peak_torque"] == max(r["peak_torque"] for r in sats)
