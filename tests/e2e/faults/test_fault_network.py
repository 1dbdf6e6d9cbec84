"""Network faults in the network block: drop-outs, packet loss (hold), jitter, silent senders.

Checked against an independent, stateful per-step model written from the documented semantics
(docs/scenario-format.md, "Faults"), and by the identities: a drop-out delivers exactly nothing
inside its window and exactly the no-fault values outside; p = 0 is no fault; p = 1 is the link off.
"""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_fmu.network import Network
from swarm_fmu.network.faults import LinkFaults

BACKENDS = ("python", "numpy")
H = 0.01


def const(n, L, v):
    return np.full((n + 1, L), float(v))


def rows_of(net, s_hist):
    out = []
    for k in range(len(s_hist)):
        net.push(k, s_hist[k].tolist())
        out.append(net.coordination_rows(k))
    return np.array(out)


def truth(n, snd, rcv, h, delay, k_i, k_j, k_s, hist, faults):
    """Per-step model: a last-received value per link, the documented random streams."""
    N1, L = delay.shape
    jit = np.zeros((N1, L))
    lost = np.zeros((N1, L), dtype=bool)
    for l in range(L):
        if faults.jitter is not None and faults.jitter[l]:
            jit[:, l] = np.random.default_rng([faults.seed, 2, l]).uniform(-faults.jitter[l], faults.jitter[l], N1)
        if faults.loss is not None and faults.loss[l]:
            lost[:, l] = np.random.default_rng([faults.seed, 1, l]).random(N1) < faults.loss[l]

    def first(x):
        return N1 if x == math.inf else max(0, math.ceil(x / h - 1e-9))

    last = [None] * L
    out = []
    for k in range(N1):
        rows = [[0.0] * 5 for _ in range(n)]
        for l, (j, i) in enumerate(zip(snd, rcv)):
            rows[i][0] += k_i[k, l]
            T = max(delay[k, l] + jit[k, l], 0.0)
            x = max(k - T / h, 0.0)
            i0 = math.floor(x)
            f = x - i0
            i1 = min(i0 + 1, k)
            newest = i1 if f > 0 else i0
            blocked = any(l == dl and first(a) <= k < first(b) for dl, a, b in faults.dropouts)
            missing = lost[k, l]
            for sj, start, hold in faults.silent:
                if sj == j and newest >= first(start):
                    blocked, missing = (True, missing) if hold == "zero" else (blocked, True)
            if blocked:
                continue
            if missing:
                v = last[l]
                if v is None:
                    continue
            else:
                a, b = hist[i0][j], hist[i1][j]
                v = last[l] = [a[c] + f * (b[c] - a[c]) for c in range(3)]
            if k_j[k, l] == 0.0:
                continue
            for c in range(3):
                rows[i][1 + c] += k_j[k, l] * v[c]
            rows[i][4] += k_s[k, l] * math.sqrt(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
        out.append(rows)
    return np.array(out)


def paper_like(N, L, rng):
    t = np.arange(N + 1)[:, None] * H
    delay = 0.05 + 0.04 * np.sin(t * 3 + np.arange(L)) + rng.uniform(-0.05, 0.05, L)
    k_j = 4.0 * (np.mod(t + np.arange(L), 0.7) <= 0.6)
    return delay, const(N, L, 6), k_j, k_j / 100


@settings(max_examples=150, deadline=None)
@given(data=st.data(), backend=st.sampled_from(BACKENDS))
def test_any_faults_equal_the_stateful_model(data, backend):
    n = data.draw(st.integers(2, 4))
    pairs = [(j, i) for i in range(n) for j in range(n) if i != j]
    chosen = data.draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    snd, rcv = [p[0] for p in chosen], [p[1] for p in chosen]
    L, N = len(chosen), data.draw(st.integers(5, 60))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16)))
    arrays = paper_like(N, L, rng)
    prob = st.one_of(st.just(0.0), st.just(1.0), st.floats(0, 1))
    times = st.floats(0, N * H * 1.2)
    faults = LinkFaults(
        loss=data.draw(st.none() | st.lists(prob, min_size=L, max_size=L).map(tuple)),
        jitter=data.draw(st.none() | st.lists(st.floats(0, 0.1), min_size=L, max_size=L).map(tuple)),
        dropouts=tuple(data.draw(st.lists(st.tuples(st.integers(0, L - 1), times, times)
                                          .filter(lambda d: d[1] < d[2]), max_size=3))),
        silent=tuple(data.draw(st.lists(st.tuples(st.integers(0, n - 1), times, st.sampled_from(["last", "zero"])),
                                        max_size=2, unique_by=lambda s: s[0]))),
        seed=data.draw(st.integers(0, 10)))
    hist = rng.standard_normal((N + 1, n, 3))
    got = rows_of(Network(n, snd, rcv, H, *arrays, backend=backend, faults=faults), hist)
    want = truth(n, snd, rcv, H, *arrays, hist, faults)
    np.testing.assert_array_equal(got, want)


def two_links(N, **faults):
    """Links 0 -> 1 (delay 0.05 s) and 2 -> 1 (delay 0), k_j 4, k_s 0.04."""
    arrays = (np.column_stack([np.full(N + 1, 0.05), np.zeros(N + 1)]), const(N, 2, 6), const(N, 2, 4),
              const(N, 2, 0.04))
    return lambda backend, **over: Network(3, [0, 2], [1, 1], H, *arrays, backend=backend,
                                           faults=LinkFaults(**{**faults, **over}) if faults or over else None)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_dropped_link_delivers_exactly_nothing_inside_its_window_and_resumes_after(backend):
    N = 200
    hist = np.random.default_rng(1).standard_normal((N + 1, 3, 3))
    make = two_links(N)
    plain = rows_of(make(backend), hist)
    dropped = rows_of(make(backend, dropouts=((0, 0.5, 1.0),)), hist)
    only_other = rows_of(Network(3, [2], [1], H, np.zeros((N + 1, 1)), const(N, 1, 6), const(N, 1, 4),
                                 const(N, 1, 0.04), backend=backend), hist)
    inside = slice(50, 100)                                    # 0.5 <= t_k < 1.0
    np.testing.assert_array_equal(dropped[inside, 1, 1:], only_other[inside, 1, 1:])   # nothing from link 0
    np.testing.assert_array_equal(dropped[inside, 1, 0], plain[inside, 1, 0])          # K: k_i still counts
    np.testing.assert_array_equal(dropped[:50], plain[:50])
    np.testing.assert_array_equal(dropped[100:], plain[100:])                          # resumes, fresh values
    assert not np.array_equal(plain[inside], only_other[inside])
    net = make(backend, dropouts=((0, 0.5, 1.0),))
    for k, want in ((49, (True, False)), (50, (False, True)), (99, (False, True)), (100, (True, False))):
        active, lost = net.link_state(k)[2][0], net.link_faults(k)[0][0]
        assert (active, lost) == want, k
        assert not net.link_faults(k)[1][0]                    # a drop-out holds nothing


@pytest.mark.parametrize("backend", BACKENDS)
def test_packet_loss_zero_is_no_fault_and_one_is_the_link_off(backend):
    N = 150
    hist = np.random.default_rng(2).standard_normal((N + 1, 3, 3))
    make = two_links(N)
    plain, p0 = make(backend), make(backend, loss=(0.0, 0.0), seed=5)
    np.testing.assert_array_equal(p0._idx, plain._idx)
    np.testing.assert_array_equal(p0._F, plain._F)
    np.testing.assert_array_equal(rows_of(p0, hist), rows_of(plain, hist))
    for k in (0, 77, N):
        for a, b in zip(p0.link_state(k), plain.link_state(k)):
            np.testing.assert_array_equal(a, b)
    off = Network(3, [0, 2], [1, 1], H, np.column_stack([np.full(N + 1, 0.05), np.zeros(N + 1)]),
                  const(N, 2, 6), np.column_stack([np.zeros(N + 1), np.full(N + 1, 4.0)]),
                  np.column_stack([np.zeros(N + 1), np.full(N + 1, 0.04)]), backend=backend)
    p1 = make(backend, loss=(1.0, 0.0))
    np.testing.assert_array_equal(rows_of(p1, hist), rows_of(off, hist))
    assert p1.link_faults(10)[0].tolist() == [True, False] and p1.link_faults(10)[1].tolist() == [False, False]


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_lost_sample_holds_the_last_received_value_with_todays_weights(backend):
    N = 40
    hist = np.random.default_rng(3).standard_normal((N + 1, 2, 3))
    k_j = np.where(np.arange(N + 1) < 30, 4.0, 2.0)[:, None]
    net = Network(2, [0], [1], H, np.zeros((N + 1, 1)), const(N, 1, 6), k_j, k_j / 100, backend=backend,
                  faults=LinkFaults(loss=(0.5,), seed=7))
    rows = rows_of(net, hist)
    lost = np.random.default_rng([7, 1, 0]).random(N + 1) < 0.5      # the documented stream
    assert 5 < lost.sum() < 35 and not lost[0]                          # this seed: a useful pattern
    last = None
    for k in range(N + 1):
        if not lost[k]:
            last = k
        want = k_j[k, 0] * hist[last, 0]                                # zero delay: s_0(t_m), m = last arrival
        np.testing.assert_array_equal(rows[k, 1, 1:4], want)
        assert net.link_faults(k)[0][0] == lost[k] and net.link_faults(k)[1][0] == lost[k]
        assert net.link_state(k)[2][0] == (not lost[k]) and net.link_state(k)[1][0] == k_j[k, 0]


@pytest.mark.parametrize("backend", BACKENDS)
def test_jitter_is_reproducible_with_the_seed_clamped_at_zero_and_bounded(backend):
    N, a = 300, 0.08
    hist = np.random.default_rng(4).standard_normal((N + 1, 3, 3))
    make = two_links(N, jitter=(a, a))
    one, again, other = make(backend, seed=3), make(backend, seed=3), make(backend, seed=4)
    r1, r2, r3 = rows_of(one, hist), rows_of(again, hist), rows_of(other, hist)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(r1, r3)
    d = np.array([one.link_state(k)[0] for k in range(N + 1)])
    clamped = np.array([one.link_state(k)[3] for k in range(N + 1)])
    nominal = np.array([0.05, 0.0])
    assert (d >= 0).all() and (d <= nominal + a).all() and (d >= nominal - a - 1e-15).any()
    assert clamped[:, 1].mean() == pytest.approx(0.5, abs=0.1)      # link 2 -> 1: T = 0 +- a, half below 0
    np.testing.assert_array_equal(d[clamped], 0.0)
    assert one.clamp_count.tolist() == clamped.sum(axis=0).tolist()
    assert one.warnings == make(backend).warnings == []            # warnings are about the delays as written


@pytest.mark.parametrize("hold", ["last", "zero"])
@pytest.mark.parametrize("backend", BACKENDS)
def test_a_silent_sender_still_delivers_what_it_sent_before(backend, hold):
    # Delay 0.3 s = 30 steps, silent from t = 1.0: readings need s_0(t_k - 0.3), sent at k - 30, so
    # they arrive until k = 129 (t = 1.29) and stop from k = 130.
    N = 200
    hist = np.random.default_rng(5).standard_normal((N + 1, 2, 3))
    net = Network(2, [0], [1], H, const(N, 1, 0.3), const(N, 1, 6), const(N, 1, 4), const(N, 1, 0.04),
                  backend=backend, faults=LinkFaults(silent=((0, 1.0, hold),)))
    rows = rows_of(net, hist)
    np.testing.assert_array_equal(rows[129, 1, 1:4], 4.0 * hist[99, 0])
    want = 4.0 * hist[99, 0] if hold == "last" else np.zeros(3)
    for k in (130, 150, N):
        np.testing.assert_array_equal(rows[k, 1, 1:4], want)
    assert [net.link_faults(k)[0][0] for k in (129, 130)] == [False, True]
    assert net.link_faults(150)[1][0] == (hold == "last")


def test_no_faults_and_empty_faults_build_the_same_tables():
    N = 100
    make = two_links(N)
    a, b = make("python"), make("python", dropouts=(), silent=())
    for x, y in ((a._idx, b._idx), (a._F, b._F), (a._K, b._K), (a._log_f, b._log_f), (a._log_b, b._log_b)):
        np.testing.assert_array_equal(x, y)


def test_bad_fault_values_are_refused():
    with pytest.raises(ValueError, match="loss needs 2 values"):
        two_links(10)("python", loss=(0.5,))
    with pytest.raises(ValueError, match="bad drop-out"):
        two_links(10)("python", dropouts=((5, 0.0, 1.0),))
    with pytest.raises(ValueError, match="bad silent sender"):
        two_links(10)("python", silent=((0, 1.0, "maybe"),))
