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
  grid time (in a ring that keeps as many steps as the longest delay needs);
  s_j(t_k - T) is the linear interpolation between the two grid samples
  around t_k - T.  If t_k - T < 0 the receiver sees s_j(0).
* A delay < 0 is clamped to 0 (no link sees the future) and counted.  A zero
  delay reads s_j(t_k), the value pushed at this same step, which is why
  ``push(k)`` comes before ``coordination(k)``; a delay shorter than h
  interpolates between s_j(t_{k-1}) and s_j(t_k).  No sample that has not
  been pushed is ever read.  A delay within SNAP = 1e-9 h (core/grid.py) of a
  whole number of steps reads that grid sample exactly.
* A link whose k^j is 0 at t_k is off: its S and Phi contributions are 0
  (whatever k^s says), but its k^i still counts in K_i.
* Delays and weights depend on t only and are precomputed on the grid, a
  block of BLOCK_STEPS grid steps at a time, just before the run reaches that
  block (memory does not grow with t_end); the per-step work is O(n + L)
  gather/interpolate/scatter.  Two backends give
  the same numbers (summation in link order per receiver): plain Python
  floats (faster for few links) and vectorized numpy (faster for many); see
  ``benchmarks/bench_network.py`` for the measured crossover.
* Faults (drop-outs, packet loss, jitter, silent senders; ``faults=``, see
  :mod:`swarm_fmu.network.faults`) are folded into the same tables, block by
  block: a held sample is a gather from an earlier step, a dropped one a zero
  weight, so the per-step loop is the same with or without them.
"""
from __future__ import annotations

from itertools import chain

import numpy as np

from ..core.grid import SNAP
from .checks import argument_problems, table_problems
from .faults import Carry, LinkFaults, fold
from .link_stats import LinkStats
from .link_views import LinkViews
from .rows import CoordinationRows

#: backend "auto" uses plain Python floats up to this many links, numpy above
#: (crossover measured by benchmarks/bench_network.py on a 2-core machine).
PYTHON_MAX_LINKS = 56

#: grid steps per block of precomputed tables. Preparing a block peaks near 1.3 kB per step
#: for paper.yaml's 12 links (5 MB for 4096 steps, 21 MB for 16384); from about 1024 steps on,
#: the preparation costs the same per step whatever the block (benchmarks/bench_memory.py --blocks).
BLOCK_STEPS = 4096


def _grid_indices(delay_eff: np.ndarray, h: float, start: int = 0):
    """Lower/upper grid index and fraction of t_k - T on the grid, per (k, link), k from start."""
    k = np.arange(start, start + delay_eff.shape[0])[:, None]
    x = k - delay_eff / h  # t_k - T in steps
    r = np.rint(x)
    x = np.maximum(np.where(np.abs(x - r) < SNAP, r, x), 0.0)  # before t=0: s_j(0)
    i0 = np.floor(x).astype(np.int64)
    return i0, np.minimum(i0 + 1, k), x - i0  # i1 <= k: never read the future


def _whole(arrays):
    """A source of link tables that slices whole-grid arrays."""
    return lambda start, stop: tuple(a[start:stop] for a in arrays)


class Network(LinkViews, CoordinationRows):
    """Per-link delay lines and weights of a swarm, stepped by the master.

    Parameters
    ----------
    n_sats : number of satellites n.
    senders, receivers : int arrays (L,), 0-based satellite indices; link l
        carries s of ``senders[l]`` to ``receivers[l]``.
    h : step (s); the grid is t_k = k h, k = 0..n_steps.
    delay, k_i, k_j, k_s : float arrays (n_steps + 1, L), the scenario's
        expressions evaluated on the grid; delay (s) not yet clamped.
        :meth:`from_source` takes a function that evaluates them a block at a time instead.
    backend : "auto", "python" or "numpy" (same results; speed only).
    faults : :class:`~swarm_fmu.network.faults.LinkFaults` or None.
    block : grid steps per block of precomputed tables (default BLOCK_STEPS).

    Memory: the tables of one block of grid steps (41 L + 8 n bytes per step, 11 L more with
    faults; preparing a block peaks near 1.3 kB per step for L = 12), and the history of s
    as a ring of R steps (24 n bytes a step with numpy, ~140 n as Python tuples), R = 1 + the
    most steps back any reading on the grid goes (the constructor reads every block's delays
    once to find it; a single block keeps every step), plus 2 L held samples. Nothing else
    grows with n_steps (but arrays given to the constructor, which it only slices).
    """

    def __init__(self, n_sats, senders, receivers, h, delay, k_i, k_j, k_s, *, backend="auto",
                 faults: LinkFaults | None = None, block: int = BLOCK_STEPS):
        arrs = [np.asarray(a, dtype=float) for a in (delay, k_i, k_j, k_s)]
        problems = table_problems(arrs, np.asarray(senders).size)
        n_steps = arrs[0].shape[0] - 1 if arrs[0].ndim == 2 else 0
        self._setup(n_sats, senders, receivers, h, n_steps, _whole(arrs), backend, faults, block,
                    problems, checked=True, delays=lambda a, b: arrs[0][a:b])

    @classmethod
    def from_source(cls, n_sats, senders, receivers, h, n_steps, source, *, delays=None,
                    backend="auto", faults: LinkFaults | None = None, block: int = BLOCK_STEPS) -> "Network":
        """The network of a grid k = 0 .. n_steps whose tables ``source(start, stop)`` gives a
        block at a time: (delay, k_i, k_j, k_s), float arrays (stop - start, L) at grid steps
        start .. stop - 1. Called in order of the blocks, as the run reaches them (and once
        more for the remaining blocks if ``warnings`` or ``clamp_count`` is asked for early).
        ``delays(start, stop)``: the delay array alone (default: from ``source``); with more
        than one block, the constructor reads every block's delays once, to size the history."""
        net = cls.__new__(cls)
        net._setup(n_sats, senders, receivers, h, n_steps, source, backend, faults, block, [],
                   checked=False, delays=delays or (lambda a, b: source(a, b)[0]))
        return net

    def _setup(self, n_sats, senders, receivers, h, n_steps, source, backend, faults, block,
               problems, checked, delays):
        snd = np.ascontiguousarray(senders, dtype=np.int64).reshape(-1)
        rcv = np.ascontiguousarray(receivers, dtype=np.int64).reshape(-1)   # (rowsc reads it)
        L, n = snd.size, int(n_sats)
        problems = argument_problems(n_sats, snd, rcv, h, n_steps, block, backend, problems)
        if faults is not None and not problems:
            problems += faults.problems(L, n)
        if problems:
            raise ValueError("Network: " + "; ".join(problems))
        self.n_sats, self.n_links, self.h = n, L, float(h)
        self.senders, self.receivers = snd, rcv
        self.n_steps = int(n_steps)
        self.backend = backend if backend != "auto" else (
            "python" if L <= PYTHON_MAX_LINKS else "numpy")
        self._input, self._fault_spec = (source, checked), faults
        self._B = int(block)
        self._n_blocks = -(-(self.n_steps + 1) // self._B)
        self._rcv_list = rcv.tolist()

        # --- what the warnings and clamp_count say, accumulated block by block ---
        self._stats = LinkStats([f"link {a + 1}->{b + 1}" for a, b in zip(snd.tolist(), rcv.tolist())],
                                self.n_steps, self.h, self._n_blocks)   # satellites from 1

        # --- the history of s: 2 L held samples, then a ring of R steps of n senders ---
        self._P = 2 * L                            # row 2 l: link l's held i0 sample, 2 l + 1: i1
        self._R = 1 + (self.n_steps if self._n_blocks == 1 else self._bound(delays))
        self._pins_due = {}                        # sample index -> [(sender, held row)], copied
        self._pin_src = [-1] * self._P             # when push overwrites it; what each held row has
        if self.backend == "python":
            self._hist = [None] * (self._P + self._R * n)   # tuples (s1, s2, s3)
        else:
            self._hist = np.zeros((self._P + self._R * n, 3))
            self._histf = self._hist.reshape(-1)
            self._C = np.empty((L, 4))
        self._carry = Carry(L) if faults is not None else None
        self._next = 0                             # k of the next push
        self._start = self._end = 0                # the block in force: grid steps start .. end - 1
        self._prepare(0)

    # ----------------------------------------------------------- blocks
    def _raw(self, b: int):
        """Block b's tables as given, validated, with the jitter drawn: (d, k_i, k_j, k_s, jitter)."""
        start, stop = b * self._B, min((b + 1) * self._B, self.n_steps + 1)
        source, checked = self._input
        arrs = [np.asarray(a, dtype=float) for a in source(start, stop)]
        if not checked:
            shape = (stop - start, self.n_links)
            for name, a in zip(("delay", "k_i", "k_j", "k_s"), arrs):
                if a.shape != shape:
                    raise ValueError(f"Network: {name} of grid steps {start}..{stop - 1} has shape "
                                     f"{a.shape}, expected {shape}")
                if not np.all(np.isfinite(a)):
                    raise ValueError(f"Network: {name} has non-finite values in grid steps "
                                     f"{start}..{stop - 1}")
        f = self._fault_spec
        jit = f.jitter_table(stop - start, start) if f is not None else None
        return (*arrs, jit)

    def _in_force(self, raw, start):
        """Clamped delays as written, and with jitter: (clamped_w, delay_w, clamped, delay)."""
        d, jit = raw[0], raw[4]
        clamped_w = d < 0
        delay_w = np.where(clamped_w, 0.0, d)
        if jit is None:
            return clamped_w, delay_w, clamped_w, delay_w
        clamped = d + jit < 0
        return clamped_w, delay_w, clamped, np.where(clamped, 0.0, d + jit)

    def _bound(self, delays) -> int:
        """Most grid steps back any reading on the grid goes but a held one (before holds): every
        block's delays with the largest jitter added; a block at a time."""
        f = self._fault_spec
        amp = np.asarray(f.jitter, dtype=float) if f is not None and f.jitter is not None else 0.0
        out = 0
        for b in range(self._n_blocks):
            start, stop = b * self._B, min((b + 1) * self._B, self.n_steps + 1)
            d = np.asarray(delays(start, stop), dtype=float).reshape(stop - start, self.n_links) + amp
            d = np.where(d > 0, d, 0.0)            # NaN too: the block itself is refused when it runs
            out = max(out, self._need(_grid_indices(d, self.h, start)[0], start))
        return out

    def _accumulate(self, b, raw, forced):
        """Add block b to what the warnings and clamp_count say (blocks in order, each once)."""
        clamped_w, delay_w, clamped, _ = forced
        self._stats.add(b, b * self._B, raw[2], raw[3], clamped_w, delay_w, clamped)

    def _stats_all(self):
        """Accumulate the blocks the run has not reached yet (for warnings, clamp_count)."""
        for b in range(self._stats.blocks, self._n_blocks):
            raw = self._raw(b)
            self._accumulate(b, raw, self._in_force(raw, b * self._B))

    def _need(self, i0, start):
        """Most grid steps back any of these readings goes (-1 for none)."""
        if not i0.size:
            return 0
        return int((np.arange(start, start + i0.shape[0])[:, None] - i0).max())

    def _prepare(self, b: int):
        """Precompute block b's tables; called before step b * block is pushed."""
        B, L, n = self._B, self.n_links, self.n_sats
        start, stop = b * B, min((b + 1) * B, self.n_steps + 1)
        self._K = self._idx = self._F = self._log_f = self._log_b = None  # the old block's
        raw = self._raw(b)
        forced = self._in_force(raw, start)
        if b >= self._stats.blocks:
            self._accumulate(b, raw, forced)
        _, ki, kj, ks, _ = raw
        clamped, delay = forced[2], forced[3]
        i0, i1, f = _grid_indices(delay, self.h, start)

        kj_used, lost, held = kj, None, None
        if self._fault_spec is not None:
            i0, i1, f, kj_used, lost, held = fold(self._fault_spec, i0, i1, f, kj, self.senders, self.h,
                                                  start=start, n_rows=self.n_steps + 1, carry=self._carry)
        steps = np.arange(start, stop)[:, None]           # (rows.py: what prefetch may compute ahead)
        now = ((i0 == steps) | (i1 == steps)).any(axis=1).tolist()
        # what the log says of each link (the one place of the rule), per step (rows) and link:
        # floats delay_s, weight = k_j as written; bools active = k_j != 0 and this step's sample
        # arrived, clamped, lost, held (without faults nothing is either)
        none = np.zeros(kj.shape, dtype=bool)
        lost_l, held_l = (none if lost is None else lost), (none if held is None else held)
        log_f = np.stack([delay, kj], axis=1)
        log_b = np.stack([(kj != 0) & ~lost_l, clamped, lost_l, held_l], axis=1)
        idx = self._map(start, stop, i0, i1, held)
        K = np.zeros((stop - start, n))
        np.add.at(K, (slice(None), self.receivers), ki)  # in link order; off links count too
        ks_on = np.where(kj_used != 0, ks, 0.0)
        F = np.stack([f, kj_used, ks_on], axis=2).reshape(stop - start, 3 * L)
        self._K, self._idx, self._F, self._log_f, self._log_b, self._now = K, idx, F, log_f, log_b, now
        for a in (K, idx, F, log_f, log_b):
            a.flags.writeable = False
        self._start, self._end = start, stop

    def _map(self, start, stop, i0, i1, held):
        """History rows of the readings: the ring, or link l's held rows for a held sample the
        ring no longer has when it is read (copied there by push before it is overwritten)."""
        n, P, R, L = self.n_sats, self._P, self._R, self.n_links
        snd = self.senders
        k = np.arange(start, stop)[:, None]
        lo = k - R + 1                                    # oldest sample in the ring at step k
        out = []
        for which, a in enumerate((i0, i1)):
            rows = P + (a % R) * n + snd
            gone = a < lo
            if gone.any():
                if held is None or (gone & ~held).any():
                    raise RuntimeError("Network: internal error: a reading older than the ring")
                for l in np.flatnonzero(gone.any(axis=0)):
                    slot = 2 * l + which
                    rows[gone[:, l], l] = slot
                    need = a[gone[:, l], l]
                    for i in need[np.r_[True, need[1:] != need[:-1]]].tolist():
                        self._pin(i, int(snd[l]), slot, start)
            out.append(rows)
        if self._carry is not None:               # the next block may hold these: keep them
            for l in np.flatnonzero(self._carry.src >= 0):
                for which, i in enumerate((int(self._carry.i0[l]), int(self._carry.i1[l]))):
                    if i + R <= stop - 1:
                        self._pin(i, int(snd[l]), 2 * l + which, start)
        idx = np.stack(out, axis=2).reshape(stop - start, 2 * L)
        itype = np.int32 if P + R * n < 2**31 else np.int64
        return idx.astype(itype)

    def _pin(self, i, j, slot, start):
        """Sample i of sender j goes to held row ``slot`` when push is about to overwrite it."""
        if i + self._R < start:                       # gone already: must have been copied
            if self._pin_src[slot] != i:
                raise RuntimeError("Network: internal error: a held sample was not kept")
            return
        due = self._pins_due.setdefault(i, [])
        if (j, slot) not in due:
            due.append((j, slot))
        self._pin_src[slot] = i

    # ------------------------------------------------------------------ step
    def push(self, k: int, s) -> None:
        """Store s_j(t_k) for every satellite: ``s`` is a sequence of n 3-sequences (or an
        (n, 3) array).

        Must be called once per step, k = 0, 1, 2, ... in order.
        """
        n = self.n_sats
        if k != self._next:
            raise ValueError(f"push({k}): expected step {self._next} (pushes go in order)")
        if k > self.n_steps or len(s) != n:
            raise ValueError(f"push({k}): need k <= {self.n_steps} and {n} vectors, got {len(s)}")
        if k >= self._end:
            self._prepare(k // self._B)
        R, P, H = self._R, self._P, self._hist
        if self._pins_due:
            due = self._pins_due.pop(k - R, None)
            if due:
                at = P + ((k - R) % R) * n
                for j, slot in due:
                    H[slot] = H[at + j] if self.backend == "python" else H[at + j].copy()
        at = P + (k % R) * n
        if type(s) is np.ndarray:                 # an (n, 3) array of floats (plant_procs' sliding)
            if s.shape != (n, 3):
                raise ValueError(f"push({k}): need an ({n}, 3) array, got shape {s.shape}")
            if self.backend == "python":
                H[at:at + n] = map(tuple, s.tolist())
            else:
                self._histf[3 * at:3 * (at + n)] = s.reshape(-1)
        elif self.backend == "python":
            H[at:at + n] = map(tuple, s)
        else:
            self._histf[3 * at:3 * (at + n)] = np.fromiter(chain.from_iterable(s), float, 3 * n)
        self._next = k + 1
