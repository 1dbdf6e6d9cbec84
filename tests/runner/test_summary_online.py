"""SummarySink's online accumulators give the same floats as the whole-series formulas."""
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from swarm_fmu.analysis import relative_angle_deg, settling_times
from swarm_fmu.scenario import load_scenario
from swarm_fmu_runner.summary_sink import FLOOR_WINDOW_S, SummarySink, _PairwiseSum, floor_measures

from .conftest import PAPER


class FakePlant:
    """What SummarySink reads from a plant: out rows (torques, theta) and x rows (sigma)."""

    def __init__(self, n):
        self.out = [np.zeros(13) for _ in range(n)]
        self.x = [np.zeros(6) for _ in range(n)]


def feed(sink, theta, sigma, steps=None):
    plant = FakePlant(theta.shape[1])
    for k in range(theta.shape[0] if steps is None else steps):
        for i in range(theta.shape[1]):
            plant.out[i][12] = theta[k, i]
            plant.x[i][0:3] = sigma[k, i]
        sink(k, k * sink.h, plant, None, None)


def whole(t, err, tols, hold, floor_from):
    """The whole-array formulas (run_case's _measures, settling_times), per column."""
    tail = err[t >= floor_from]
    return {"settling": np.stack([settling_times(t, err, tol, hold) for tol in tols]),
            "final": err[-1], "floor": np.max(tail, axis=0), "median": np.median(tail, axis=0),
            "peak1": np.max(err[t >= 1.0], axis=0) if np.any(t >= 1.0) else None,
            "iae": np.array([np.sum(0.5 * (err[1:, c] + err[:-1, c]) * np.diff(t))
                             for c in range(err.shape[1])])}


def random_series(rng, n, N):
    """theta decaying with noise, some columns never above, some above at the end."""
    t = np.arange(n)
    theta = (rng.uniform(0, 5, N) * np.exp(-t[:, None] / rng.uniform(5, n, N))
             + rng.uniform(0, 0.05, (n, N)))
    theta[:, 0] = rng.uniform(0, 0.001, n)                       # never above the tolerances
    theta[-1, 1] = 3.0                                           # above at the very end
    theta[-rng.integers(1, 5):, 2] = 2.0                          # above over the last few steps
    sigma = rng.normal(0, 0.3, (n, N, 3)) * np.exp(-t / n)[:, None, None]
    return theta, sigma


@pytest.mark.parametrize("seed", range(6))
def test_online_equals_the_whole_series(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 3000))
    h = float(rng.choice([0.01, 0.05, 0.1, 0.003]))
    t_end = (n - 1) * h
    sc = load_scenario(PAPER, [f"simulation.h={h}", f"simulation.t_end={t_end!r}",
                               "output.pairs=all"])
    N = len(sc.satellites)
    assert sc.simulation.n_steps + 1 == n
    theta, sigma = random_series(rng, n, N)
    sink = SummarySink(sc, keep_series=False, block=int(rng.choice([1, 7, 64, 4096])))
    tols = sink.tolerances
    feed(sink, theta, sigma)
    ij = np.array(sink.pair_index)
    err = np.concatenate([theta, relative_angle_deg(sigma[:, ij[:, 0]], sigma[:, ij[:, 1]])], axis=1)
    t = np.arange(n) * h
    for hold in (0.0, 1.0, float(rng.uniform(0, t_end + 1))):
        acc = sink.accumulators(hold)
        ref = whole(t, err, tols, hold, sc.simulation.t_end - FLOOR_WINDOW_S)
        np.testing.assert_array_equal(acc["settling"], ref["settling"])
    fmax, fmed = floor_measures(acc, sc.simulation.t_end - FLOOR_WINDOW_S)
    np.testing.assert_array_equal(fmax, ref["floor"])
    np.testing.assert_array_equal(fmed, ref["median"])
    np.testing.assert_array_equal(acc["final"], ref["final"])
    np.testing.assert_array_equal(acc["iae"], ref["iae"])                 # the same float, bit for bit
    if ref["peak1"] is None:
        assert np.isnan(acc["peak_after_1s"]).all()
    else:
        np.testing.assert_array_equal(acc["peak_after_1s"], ref["peak1"])
    assert (acc["settling"][:, 0] == 0.0).all()                           # never above
    assert np.isinf(acc["settling"][:, 1]).all()                           # above at the end


def test_settling_on_random_tolerances_and_holds():
    """The rule of analysis.settling_times for random series, tolerances and holds."""
    rng = np.random.default_rng(42)
    sc = load_scenario(PAPER, ["simulation.t_end=5", "simulation.h=0.01"])
    n, N = sc.simulation.n_steps + 1, len(sc.satellites)
    t = np.arange(n) * 0.01
    for trial in range(20):
        tols = [float(x) for x in sorted(rng.uniform(0.01, 2, 3))]
        sc2 = load_scenario(PAPER, ["simulation.t_end=5", "simulation.h=0.01",
                                    f"simulation.tolerances_deg={tols}"])
        theta, sigma = random_series(rng, n, N)
        theta[rng.integers(0, n), 3] = 10.0                               # one spike
        sink = SummarySink(sc2, keep_series=False, block=int(rng.integers(1, 600)))
        feed(sink, theta, sigma)
        for hold in (0.0, 1.0, float(rng.uniform(0, 6)), 5.0, 4.99):
            got = sink.accumulators(hold)["settling"][:, :N]
            ref = np.stack([settling_times(t, theta, tol, hold) for tol in sink.tolerances])
            np.testing.assert_array_equal(got, ref)


def test_a_run_that_ends_early():
    """Fewer steps than planned (a failed run): every measure but the IAE's order is exact."""
    rng = np.random.default_rng(3)
    sc = load_scenario(PAPER, ["simulation.t_end=20", "simulation.h=0.01"])
    n, N = sc.simulation.n_steps + 1, len(sc.satellites)
    theta, sigma = random_series(rng, n, N)
    steps = 1234
    sink = SummarySink(sc, keep_series=False, block=100)
    feed(sink, theta, sigma, steps)
    t = np.arange(steps) * 0.01
    acc = sink.accumulators()
    ref = np.stack([settling_times(t, theta[:steps], tol) for tol in sink.tolerances])
    np.testing.assert_array_equal(acc["settling"][:, :N], ref)
    np.testing.assert_array_equal(acc["final"][:N], theta[steps - 1])
    iae = np.array([np.sum(0.5 * (theta[1:steps, c] + theta[:steps - 1, c]) * np.diff(t)) for c in range(N)])
    np.testing.assert_allclose(acc["iae"][:N], iae, rtol=1e-14)
    fmax, fmed = floor_measures(acc, sc.simulation.t_end - FLOOR_WINDOW_S)     # t >= 10 s, up to 12.33 s
    tail = theta[:steps][t >= sc.simulation.t_end - FLOOR_WINDOW_S]
    np.testing.assert_array_equal(fmax[:N], np.max(tail, axis=0))
    np.testing.assert_array_equal(fmed[:N], np.median(tail, axis=0))
    assert np.isnan(floor_measures(acc, 15.0)[0]).all()                       # 15 s never reached


@pytest.mark.parametrize("m", [1, 5, 7, 8, 9, 127, 128, 129, 130, 1000, 4097, 8193, 100_003])
def test_pairwise_sum_is_numpys(m):
    rng = np.random.default_rng(m)
    a = rng.random((m, 3)) * 10 ** rng.uniform(-4, 4, (m, 3))
    s = _PairwiseSum(m, 3)
    i = 0
    while i < m:
        j = min(m, i + int(rng.integers(1, 500)))
        s.add(a[i:j])
        i = j
    np.testing.assert_array_equal(s.total(), [np.sum(np.ascontiguousarray(a[:, c])) for c in range(3)])


def test_the_series_and_the_accumulators_agree_on_a_run():
    """A real run (direct engine): table() from the accumulators equals the series' numbers."""
    from swarm_fmu.analysis import settling_time
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.master import run
    from swarm_fmu_runner.plant_direct import DirectPlant
    sc = load_scenario(PAPER, ["simulation.t_end=12"])
    summary = SummarySink(sc, block=333)
    run(sc, DirectPlant(sc), make_network(sc), [summary])
    t, n = summary.t, summary.steps
    ij = np.array(summary.pair_index)
    theta_ij = relative_angle_deg(summary.sigma[:, ij[:, 0]], summary.sigma[:, ij[:, 1]])
    err = np.concatenate([summary.theta, theta_ij], axis=1)
    for c, row in enumerate(summary.table()):
        assert row["settling"] == [settling_time(t, err[:n, c], tol) for tol in summary.tolerances]
        assert row["final_deg"] == float(err[-1, c])


MEMORY = textwrap.dedent("""
    import resource, sys
    from swarm_fmu.scenario import load_scenario
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.assemble import execute
    t_end = float(sys.argv[2])
    sc = load_scenario(sys.argv[1], [f"simulation.t_end={t_end}", "simulation.log_every=100000"])
    res = execute(sc, None, "direct")
    assert res.status == "ok", res.message
    assert res.summary.steps == sc.simulation.n_steps + 1
    print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
""")


def peak_rss_mb(t_end):
    out = subprocess.run([sys.executable, "-c", MEMORY, str(PAPER), str(t_end)],
                         capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


@pytest.mark.slow
def test_memory_after_1e5_steps_equals_memory_after_1e4():
    """paper.yaml on the direct engine, h = 0.01 s: t_end 100 s (1e4 steps) and 1000 s (1e5)."""
    short, long = peak_rss_mb(100), peak_rss_mb(1000)
    assert abs(long - short) <= 10.0, (short, long)
