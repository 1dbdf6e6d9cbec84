"""Tests of the delay/topology network block (swarm_fmu.network)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_fmu.network import Network

BACKENDS = ("python", "numpy")


def const(n_steps, L, value):
    return np.full((n_steps + 1, L), float(value))


def run(net, s_hist):
    """Push s_hist[k] (n, 3) and collect (K, S, Phi) for every k."""
    K, S, Phi = [], [], []
    for k in range(len(s_hist)):
        net.push(k, s_hist[k].tolist())
        a, b, c = net.coordination(k)
        K.append(a), S.append(b), Phi.append(c)
    return np.array(K), np.array(S), np.array(Phi)


def naive_reference(n, snd, rcv, h, delay, k_i, k_j, k_s, hist, k):
    """Independent per-link loop, straight from the Readings; returns rows."""
    rows = [[0.0] * 5 for _ in range(n)]
    for l, (j, i) in enumerate(zip(snd, rcv)):
        rows[i][0] += k_i[k, l]
        if k_j[k, l] == 0.0:
            continue  # link off: nothing delivered, k_i still counted
        T = max(delay[k, l], 0.0)  # no link sees the future
        x = max(k - T / h, 0.0)  # before t = 0: s_j(0)
        i0 = math.floor(x)
        f = x - i0
        i1 = min(i0 + 1, k)
        a, b = hist[i0][j], hist[i1][j]
        v = [a[c] + f * (b[c] - a[c]) for c in range(3)]
        for c in range(3):
            rows[i][1 + c] += k_j[k, l] * v[c]
        rows[i][4] += k_s[k, l] * math.sqrt(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    return rows


def smooth(t):
    return np.stack([np.sin(t), np.cos(2 * t), t**2 / 10], axis=-1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_smooth_signal_comes_out_delayed_to_interpolation_accuracy(backend):
    h, N = 0.01, 3000
    t = np.arange(N + 1) * h
    T = 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)
    delay = np.stack([T, np.zeros_like(T)], axis=1)  # link 0->1 delayed, 1->0 instant
    net = Network(2, [0, 1], [1, 0], h, delay, const(N, 2, 1), const(N, 2, 1), const(N, 2, 0),
                  backend=backend)
    s = np.zeros((N + 1, 2, 3))
    s[:, 0] = smooth(t)
    s[:, 1] = smooth(2 * t)
    K, S, Phi = run(net, s)
    assert np.all(K == 1.0) and np.all(Phi == 0.0)
    tau = t - T
    late = tau >= 0
    # error bound of linear interpolation: h^2 max|s''| / 8, per component
    bound = h**2 * np.array([1.0, 4.0, 0.2]) / 8
    err = np.abs(S[late, 1] - smooth(tau[late]))
    assert np.all(err <= bound), (err.max(axis=0), bound)
    assert err.max() > bound.max() / 100  # it really interpolates between samples
    # the linear interpolant of the grid samples (np.interp places t - T in seconds, the
    # block in steps: rounding ~ eps * 30 s * max|s'| (6) ~ 4e-14), and s_j(0) before history
    for c in range(3):
        np.testing.assert_allclose(S[late, 1, c], np.interp(tau[late], t, s[:, 0, c]),
                                   rtol=0, atol=1e-13)
    assert np.array_equal(S[~late, 1], np.broadcast_to(s[0, 0], S[~late, 1].shape))
    assert np.count_nonzero(~late) == 85  # t_k < T(t_k) for t_k <= 0.84 s
    assert np.array_equal(S[:, 0], s[:, 1])  # zero delay: same-step sample, exactly


@pytest.mark.parametrize("backend", BACKENDS)
def test_negative_delay_clamps_counts_and_reads_same_step(backend):
    h, N = 0.25, 40
    k = np.arange(N + 1)
    delay = np.stack([(5 - k) * h, const(N, 1, 0.5)[:, 0]], axis=1)  # < 0 for k > 5
    net = Network(3, [0, 2], [1, 1], h, delay, const(N, 2, 6), const(N, 2, 1) * [1, 0],
                  const(N, 2, 0), backend=backend)
    assert net.clamp_count.tolist() == [N - 5, 0]
    s = np.random.default_rng(1).standard_normal((N + 1, 3, 3))
    K, S, Phi = run(net, s)
    assert np.all(K[:, 1] == 12.0)  # k_i of the off link counts too
    assert np.array_equal(S[5:, 1], s[5:, 0])  # clamped (k > 5) or 0: s_j(t_k) of this step
    assert np.array_equal(S[3:5, 1], s[[1, 3], 0])  # t_k - T = (2k - 5) h
    assert np.array_equal(S[:3, 1], np.repeat(s[:1, 0], 3, axis=0))  # t - T < 0: s_j(0)
    d, w, active, clamped = net.link_state(10)
    assert d.tolist() == [0.0, 0.5] and w.tolist() == [1.0, 0.0]
    assert active.tolist() == [True, False] and clamped.tolist() == [True, False]
    assert net.link_state(5)[3].tolist() == [False, False]
    assert net.warnings[0] == "link 1->2: delay < 0 on 35 of 41 grid steps, clamped to 0 s"


@pytest.mark.parametrize("backend", BACKENDS)
def test_delay_before_history_and_shorter_than_h(backend):
    h, N = 0.1, 80
    delay = np.stack([const(N, 1, 5.0)[:, 0], const(N, 1, 0.25 * h)[:, 0]], axis=1)
    net = Network(3, [0, 1], [2, 0], h, delay, const(N, 2, 1), const(N, 2, 1), const(N, 2, 0),
                  backend=backend)
    s = np.random.default_rng(2).standard_normal((N + 1, 3, 3))
    K, S, Phi = run(net, s)
    assert np.array_equal(S[:51, 2], np.repeat(s[:1, 0], 51, axis=0))  # t_k - 5 <= 0
    assert np.array_equal(S[51:, 2], s[1:N - 49, 0])  # 5 s = 50 steps exactly (snapped)
    expect = s[:-1, 1] + 0.75 * (s[1:, 1] - s[:-1, 1])  # t_k - h/4: 3/4 from t_{k-1} to t_k
    np.testing.assert_allclose(S[1:, 0], expect, rtol=0, atol=1e-15)
    assert np.array_equal(S[0, 0], s[0, 1])
    assert np.all(S[:, 1] == 0.0) and np.all(K[:, 1] == 0.0)  # no link into satellite 1


@pytest.mark.parametrize("backend", BACKENDS)
def test_switching_weight_switches_at_exactly_the_right_steps(backend):
    h, N = 0.125, 600  # exact binary grid: t_k = k / 8
    t = np.arange(N + 1) * h
    k_j = (4.0 * (np.mod(t, 7) <= 6))[:, None]
    net = Network(2, [0], [1], h, const(N, 1, 0.3), const(N, 1, 6), k_j, k_j / 100,
                  backend=backend)
    s = np.random.default_rng(3).standard_normal((N + 1, 2, 3)) + 2.0
    K, S, Phi = run(net, s)
    off = np.flatnonzero(np.all(S[:, 1] == 0.0, axis=1))
    expected_off = [k for k in range(N + 1) if k % 56 > 48]  # mod(t, 7) > 6
    assert off.tolist() == expected_off and len(expected_off) == 70
    assert np.flatnonzero(Phi[:, 1] == 0.0).tolist() == expected_off
    on = np.setdiff1d(np.arange(N + 1), off)
    assert np.all(np.abs(S[on, 1]) > 0) and np.all(Phi[on, 1] > 0)
    assert np.all(K[:, 1] == 6.0)
    assert [net.link_state(k)[2][0] for k in (48, 49, 55, 56)] == [True, False, False, True]


def test_paper_topology_k_i_counts_links_that_are_off():
    h, N = 0.1, 20
    links = [(j, i) for i in range(4) for j in range(4) if j != i]
    snd, rcv = [j for j, _ in links], [i for _, i in links]
    k_j = np.full((N + 1, 12), 4.0)
    k_j[10:] = 0.0  # every link off from step 10
    net = Network(4, snd, rcv, h, const(N, 12, 0.8), const(N, 12, 6), k_j, k_j / 100)
    s = np.random.default_rng(4).standard_normal((N + 1, 4, 3))
    K, S, Phi = run(net, s)
    assert np.all(K == 18.0)  # k^i = 6 on 3 incoming links
    assert np.all(S[10:] == 0.0) and np.all(Phi[10:] == 0.0)
    assert np.all(S[:10] != 0.0) and np.all(Phi[:10] > 0.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_phi_is_square_root_of_delayed_norm(backend):
    h, N = 0.1, 50
    t = np.arange(N + 1) * h
    s = np.zeros((N + 1, 3, 3))
    s[:, 0] = np.outer(t, [3.0, 4.0, 0.0])  # ||s_0(t)|| = 5 t
    s[:, 1] = np.outer(t, [0.0, 0.0, -2.0])  # ||s_1(t)|| = 2 t
    delay = np.stack([np.full(N + 1, 1.0), np.full(N + 1, 0.5)], axis=1)
    k_s = np.stack([np.full(N + 1, 2.0), np.full(N + 1, 3.0)], axis=1)
    # k_s on link 0->2 is 2 but its k_j switches off for k >= 40: Phi loses that term
    k_j = np.stack([np.where(np.arange(N + 1) < 40, 1.0, 0.0), np.ones(N + 1)], axis=1)
    net = Network(3, [0, 1], [2, 2], h, delay, const(N, 2, 1), k_j, k_s, backend=backend)
    K, S, Phi = run(net, s)
    expect = 2 * np.sqrt(5 * np.maximum(t - 1, 0)) * (np.arange(N + 1) < 40) \
        + 3 * np.sqrt(2 * np.maximum(t - 0.5, 0))
    np.testing.assert_allclose(Phi[:, 2], expect, rtol=1e-14, atol=1e-14)
    assert any("k_s != 0 on 11 grid steps where k_j = 0" in w for w in net.warnings)


def topology(name, n):
    if name == "ring":
        return np.arange(n), (np.arange(n) + 1) % n
    spokes = np.arange(1, n)  # star: hub 0 <-> every other satellite
    return np.r_[spokes, np.zeros(n - 1, int)], np.r_[np.zeros(n - 1, int), spokes]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["ring", "star"])
def test_large_topologies_match_naive_reference(name, backend):
    n, h, N = 64, 0.05, 120
    snd, rcv = topology(name, n)
    L = snd.size
    rng = np.random.default_rng(5)
    t = np.arange(N + 1)[:, None] * h
    delay = rng.uniform(-0.5, 2.0, L) + 0.5 * np.sin(t + rng.uniform(0, 6, L))  # some < 0
    k_i = rng.uniform(1, 6, L) + 0 * t
    k_j = np.where(rng.random((N + 1, L)) < 0.3, 0.0, rng.uniform(0.5, 4, (N + 1, L)))
    k_s = k_j * rng.uniform(0, 0.05, L)
    net = Network(n, snd, rcv, h, delay, k_i, k_j, k_s, backend=backend)
    s = rng.standard_normal((N + 1, n, 3))
    hist = s.tolist()
    worst = 0.0
    for k in range(N + 1):
        net.push(k, hist[k])
        got = np.array(net.coordination_rows(k))
        ref = np.array(naive_reference(n, snd, rcv, h, delay, k_i, k_j, k_s, hist, k))
        worst = max(worst, np.abs(got - ref).max())
    assert worst <= 1e-15
    assert net.clamp_count.tolist() == np.sum(delay < 0, axis=0).tolist()


@pytest.mark.parametrize("backend", BACKENDS)
def test_never_reads_a_sample_not_yet_pushed(backend):
    n, h, N = 3, 0.1, 60
    snd, rcv = [0, 1, 2, 0], [1, 2, 0, 2]
    t = np.arange(N + 1)[:, None] * h
    delay = np.array([0.0, 0.03, -0.2, 0.15]) + 0.3 * np.sin(3 * t)  # negative, sub-h, ...
    net = Network(n, snd, rcv, h, delay, const(N, 4, 1), const(N, 4, 2), const(N, 4, 0.1),
                  backend=backend)
    s = np.random.default_rng(6).standard_normal((N + 1, n, 3)).tolist()
    at_step = []
    for k in range(N + 1):
        net.push(k, s[k])
        at_step.append(net.coordination_rows(k))
    assert [net.coordination_rows(k) for k in range(N + 1)] == at_step  # the future changed nothing
    with pytest.raises(ValueError, match="not pushed"):
        Network(n, snd, rcv, h, delay, const(N, 4, 1), const(N, 4, 2), const(N, 4, 0.1),
                backend=backend).coordination(0)


@settings(max_examples=30, deadline=None)
@given(m=st.integers(0, 12), data=st.lists(st.floats(-1e3, 1e3), min_size=3 * 20, max_size=3 * 20),
       backend=st.sampled_from(BACKENDS), h=st.sampled_from([0.001, 0.01, 0.1, 0.3]))
def test_constant_whole_step_delay_is_an_exact_shift(m, data, backend, h):
    N = 19
    s = np.zeros((N + 1, 2, 3))
    s[:, 0] = np.reshape(data, (N + 1, 3))
    net = Network(2, [0], [1], h, const(N, 1, m * h), const(N, 1, 1), const(N, 1, 1),
                  const(N, 1, 0), backend=backend)
    _, S, _ = run(net, s)
    expect = s[np.maximum(np.arange(N + 1) - m, 0), 0]
    assert np.array_equal(S[:, 1], expect)


@pytest.mark.parametrize("backend", BACKENDS)
def test_delays_on_the_grid_read_the_grid_sample_exactly(backend):
    # 0.7 / 0.1 = 6.999999999999999, 0.3 / 0.1 = 2.9999999999999996, 1.1 / 0.1 = 11.000000000000002
    h, N, m = 0.1, 40, [7, 3, 11]
    delay = np.array([0.7, 0.3, 1.1]) + np.zeros((N + 1, 1))
    net = Network(4, [0, 1, 2], [3, 3, 0], h, delay, const(N, 3, 1), const(N, 3, 1) * [1, 0, 1],
                  const(N, 3, 0), backend=backend)
    s = np.random.default_rng(7).standard_normal((N + 1, 4, 3))
    _, S, _ = run(net, s)
    k = np.arange(N + 1)
    assert np.array_equal(S[:, 3], s[np.maximum(k - m[0], 0), 0])
    assert np.array_equal(S[:, 0], s[np.maximum(k - m[2], 0), 2])


def test_dtdt_at_least_one_warns_and_paper_delays_do_not():
    h, N = 0.01, 1000
    t = np.arange(N + 1) * h
    delay = np.stack([1.2 * t, 0.5 * t, 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)], axis=1)
    net = Network(4, [3, 0, 1], [2, 1, 0], h, delay, const(N, 3, 6), const(N, 3, 4),
                  const(N, 3, 0.04))
    assert len(net.warnings) == 1
    assert net.warnings[0].startswith("link 4->3: dT/dt reaches 1.2 at t=")
    assert "(>= 1 from t=0 s; Theorem 1 needs dT/dt < 1)" in net.warnings[0]
    assert net.clamp_count.tolist() == [0, 0, 0]


def test_paper_delays_clamp_exactly_where_negative():
    h, N = 0.01, 10000
    t = np.arange(N + 1) * h
    T12 = 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5)
    offsets = {(3, 2): -0.7, (2, 1): -0.6, (3, 1): -0.5, (0, 1): 0.0}  # T43, T32, T24, T12
    snd = [j for j, _ in offsets]
    rcv = [i for _, i in offsets]
    delay = T12[:, None] + np.array(list(offsets.values()))
    net = Network(4, snd, rcv, h, delay, const(N, 4, 6), const(N, 4, 4), const(N, 4, 0.04))
    counts = [int(np.sum(T12 + o < 0)) for o in offsets.values()]
    assert net.clamp_count.tolist() == counts
    assert counts[0] > counts[1] > counts[2] > 0 and counts[3] == 0
    assert not any("dT/dt" in w for w in net.warnings)
    assert len(net.warnings) == 3 and net.warnings[0].startswith("link 4->3: delay < 0 on ")


def test_auto_backend_and_return_types():
    N = 5
    small = Network(4, [0, 1], [1, 0], 0.1, const(N, 2, 0), const(N, 2, 6), const(N, 2, 4),
                    const(N, 2, 0.04))
    snd, rcv = topology("ring", 64)
    big = Network(64, snd, rcv, 0.1, const(N, 64, 0), const(N, 64, 6), const(N, 64, 4),
                  const(N, 64, 0.04))
    assert (small.backend, big.backend) == ("python", "numpy")
    small.push(0, [[1.0, 2.0, 2.0]] * 4)
    rows = small.coordination_rows(0)
    assert all(type(v) is float for r in rows for v in r)
    assert rows[1] == [6.0, 4.0, 8.0, 8.0, 0.04 * math.sqrt(3.0)]
    K, S, Phi = small.coordination(0)
    assert isinstance(S, np.ndarray) and (K.shape, S.shape, Phi.shape) == ((4,), (4, 3), (4,))
    assert K.tolist() == [6.0, 6.0, 0.0, 0.0] and S[0].tolist() == [4.0, 8.0, 8.0]


def test_bad_input_reports_every_problem_and_push_misuse():
    N = 3
    with pytest.raises(ValueError) as e:
        Network(3, [0, 1, 1, 5], [1, 1, 1, 0], 0.0, const(N, 4, 0), const(N, 3, 6),
                const(N, 4, np.nan), const(N, 4, 0))
    msg = str(e.value)
    for part in ("h must be > 0", "indices must be in 0..2", "self-links", "duplicate links",
                 "k_i must have shape (n_steps + 1, 4)", "k_j has non-finite"):
        assert part in msg, part
    net = Network(2, [0], [1], 0.1, const(N, 1, 0), const(N, 1, 1), const(N, 1, 1), const(N, 1, 0))
    with pytest.raises(ValueError, match="expected step 0"):
        net.push(1, [[0.0] * 3] * 2)
    with pytest.raises(ValueError, match="2 vectors"):
        net.push(0, [[0.0] * 3])
    for k in range(N + 1):
        net.push(k, [[0.0] * 3] * 2)
    with pytest.raises(ValueError, match="k <= 3"):
        net.push(N + 1, [[0.0] * 3] * 2)


def test_coordination_inputs_is_the_rows_fast_path():
    N = 2
    net = Network(2, [0], [1], 0.1, const(N, 1, 0), const(N, 1, 6), const(N, 1, 4), const(N, 1, 0))
    net.push(0, [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert net.coordination_inputs(0) == net.coordination_rows(0) == [
        [0.0, 0.0, 0.0, 0.0, 0.0], [6.0, 4.0, 0.0, 0.0, 0.0]]
