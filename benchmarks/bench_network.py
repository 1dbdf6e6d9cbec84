"""Per-step cost of the network block: push(k) + coordination_rows(k).

    .venv/bin/python benchmarks/bench_network.py [--sweep]

Prints the median over 5 runs of the mean µs per step for the paper's case
(n = 4, all 12 directed links) and a ring (n = 64, L = 64), for both backends
and for a naive baseline (a per-link Python loop over numpy rows that
recomputes clamping and interpolation every step), plus the ratio to that
baseline measured in the same run, each backend with its rows computed by rows.py and by the
compiled rowsc (as swarm-run does where it is built); the ratio is auto's, as swarm-run runs
it.  ``--sweep`` adds rings of growing size to locate the Python/numpy crossover
(``network.PYTHON_MAX_LINKS``).
"""
from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from swarm_fmu.network import Network
from swarm_fmu.network.block import PYTHON_MAX_LINKS

H = 0.01  # s


def scenario(senders, receivers, n_steps):
    """Paper-like delays (some negative: clamped) and switching weights."""
    L = len(senders)
    t = np.arange(n_steps + 1)[:, None] * H
    delay = 0.8 + 0.5 * np.sin(t / 10) * np.cos(t / 5) + np.linspace(-0.7, 0.4, L)
    k_j = 4.0 * (np.mod(t + np.linspace(0.0, 3.0, L), 7.0) <= 6.0)
    return delay, np.full_like(delay, 6.0), k_j, k_j / 100


class Naive:
    """Baseline: the obvious per-link loop, everything recomputed per step."""

    def __init__(self, n, senders, receivers, h, delay, k_i, k_j, k_s):
        self.n, self.snd, self.rcv, self.h = n, senders, receivers, h
        self.delay, self.k_i, self.k_j, self.k_s = delay, k_i, k_j, k_s
        self.hist = np.zeros((delay.shape[0], n, 3))

    def push(self, k, s):
        self.hist[k] = s

    def coordination_rows(self, k):
        K, S, Phi = np.zeros(self.n), np.zeros((self.n, 3)), np.zeros(self.n)
        for l, (j, i) in enumerate(zip(self.snd, self.rcv)):
            K[i] += self.k_i[k, l]
            if self.k_j[k, l] == 0:
                continue
            x = max(k - max(self.delay[k, l], 0.0) / self.h, 0.0)
            i0 = int(np.floor(x))
            f = x - i0
            v = (1 - f) * self.hist[i0, j] + f * self.hist[min(i0 + 1, k), j]
            S[i] += self.k_j[k, l] * v
            Phi[i] += self.k_s[k, l] * np.sqrt(np.linalg.norm(v))
        return np.column_stack([K, S, Phi]).tolist()


def us_per_step(make, s_seq, n_steps, runs=5, compiled=None):
    """Median over `runs` of the mean µs per (push + coordination_rows) step; ``compiled``: the
    rows computed by that rowsc module (None: by rows.py)."""
    from swarm_fmu.network import rows
    out = []
    for _ in range(runs):
        rows.use_compiled(compiled)
        net = make()
        t0 = time.perf_counter()
        for k in range(n_steps + 1):
            net.push(k, s_seq[k])
            net.coordination_rows(k)
        out.append((time.perf_counter() - t0) / (n_steps + 1) * 1e6)
    rows.use_compiled(None)
    return statistics.median(out)


def rowsc():
    """The compiled rows' module as swarm-run loads it (built if it is not), or None."""
    from swarm_fmu import extension
    from swarm_fmu_fmus.compiled_pyx import ROWS
    return extension.load(ROWS.build(), ROWS.name, ROWS.fallback)


def case(label, n, senders, receivers, n_steps, naive_steps):
    senders, receivers = np.asarray(senders), np.asarray(receivers)
    arrays = scenario(senders, receivers, n_steps)
    s_seq = np.random.default_rng(0).standard_normal((n_steps + 1, n, 3)).tolist()
    res, c = {}, rowsc()
    for b in ("python", "numpy"):
        res[b] = us_per_step(lambda: Network(n, senders, receivers, H, *arrays, backend=b),
                             s_seq, n_steps)
        if c is not None:
            res[b + "+C"] = us_per_step(lambda: Network(n, senders, receivers, H, *arrays, backend=b),
                                        s_seq, n_steps, compiled=c)
    short = [a[:naive_steps + 1] for a in arrays]
    res["naive"] = us_per_step(lambda: Naive(n, senders, receivers, H, *short), s_seq,
                               naive_steps)
    auto = Network(n, senders, receivers, H, *short).backend
    comp = (f"  with the rows in C: python {res['python+C']:6.1f}  numpy {res['numpy+C']:6.1f}"
            if "python+C" in res else "  (rows in C not built)")
    best = res.get(auto + "+C", res[auto])
    print(f"{label:<22} L={len(senders):<4} python {res['python']:7.1f}  numpy {res['numpy']:7.1f}"
          f"  naive {res['naive']:8.1f} µs/step{comp} | auto={auto}: "
          f"{res['naive'] / best:.1f}x faster than naive")


def main(argv):
    print(f"median of 5 runs, h = {H} s; PYTHON_MAX_LINKS = {PYTHON_MAX_LINKS}")
    full = [(j, i) for i in range(4) for j in range(4) if j != i]
    case("paper n=4 (all links)", 4, [j for j, _ in full], [i for _, i in full], 10000, 2000)
    ring = np.arange(64)
    case("ring n=64", 64, ring, (ring + 1) % 64, 3000, 300)
    if "--sweep" in argv:
        for n in (8, 16, 24, 32, 48, 96, 128):
            r = np.arange(n)
            case(f"ring n={n}", n, r, (r + 1) % n, 3000, 100)
        star = np.arange(1, 64)
        case("star n=64 (into 0)", 64, star, np.zeros(63, int), 3000, 100)


if __name__ == "__main__":
    main(sys.argv[1:])
