"""The network block precomputes its tables a block of grid steps at a time and keeps s in a ring:
whatever the block size, every number it gives equals the one-block (whole-grid) network's, and
its memory does not grow with the length of the grid."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_fmu.network import Network
from swarm_fmu.network.block import BLOCK_STEPS
from swarm_fmu.network.faults import LinkFaults

BACKENDS = ("python", "numpy")
H = 0.01


def delays(kind, N, L, rng):
    t = np.arange(N + 1)[:, None] * H
    off = rng.uniform(-0.05, 0.05, L)
    if kind == "smooth":          # paper-like, partly negative (clamped)
        return 0.05 + 0.04 * np.sin(t * 3 + np.arange(L)) + off
    if kind == "growing":         # dT/dt = 0.9: the ring must keep ever more steps
        return 0.9 * t + off
    if kind == "jump":            # from 0 to far longer than a block, at once (dT/dt >> 1)
        return np.where(t < N * H / 3, 0.0, N * H / 2) + 0.0 * off
    return rng.uniform(-0.02, 0.3, (N + 1, L))     # "noise": jumps up and down every step


def drive(net, hist, ahead=False):
    """Rows, link state and link faults at every step (the master's and the log's calls);
    ``ahead``: as runner/master.py drives it, prefetch(k) before push(k), s as an (n, 3) array."""
    out = []
    for k in range(len(hist)):
        if ahead:
            net.prefetch(k)
        net.push(k, hist[k] if ahead else hist[k].tolist())
        logged = [a.tolist() for a in net.link_state(k) + net.link_faults(k)]
        cols = net.link_columns(k)       # the log's one read: the same values, plain
        assert [list(c) for c in cols] == logged
        assert [type(v) for c in cols[:2] for v in c] == [float] * (2 * net.n_links)
        assert [type(v) for c in cols[2:] for v in c] == [bool] * (4 * net.n_links)
        f, b = net.link_bytes(k)         # the same, as the bytes McapRecorder.write_raw takes
        assert np.frombuffer(f, dtype=np.float64).tolist() == cols[0] + cols[1]
        assert list(map(bool, b)) == cols[2] + cols[3] + cols[4] + cols[5] and set(b) <= {0, 1}
        out.append((net.coordination_rows(k), *logged))
    return out


@settings(max_examples=200, deadline=None)
@given(data=st.data(), backend=st.sampled_from(BACKENDS))
def test_any_block_size_gives_the_whole_grid_numbers_bit_for_bit(data, backend):
    n = data.draw(st.integers(2, 4))
    pairs = [(j, i) for i in range(n) for j in range(n) if i != j]
    chosen = data.draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    snd, rcv = [p[0] for p in chosen], [p[1] for p in chosen]
    L, N = len(chosen), data.draw(st.integers(1, 90))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    d = delays(data.draw(st.sampled_from(["smooth", "growing", "jump", "noise"])), N, L, rng)
    t = np.arange(N + 1)[:, None] * H
    k_j = 4.0 * (np.mod(t + np.arange(L) * 0.13, 0.3) <= 0.2)
    k_s = np.where(rng.random((N + 1, L)) < 0.1, 0.04, k_j / 100)       # sometimes k_s on an off link
    arrays = (d, np.full((N + 1, L), 6.0), k_j, k_s)
    prob = st.one_of(st.just(0.0), st.just(1.0), st.floats(0, 1))
    times = st.floats(0, N * H * 1.2)
    faults = data.draw(st.none() | st.builds(
        LinkFaults,
        loss=st.none() | st.lists(prob, min_size=L, max_size=L).map(tuple),
        jitter=st.none() | st.lists(st.floats(0, 0.1), min_size=L, max_size=L).map(tuple),
        dropouts=st.lists(st.tuples(st.integers(0, L - 1), times, times).filter(lambda x: x[1] < x[2]),
                          max_size=3).map(tuple),
        silent=st.lists(st.tuples(st.integers(0, n - 1), times, st.sampled_from(["last", "zero"])),
                        max_size=2, unique_by=lambda x: x[0]).map(tuple),
        seed=st.integers(0, 10)))
    block = data.draw(st.integers(1, 12))
    hist = rng.standard_normal((N + 1, n, 3))

    whole = Network(n, snd, rcv, H, *arrays, backend=backend, faults=faults, block=N + 1)
    calls = []

    def source(a, b):
        calls.append((a, b))
        return tuple(x[a:b] for x in arrays)
    early = Network.from_source(n, snd, rcv, H, N, source, backend=backend, faults=faults, block=block)
    blocks = Network.from_source(n, snd, rcv, H, N, source, backend=backend, faults=faults, block=block)
    assert early.warnings == whole.warnings                 # asked before the run: the whole grid
    assert early.clamp_count.tolist() == whole.clamp_count.tolist()
    want = drive(whole, hist)
    calls.clear()
    assert drive(early, hist) == want
    assert calls == [(a, min(a + block, N + 1)) for a in range(block, N + 1, block)]   # each block once, in order
    assert drive(blocks, hist) == want
    ahead = Network.from_source(n, snd, rcv, H, N, source, backend=backend, faults=faults, block=block)
    assert drive(ahead, hist, ahead=True) == want            # rows computed a step ahead where they can be
    # at most every step but the blocks' first steps after step 0, whose tables push makes (a
    # lost sample at step 1 lets step 1 be ahead: N - 1 was too tight, hypothesis found N = 1)
    assert ahead.rows_ahead <= N + 1 - len(range(block, N + 1, block))
    assert blocks.warnings == whole.warnings and blocks.clamp_count.tolist() == whole.clamp_count.tolist()
    assert blocks._R <= max(N + 1 if block > N else 0, 2 + int(np.ceil((max(d.max(), 0) + 0.1) / H)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_rows_are_computed_ahead_exactly_where_no_reading_needs_this_steps_s(backend):
    N, n, block = 60, 3, 16                 # blocks [0, 16), [16, 32), [32, 48), [48, 61)
    k = np.arange(N + 1)[:, None]
    d = np.hstack([np.full((N + 1, 1), 2.5 * H),                          # always more than h
                   np.where((k >= 20) & (k < 30), 0.5 * H, 3 * H),       # less than h at 20..29
                   np.where((k >= 40) & (k < 45), 1.0 * H, 4 * H)])      # h at 40..44: reads s(t_k), weight 0
    arrays = (d, np.full((N + 1, 3), 6.0), np.full((N + 1, 3), 4.0), np.full((N + 1, 3), 0.04))
    hist = np.random.default_rng(7).standard_normal((N + 1, n, 3))
    plain = Network(n, [0, 1, 2], [1, 2, 0], H, *arrays, backend=backend, block=block)
    net = Network(n, [0, 1, 2], [1, 2, 0], H, *arrays, backend=backend, block=block)
    got = []
    for step in range(N + 1):
        if net.prefetch(step):
            got.append(step)
        net.push(step, hist[step])
        plain.push(step, hist[step].tolist())
        rows = net.coordination_rows(step)
        assert rows == plain.coordination_rows(step)                     # the same floats
        assert [type(x) for r in rows for x in r] == [float] * 15
    # not step 0 or 1 (before t = T every link reads s(0), and at t_1 that is this step's
    # sample), nor the first step of a block, nor where a delay is h or less
    want = [s for s in range(2, N + 1) if s not in (16, 32, 48) and not 20 <= s < 30 and not 40 <= s < 45]
    assert got == want and net.rows_ahead == len(want)
    with pytest.raises(ValueError, match=r"need an \(3, 3\) array, got shape \(3, 2\)"):
        Network(n, [0, 1, 2], [1, 2, 0], H, *arrays, backend=backend).push(0, np.zeros((3, 2)))


def test_the_fault_streams_of_a_block_are_the_whole_grid_streams_rows():
    f = LinkFaults(jitter=(0.05, 0.0, 0.2), seed=3)
    whole = f.jitter_table(1000)
    for start, rows in ((0, 1), (1, 7), (517, 483), (999, 1)):
        np.testing.assert_array_equal(f.jitter_table(rows, start), whole[start:start + rows])
    assert np.array_equal(whole[:, 0], np.random.default_rng([3, 2, 0]).uniform(-0.05, 0.05, 1000))


def test_a_long_run_uses_blocks_and_a_ring_and_says_what_it_no_longer_has():
    N, n = 3 * BLOCK_STEPS // 2, 2
    arrays = (np.full((N + 1, 1), 0.05), np.full((N + 1, 1), 6.0), np.full((N + 1, 1), 4.0), np.full((N + 1, 1), 0.04))
    net = Network(n, [0], [1], H, *arrays)
    assert net._R == 6 and net._idx.shape[0] == BLOCK_STEPS       # 5 steps back + this one
    s = [[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]
    for k in range(BLOCK_STEPS + 3):
        net.push(k, s)
    assert net.coordination_rows(BLOCK_STEPS + 2)[1] == [6.0, 4.0, 8.0, 12.0, 0.04 * 14 ** 0.25]
    with pytest.raises(ValueError, match="only the last pushed step"):
        net.coordination_rows(BLOCK_STEPS + 1)
    with pytest.raises(ValueError, match=f"only grid steps {BLOCK_STEPS}..{N}"):
        net.link_state(5)
    short = Network(n, [0], [1], H, *(a[:101] for a in arrays))   # one block: every step kept
    for k in range(101):
        short.push(k, s)
    assert short.coordination_rows(3) == short.coordination_rows(100)


MEMORY = textwrap.dedent("""
    import sys, tracemalloc
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu.network.make import make_network
    path, t_end = sys.argv[1], sys.argv[2]
    sc = load_scenario(path, [f"simulation.t_end={t_end}", "simulation.log_every=1000"])
    s = [[0.1, -0.2, 0.3]] * len(sc.satellites)
    tracemalloc.start()
    net = make_network(sc)
    push, rows, state, faults = net.push, net.coordination_rows, net.link_state, net.link_faults
    for k in range(sc.simulation.n_steps + 1):
        push(k, s)              # every step: the history ring and each block's tables
        if k % 10 == 0:         # rows make only short-lived lists: every 10th step catches a
            rows(k)             # leak of 1 kB a call; every step, traced, took 30-60 s a run
        if k % 1000 == 0:
            state(k), faults(k)
    print(tracemalloc.get_traced_memory()[1])
""")


@pytest.mark.parametrize("scenario", ["scenarios/paper.yaml", "scenarios/faults-network.yaml"])
def test_memory_after_1e5_steps_is_memory_after_1e4_steps(scenario):
    def peak(t_end):
        out = subprocess.run([sys.executable, "-c", MEMORY, scenario, str(t_end)], capture_output=True,
                             text=True, check=True, timeout=600)
        return int(out.stdout)
    small, large = peak(100), peak(1000)          # h = 0.01 s: 10^4 and 10^5 steps
    assert abs(large - small) < 10e6, (small, large)
    assert large < 30e6, large                     # a block of tables, the ring, little else
