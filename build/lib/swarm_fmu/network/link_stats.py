"""What a network says about its links' tables as given: clamped delays, dT/dt >= 1 (the delay
condition of Theorem 1) and k_s on links that are off -- accumulated a block of the grid at a
time, so that memory does not grow with the grid (Network.warnings, Network.clamp_count)."""
from __future__ import annotations

import numpy as np


class LinkStats:
    """The counts and extremes per link, over the blocks added so far (each block once, in order).

    ``names``: the links as the messages name them; ``n_steps``, ``h``: the grid; ``n_blocks``:
    how many blocks the grid has (the last block's last row is the grid's last)."""

    def __init__(self, names, n_steps: int, h: float, n_blocks: int):
        L = len(names)
        self.names, self.n_steps, self.h, self.n_blocks = list(names), n_steps, h, n_blocks
        self.blocks = 0                            #: blocks added so far
        self._prev = None                          # last two clamped delay rows (as written) so far
        self.clamp_w = np.zeros(L, dtype=np.int64)     #: grid steps with delay < 0 as written
        self.clamp_eff = np.zeros(L, dtype=np.int64)   #: grid steps with delay (+ jitter) < 0
        self.ks_off = np.zeros(L, dtype=np.int64)      #: grid steps with k_s != 0 where k_j == 0
        self.gmax = np.full(L, -np.inf)            #: largest dT/dt so far, at grid step gmax_k
        self.gmax_k = np.zeros(L, dtype=np.int64)
        self.g1_k = np.full(L, -1, dtype=np.int64)     #: first grid step with dT/dt >= 1 (-1: none)

    def add(self, b: int, start: int, kj, ks, clamped_w, delay_w, clamped):
        """Block b (grid steps from ``start``): its k_j and k_s, where its delay as written is < 0,
        that delay clamped at 0, and where the delay with jitter is < 0."""
        L = len(self.names)
        self.clamp_w += clamped_w.sum(axis=0)
        self.clamp_eff += clamped.sum(axis=0)
        self.ks_off += np.count_nonzero((kj == 0) & (ks != 0), axis=0)
        # np.gradient on the whole grid, a block at a time: a block's last row waits for the
        # next block's first (the rows kept from before are the grid's rows start - 2, start - 1)
        seg = delay_w if self._prev is None else np.concatenate([self._prev, delay_w])
        if self.n_steps >= 1 and L:
            p = seg.shape[0] - delay_w.shape[0]
            lo, hi = max(p - 1, 0), seg.shape[0] - (b < self.n_blocks - 1)
            if hi > lo:
                grad = np.gradient(seg, self.h, axis=0)[lo:hi]
                k0, cols = start - p + lo, np.arange(L)
                m = np.argmax(grad, axis=0)
                better = grad[m, cols] > self.gmax
                self.gmax = np.where(better, grad[m, cols], self.gmax)
                self.gmax_k = np.where(better, k0 + m, self.gmax_k)
                ge = grad >= 1.0
                new = ge.any(axis=0) & (self.g1_k < 0)
                self.g1_k = np.where(new, k0 + np.argmax(ge, axis=0), self.g1_k)
        self._prev = seg[-2:].copy()
        self.blocks = b + 1

    def warnings(self) -> list[str]:
        """The messages, per link in order, about the blocks added (Network.warnings)."""
        out, size, h = [], self.n_steps + 1, self.h
        for l, name in enumerate(self.names):
            c = int(self.clamp_w[l])
            if c:
                out.append(f"{name}: delay < 0 on {c} of {size} grid steps, clamped to 0 s")
            if self.g1_k[l] >= 0:
                t_max, first = float(self.gmax_k[l]) * h, float(self.g1_k[l]) * h
                out.append(f"{name}: dT/dt reaches {self.gmax[l]:.4g} at t={t_max:.6g} s "
                           f"(>= 1 from t={first:.6g} s; Theorem 1 needs dT/dt < 1)")
            c = int(self.ks_off[l])
            if c:
                out.append(f"{name}: k_s != 0 on {c} grid steps where k_j = 0; ignored (link off)")
        return out
