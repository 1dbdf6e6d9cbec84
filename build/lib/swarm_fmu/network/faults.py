"""Network faults on the time grid: link drop-outs, packet loss, delay jitter, silent senders.

Everything is decided for every (grid step k, link l) from the seed, a block of grid steps at a
time before that block runs; :class:`swarm_fmu.network.Network` folds the result into its
gather tables, so a run with faults steps through exactly the loop of a run without (no
per-step RNG, no extra branch).

Semantics (``docs/scenario-format.md``, "Faults"); t_k = k h, a time ``x`` given in seconds
acts from the first grid step with t_k >= x (within 1e-9 h):

* **jitter** a_l: the link's delay at t_k is T_l(t_k) + u, u uniform in [-a_l, a_l) drawn
  per (k, l), then clamped at 0 like any delay.
* **drop-out** [start, end) on link l: at every t_k with start <= t_k < end the link is
  *blocked*: it delivers nothing (its S and Phi contributions are 0; its k^i still counts in
  K, as for a link whose k^j is 0).
* **packet loss** p_l: at every step the link's sample is *lost* with probability p_l
  (Bernoulli per (k, l)); the receiver then *holds* the last value it received on that link,
  i.e. the value s_j(t_m - T_l(t_m)) delivered at the last step m < k that was neither lost
  nor blocked, weighted with this step's k^j(t_k), k^s(t_k). Before anything was received it
  gets nothing (as if blocked); so p = 1 is the link being off, p = 0 no fault at all.
* **silent sender** j from ``start``: j sends none of its samples s_j(t_m) with
  t_m >= start. A receiver whose reading s_j(t_k - T) needs such a sample (the newer of the
  two samples it interpolates between, or the one it reads exactly) does not get it; what
  was sent before still arrives after its delay. ``hold: last``: as a lost sample (the
  receiver keeps the last value received on that link); ``hold: zero``: as a blocked link.
* A blocked step stays blocked whatever else applies; the value held across a drop-out is
  the last one received before it.

Random streams: packet loss of link l uses ``numpy.random.default_rng([seed, 1, l])``,
jitter ``default_rng([seed, 2, l])``: a link's pattern depends on the seed and its position in
the link list only, not on the other links' settings. Row k of a stream is its k-th draw
whichever block asks for it (the generator is advanced to the block's first row), so the
blocks together draw exactly the numbers one draw over the whole grid would.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

from ..core.grid import first_step_at_or_after

HOLDS = ("last", "zero")
_LOSS, _JITTER = 1, 2           # random stream ids


@dataclass(frozen=True)
class LinkFaults:
    """What goes wrong on the links, in the network block's link order (L links).

    loss : per link, probability in [0, 1] that a step's sample is lost (None: none).
    jitter : per link, amplitude a >= 0 in s of the uniform delay jitter (None: none).
    dropouts : (link index, start s, end s) windows, end may be inf.
    silent : (sender satellite index, start s, hold "last" | "zero").
    seed : the run's seed (``simulation.seed``).
    """

    loss: tuple | None = None
    jitter: tuple | None = None
    dropouts: tuple = ()
    silent: tuple = ()
    seed: int = 0

    def problems(self, n_links: int, n_sats: int) -> list[str]:
        out = []
        for name, v, ok in (("loss", self.loss, lambda x: 0.0 <= x <= 1.0),
                            ("jitter", self.jitter, lambda x: 0.0 <= x < float("inf"))):
            if v is not None and (len(v) != n_links or not all(ok(float(x)) for x in v)):
                out.append(f"faults: {name} needs {n_links} values in range, got {v!r}")
        for l, start, end in self.dropouts:
            if not (0 <= l < n_links and start == start and end == end and start < end):
                out.append(f"faults: bad drop-out {(l, start, end)!r}")
        for j, start, hold in self.silent:
            if not (0 <= j < n_sats and start == start and hold in HOLDS):
                out.append(f"faults: bad silent sender {(j, start, hold)!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            out.append(f"faults: seed must be an integer >= 0, got {self.seed!r}")
        return out

    def jitter_table(self, n_rows: int, start: int = 0) -> np.ndarray | None:
        """(n_rows, L) seconds to add to the delays at grid steps start .. start + n_rows - 1,
        or None without jitter."""
        if self.jitter is None or not any(self.jitter):
            return None
        out = np.zeros((n_rows, len(self.jitter)))
        for l, a in enumerate(self.jitter):
            if a:
                out[:, l] = stream(self.seed, _JITTER, l, start).uniform(-a, a, n_rows)
        return out


def stream(seed: int, kind: int, link: int, start: int) -> np.random.Generator:
    """``numpy.random.default_rng([seed, kind, link])`` advanced past its first ``start`` draws.

    Every draw used here (``random``, ``uniform``) takes one 64-bit output of the PCG64 bit
    generator, so the next draw is the one a fresh stream would give as its draw ``start``.
    """
    bits = np.random.PCG64(np.random.SeedSequence([seed, kind, link]))
    if start:
        bits.advance(start)
    return np.random.Generator(bits)


def first_step(x: float, h: float, n_rows: int) -> int:
    """Index of the first grid step with t_k >= x (within 1e-9 h), clipped to [0, n_rows]."""
    if not isfinite(x):
        return 0 if x < 0 else n_rows
    return min(n_rows, first_step_at_or_after(x, h))


class Carry:
    """What a block's fold hands the next: per link, the last grid step whose sample was
    delivered (-1: none yet) and that step's reading (grid indices i0, i1, fraction f)."""

    def __init__(self, n_links: int):
        self.src = np.full(n_links, -1, dtype=np.int64)
        self.i0 = np.zeros(n_links, dtype=np.int64)
        self.i1 = np.zeros(n_links, dtype=np.int64)
        self.f = np.zeros(n_links)


def fold(faults: LinkFaults, i0, i1, f, k_j, senders, h, *, start: int = 0, n_rows: int | None = None,
         carry: Carry | None = None):
    """Fold the faults into the network's per-(k, l) gather tables of grid steps start ...

    i0, i1, f : the grid indices and fraction of each reading (after jitter and clamping), one
        row per grid step from ``start``; k_j likewise.
    n_rows : rows of the whole grid (default: these rows are the whole grid); ``carry``: what
        the fold of the block before left (None: this block starts the grid), updated in place.
    Returns (i0, i1, f, k_j_eff, lost, held): a held step reads the tables of its source
    step; k_j_eff is 0 where nothing is delivered; ``lost`` marks the steps whose own sample
    did not arrive, ``held`` those where the receiver uses the last received value.
    """
    rows, L = i0.shape
    n_rows = rows if n_rows is None else n_rows
    carry = Carry(L) if carry is None else carry
    stop = start + rows
    lost = np.zeros((rows, L), dtype=bool)       # sample missing, receiver holds
    blocked = np.zeros((rows, L), dtype=bool)    # nothing delivered
    for l, a, b in faults.dropouts:
        a, b = max(first_step(a, h, n_rows), start), min(first_step(b, h, n_rows), stop)
        if a < b:
            blocked[a - start:b - start, l] = True
    if faults.loss is not None:
        for l, p in enumerate(faults.loss):
            if p:
                lost[:, l] = stream(faults.seed, _LOSS, l, start).random(rows) < p
    if faults.silent:
        newest = np.where(f > 0, i1, i0)           # the newest sample each reading needs
        for j, at, hold in faults.silent:
            cols = np.flatnonzero(np.asarray(senders) == j)
            late = newest[:, cols] >= first_step(at, h, n_rows)
            target = lost if hold == "last" else blocked
            target[:, cols] |= late
    delivered = ~(lost | blocked)
    k = np.arange(start, stop)[:, None]
    src = np.maximum(np.maximum.accumulate(np.where(delivered, k, -1), axis=0), carry.src)  # last delivered step
    held = lost & ~blocked & (src >= 0)
    own = (i0, i1, f)
    if held.any():
        here = src >= start
        s = np.where(held & here, src - start, k - start)
        old = held & ~here                         # its source is in an earlier block
        i0, i1, f = (np.where(old, c, np.take_along_axis(a, s, axis=0))
                     for a, c in zip(own, (carry.i0, carry.i1, carry.f)))
    got = delivered.any(axis=0)
    if got.any() and rows:
        last = rows - 1 - np.argmax(delivered[::-1], axis=0)
        cols = np.flatnonzero(got)
        carry.src[cols] = start + last[cols]
        for c, a in zip((carry.i0, carry.i1, carry.f), own):
            c[cols] = a[last[cols], cols]
    k_j_eff = np.where(delivered | held, k_j, 0.0)
    return i0, i1, f, k_j_eff, ~delivered, held
