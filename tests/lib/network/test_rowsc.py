"""The network's rows computed by the compiled rowsc.pyx give rows.py's floats bit for bit, for
both backends, small and multi-block grids, faults (held samples, lost ones, jitter) included;
and the kernel raises, never reads outside its tables, when they are wrong."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm_fmu.network import Network, rows
from swarm_fmu.network.faults import LinkFaults

H = 0.01


def bits(r) -> bytes:
    return np.array(r, dtype=float).tobytes()      # -0.0 and nan compared as bits too


def both(make, hist, rowsc):
    """The rows of every step from two equal networks, one with rowsc and one with rows.py, each
    step read as the master reads it (prefetch, push, coordination_rows); their bytes per step."""
    a, b = make(), make()
    out = []
    try:
        for k in range(len(hist)):
            pair = []
            for net, mod in ((a, rowsc), (b, None)):
                rows.use_compiled(mod)
                net.prefetch(k)
                net.push(k, hist[k].tolist())
                pair.append(bits(net.coordination_rows(k)))
            out.append(pair)
    finally:
        rows.use_compiled(None)
    return out, a


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_compiled_rows_are_the_python_rows(rowsc, data):
    n, N = data.draw(st.integers(2, 5)), data.draw(st.integers(3, 80))
    ends = st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda e: e[0] != e[1])
    snd, rcv = map(list, zip(*data.draw(st.lists(ends, min_size=1, max_size=n * (n - 1), unique=True))))
    L, rng = len(snd), np.random.default_rng(data.draw(st.integers(0, 2**16)))
    delay = rng.uniform(-0.01, 0.3, (N + 1, L))                   # clamped, under h, many steps
    k_j = np.where(rng.random((N + 1, L)) < 0.3, 0.0, rng.uniform(0.5, 2, (N + 1, L)))   # links off
    k_i, k_s = rng.uniform(0, 3, (N + 1, L)), rng.uniform(0, 0.1, (N + 1, L))
    faults = data.draw(st.none() | st.builds(
        LinkFaults, loss=st.just(tuple(rng.uniform(0, 0.5, L))), jitter=st.just(tuple(rng.uniform(0, 0.05, L))),
        silent=st.just(((0, N * H / 2, data.draw(st.sampled_from(["last", "zero"]))),)), seed=st.integers(0, 5)))
    backend = data.draw(st.sampled_from(["python", "numpy"]))
    block = data.draw(st.sampled_from([7, 1000]))                 # several blocks of tables, or one
    hist = rng.standard_normal((N + 1, n, 3))
    got, net = both(lambda: Network(n, snd, rcv, H, delay, k_i, k_j, k_s, backend=backend, faults=faults,
                                    block=block), hist, rowsc)
    for k, (c, p) in enumerate(got):
        assert c == p, f"step {k}"
    assert net.backend == backend


def test_the_paper_network_and_a_ring_of_256(rowsc):
    """The scenarios' networks, on the grid the runs use: paper.yaml's (python backend) and a
    ring of 256 satellites (numpy), 300 steps of random s."""
    from pathlib import Path
    from swarm_fmu.network.make import make_network
    from swarm_fmu.scenario.loader import load_scenario
    scen = Path(__file__).resolve().parents[3] / "scenarios"
    for path, sets, backend in ((scen / "paper.yaml", [], "python"),
                                (scen / "ring-64.yaml", ["satellites.generate.count=256"], "numpy")):
        sc = load_scenario(path, sets + ["simulation.t_end=3"])
        hist = np.random.default_rng(1).standard_normal((301, len(sc.satellites), 3))
        got, net = both(lambda: make_network(sc), hist, rowsc)
        assert net.backend == backend
        assert all(c == p for c, p in got)


def test_wrong_tables_raise_instead_of_reading_outside(rowsc):
    K, F = np.zeros((2, 3)), np.zeros((2, 6))
    F[:, 1] = 1.0                                                  # link 0 on
    rcv = np.array([1, 2], dtype=np.int64)
    hist = [(1.0, 2.0, 3.0)] * 4
    ok = np.array([[0, 1, 2, 3]] * 2, dtype=np.int32)
    assert rowsc.Block(hist, K, ok, F, rcv).rows(1)[1] == [0.0, 1.0, 2.0, 3.0, 0.0]
    assert rowsc.Block(np.ones((4, 3)), K, ok.astype(np.int64), F, rcv).rows(0)[1] == [0.0, 1.0, 1.0, 1.0, 0.0]
    with pytest.raises(IndexError):
        rowsc.Block(hist, K, np.array([[0, 9, 2, 3]] * 2, dtype=np.int32), F, rcv).rows(0)
    with pytest.raises(IndexError):
        rowsc.Block(np.ones((4, 3)), K, np.array([[0, 1, -1, 3]] * 2, dtype=np.int64), F, rcv).rows(0)
    with pytest.raises(IndexError):                                # no receiver 3 (link 1 on)
        rowsc.Block(hist, K, ok, F + [0, 0, 0, 0, 1, 0], np.array([1, 3], dtype=np.int64)).rows(0)
    with pytest.raises(TypeError):
        rowsc.Block([None] * 4, K, ok, F, rcv).rows(0)             # a sample never pushed
    with pytest.raises(ValueError):
        rowsc.Block(hist, K, ok, F, rcv).rows(2)                   # no step 2 in the block
    with pytest.raises(ValueError):
        rowsc.Block(hist, K, ok[:, :3].copy(), F, rcv)             # 3 indexes for 2 links
    with pytest.raises(ValueError):
        rowsc.Block(np.ones((4, 2)), K, ok, F, rcv)                # a history of 2 columns
    with pytest.raises(ValueError):
        rowsc.Block(hist, K, ok.astype(np.int16), F, rcv)          # indexes neither int32 nor int64
