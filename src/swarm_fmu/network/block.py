"""Delay/topology network block: delayed, weighted coordination inputs.

For every directed link j -> i (sender j, receiver i) the controller of
satellite i needs s_j delayed by T_ij(t) and the link weights (docs/model.md,
"Network").  Per receiver the block delivers three quantities, whatever the swarm
size::

    K_i   = sum_{links j->i} k^i_ij(t_k)
    S_i   = sum_{links j->i} k^j_ij(t_k) * s_j(t_k - T_ij(t_k))          (3-vector)
    Phi_i = sum_{links j->i} k^s_ij(t_k) * ||s_j(t_k - T_ij(t_k))||^(1/2)

so that u^c_i = -P0_i (K_i s_i - S_i + Phi_i sgn(s_i)).

Units: t, h and delays in s; s in the controller's units; k^i, k^j in 1/s,
k^s such that k^s ||s||^(1/2) has the units of k^j s.

Semantics (the readings of docs/model.md, "Network"):

* Time is the integer clock t_k = k h.  Every sender's s is stored at every
  grid time; s_j(t_k - T) is the linear interpolation between the two grid
  samples around t_k - T.  If t_k - T < 0 the receiver sees s_j(0).
* A delay < 0 is clamped to 0 (no link sees the future) and counted.  A zero
  delay reads s_j(t_k), the value pushed at this same step, which is why
  ``push(k)`` comes before ``coordination(k)``; a delay shorter than h
  interpolates between s_j(t_{k-1}) and s_j(t_k).  No sample that has not
  been pushed is ever read.  A delay within SNAP = 1e-9 h (core/grid.py) of a
  whole number of steps reads that grid sample exactly.
* A link whose k^j is 0 at t_k is off: its S and Phi contributions are 0
  (whatever k^s says), but its k^i still counts in K_i.
* Delays and weights depend on t only and are precomputed on the grid; the
  per-step work is O(n + L) gather/interpolate/scatter.  Two backends give
  the same numbers (summation in link order per receiver): plain Python
  floats (faster for few links) and vectorized numpy (faster for many); see
  ``benchmarks/bench_network.py`` for the measured crossover.
* Faults (drop-outs, packet loss, jitter, silent senders; ``faults=``, see
  :mod:`swarm_fmu.network.faults`) are folded into the same tables before the
  run: a held sample is a gather from an earlier step, a dropped one a zero
  weight, so the per-step loop is the same with or without them.
"""
from __future__ import annotations

from itertools import chain
from math import sqrt

import numpy as np

from ..core.grid import SNAP
from ..grid import times
from .faults import LinkFaults, fold

#: backend "auto" uses plain Python floats up to this many links, numpy above
#: (crossover measured by benchmarks/bench_network.py on a 2-core machine).
PYTHON_MAX_LINKS = 56


def _grid_indices(delay_eff: np.ndarray, h: float):
    """Lower/upper grid index and fraction of t_k - T on the grid, per (k, link)."""
    k = np.arange(delay_eff.shape[0])[:, None]
    x = k - delay_eff / h  # t_k - T in steps
    r = np.rint(x)
    x = np.maximum(np.where(np.abs(x - r) < SNAP, r, x), 0.0)  # before t=0: s_j(0)
    i0 = np.floor(x).astype(np.int64)
    return i0, np.minimum(i0 + 1, k), x - i0  # i1 <= k: never read the future


class Network:
    """Per-link delay lines and weights of a swarm, stepped by the master.

    Parameters
    ----------
    n_sats : number of satellites n.
    senders, receivers : int arrays (L,), 0-based satellite indices; link l
        carries s of ``senders[l]`` to ``receivers[l]``.
    h : step (s); the grid is t_k = k h, k = 0..n_steps.
    delay, k_i, k_j, k_s : float arrays (n_steps + 1, L), the scenario's
        expressions evaluated on the grid; delay (s) not yet clamped.
    backend : "auto", "python" or "numpy" (same results; speed only).
    faults : :class:`~swarm_fmu.network.faults.LinkFaults` or None.

    Memory per grid step: 41 L + 8 n bytes of tables (11 L more with faults),
    plus the history of s (24 n bytes with numpy, ~140 n as Python tuples).
    """

    def __init__(self, n_sats, senders, receivers, h, delay, k_i, k_j, k_s, *, backend="auto",
                 faults: LinkFaults | None = None):
        snd = np.asarray(senders, dtype=np.int64).reshape(-1)
        rcv = np.asarray(receivers, dtype=np.int64).reshape(-1)
        arrs = [np.asarray(a, dtype=float) for a in (delay, k_i, k_j, k_s)]
        L, n = snd.size, int(n_sats)
        problems = []
        if n < 1:
            problems.append(f"n_sats must be >= 1, got {n_sats}")
        if not h > 0:
            problems.append(f"h must be > 0 s, got {h}")
        if rcv.size != L:
            problems.append(f"senders has {L} links, receivers {rcv.size}")
        elif L:
            if min(snd.min(), rcv.min()) < 0 or max(snd.max(), rcv.max()) >= n:
                problems.append(f"satellite indices must be in 0..{n - 1}")
            if np.any(snd == rcv):
                problems.append("self-links j->j are not allowed (the sum is over j != i)")
            if len(set(zip(snd.tolist(), rcv.tolist()))) != L:
                problems.append("duplicate links")
        for name, a in zip(("delay", "k_i", "k_j", "k_s"), arrs):
            if a.ndim != 2 or a.shape[1] != L or a.shape[0] < 1:
                problems.append(f"{name} must have shape (n_steps + 1, {L}), got {a.shape}")
            elif not np.all(np.isfinite(a)):
                problems.append(f"{name} has non-finite values")
        if not problems and len({a.shape for a in arrs}) != 1:
            problems.append(f"delay, k_i, k_j, k_s differ in shape: {[a.shape for a in arrs]}")
        if backend not in ("auto", "python", "numpy"):
            problems.append(f"backend must be 'auto', 'python' or 'numpy', got {backend!r}")
        if faults is not None and not problems:
            problems += faults.problems(L, n)
        if problems:
            raise ValueError("Network: " + "; ".join(problems))
        d, ki, kj, ks = arrs
        self.n_sats, self.n_links, self.h = n, L, float(h)
        self.senders, self.receivers = snd, rcv
        self.n_steps = d.shape[0] - 1
        self.backend = backend if backend != "auto" else (
            "python" if L <= PYTHON_MAX_LINKS else "numpy")

        # --- everything that depends on t only, on the whole grid ---
        self._clamped = d < 0
        self._delay = np.where(self._clamped, 0.0, d)
        self._warnings = self._check(kj, ks)       # about the delays as written, before jitter
        jitter = faults.jitter_table(d.shape[0]) if faults is not None else None
        if jitter is not None:
            self._clamped = d + jitter < 0
            self._delay = np.where(self._clamped, 0.0, d + jitter)
        i0, i1, f = _grid_indices(self._delay, self.h)
        self._faults, kj_used = None, kj
        if faults is not None:   # for the log: k_j as written, active, lost, held
            i0, i1, f, kj_used, lost, held = fold(faults, i0, i1, f, kj, snd, self.h)
            self._faults = (kj.copy(), (kj != 0) & ~lost, lost, held)
        K = np.zeros((d.shape[0], n))
        np.add.at(K, (slice(None), rcv), ki)  # in link order; off links count too
        self._K = K
        itype = np.int32 if d.shape[0] * n < 2**31 else np.int64
        # per (k, link): flat history index of the two samples, [f, k_j, k_s on]
        self._idx = np.stack([i0 * n + snd, i1 * n + snd], axis=2).astype(itype)
        self._idx = self._idx.reshape(d.shape[0], 2 * L)
        ks_on = np.where(kj_used != 0, ks, 0.0)
        self._F = np.stack([f, kj_used, ks_on], axis=2).reshape(d.shape[0], 3 * L)
        self._rcv_list = rcv.tolist()
        for a in (self._clamped, self._delay, self._K, self._idx, self._F, *(self._faults or ())):
            a.flags.writeable = False

        # --- history of s, preallocated; k of the next push ---
        self._next = 0
        if self.backend == "python":
            self._hist = [None] * (d.shape[0] * n)  # tuples (s1, s2, s3)
        else:
            self._hist = np.zeros((d.shape[0] * n, 3))
            self._histf = self._hist.reshape(-1)
            self._C = np.empty((L, 4))

    def _check(self, kj, ks):
        out = []
        t = times(self.n_steps, self.h)
        grad = np.gradient(self._delay, self.h, axis=0) if self.n_steps >= 1 else None
        for l in range(self.n_links):
            name = f"link {self.senders[l] + 1}->{self.receivers[l] + 1}"  # 1-based sats
            c = int(self._clamped[:, l].sum())
            if c:
                out.append(f"{name}: delay < 0 on {c} of {t.size} grid steps, clamped to 0 s")
            if grad is not None and np.any(grad[:, l] >= 1.0):
                m = int(np.argmax(grad[:, l]))
                first = t[np.argmax(grad[:, l] >= 1.0)]
                out.append(f"{name}: dT/dt reaches {grad[m, l]:.4g} at t={t[m]:.6g} s "
                           f"(>= 1 from t={first:.6g} s; Theorem 1 needs dT/dt < 1)")
            c = int(np.count_nonzero((kj[:, l] == 0) & (ks[:, l] != 0)))
            if c:
                out.append(f"{name}: k_s != 0 on {c} grid steps where k_j = 0; ignored (link off)")
        return out

    # ------------------------------------------------------------------ step
    def push(self, k: int, s) -> None:
        """Store s_j(t_k) for every satellite: ``s`` is a sequence of n 3-sequences.

        Must be called once per step, k = 0, 1, 2, ... in order.
        """
        n = self.n_sats
        if k != self._next:
            raise ValueError(f"push({k}): expected step {self._next} (pushes go in order)")
        if k > self.n_steps or len(s) != n:
            raise ValueError(f"push({k}): need k <= {self.n_steps} and {n} vectors, got {len(s)}")
        if self.backend == "python":
            self._hist[k * n:(k + 1) * n] = map(tuple, s)
        else:
            self._histf[3 * n * k:3 * n * (k + 1)] = np.fromiter(chain.from_iterable(s), float, 3 * n)
        self._next = k + 1

    def coordination_rows(self, k: int) -> list[list[float]]:
        """Fast path: per receiver i a list of Python floats [K_i, S_i1, S_i2, S_i3, Phi_i].

        Needs push(k) first.  Returns a fresh list of n lists.
        """
        if not 0 <= k < self._next:
            raise ValueError(f"coordination({k}): step {k} not pushed yet (last {self._next - 1})")
        if self.backend == "numpy":
            return self._rows_numpy(k)
        H = self._hist
        out = [[K, 0.0, 0.0, 0.0, 0.0] for K in self._K[k].tolist()]
        ii = iter(self._idx[k].tolist())
        ff = iter(self._F[k].tolist())
        for r, ia, ib, f, kj, ks in zip(self._rcv_list, ii, ii, ff, ff, ff):
            if not kj:  # link off: delivers nothing
                continue
            a0, a1, a2 = H[ia]
            b0, b1, b2 = H[ib]
            x = a0 + f * (b0 - a0)
            y = a1 + f * (b1 - a1)
            z = a2 + f * (b2 - a2)
            o = out[r]
            o[1] += kj * x
            o[2] += kj * y
            o[3] += kj * z
            o[4] += ks * sqrt(sqrt(x * x + y * y + z * z))
        return out

    coordination_inputs = coordination_rows  # the name runner/master.py uses

    def _rows_numpy(self, k: int) -> list[list[float]]:
        L = self.n_links
        out = np.zeros((self.n_sats, 5))
        out[:, 0] = self._K[k]
        if L:
            G = self._hist.take(self._idx[k], axis=0).reshape(L, 2, 3)
            F = self._F[k].reshape(L, 3)
            a = G[:, 0]
            v = G[:, 1] - a
            v *= F[:, 0:1]
            v += a  # s_j(t_k - T), same formula as the Python backend
            C = self._C
            np.multiply(v, F[:, 1:2], out=C[:, :3])
            nn = v[:, 0] * v[:, 0]
            nn += v[:, 1] * v[:, 1]
            nn += v[:, 2] * v[:, 2]
            np.sqrt(nn, out=nn)
            np.sqrt(nn, out=nn)
            np.multiply(nn, F[:, 2], out=C[:, 3])
            np.add.at(out[:, 1:], self.receivers, C)  # sequential: same sums as Python
        return out.tolist()

    def coordination(self, k: int):
        """After push(k): numpy arrays K (n,), S (n, 3), Phi (n,) at t_k.

        Built from :meth:`coordination_rows`, which the master should prefer
        (Python floats, no numpy round trip).
        """
        a = np.array(self.coordination_rows(k), dtype=float).reshape(self.n_sats, 5)
        return a[:, 0].copy(), a[:, 1:4].copy(), a[:, 4].copy()

    # --------------------------------------------------------------- logging
    def link_state(self, k: int):
        """For logging at t_k: (delay_s (L,) in force (jitter added, then clamped), weight (L,)
        = k_j as written, active (L,) bool = k_j != 0 and this step's sample arrived, clamped
        (L,) bool), in the given link order."""
        if self._faults is None:
            w = self._F[k, 1::3].copy()
            return self._delay[k].copy(), w, w != 0, self._clamped[k].copy()
        kj, active, _, _ = self._faults
        return self._delay[k].copy(), kj[k].copy(), active[k].copy(), self._clamped[k].copy()

    def link_faults(self, k: int):
        """For logging at t_k: (lost (L,) bool: this step's sample did not arrive (drop-out,
        packet loss, silent sender); held (L,) bool: the receiver uses the last value it
        received on the link instead)."""
        if self._faults is None:
            z = np.zeros(self.n_links, dtype=bool)
            return z, z.copy()
        _, _, lost, held = self._faults
        return lost[k].copy(), held[k].copy()

    @property
    def clamp_count(self) -> np.ndarray:
        """int array (L,): on how many grid steps each link's delay (with jitter) was clamped at 0."""
        return self._clamped.sum(axis=0)

    @property
    def warnings(self) -> list[str]:
        """Messages about clamping, dT/dt >= 1 (Theorem 1; np.gradient of the clamped
        delay on the grid) and k_s on off links; satellites numbered from 1. About the
        delays and weights as given: jitter and other faults are not judged."""
        return list(self._warnings)
