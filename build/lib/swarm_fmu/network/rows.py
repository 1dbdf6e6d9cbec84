"""The per-step reading of a Network: each receiver's coordination row [K_i, S_i, Phi_i] at t_k
from the history of s and the block's tables (two backends, the same floats: summation in link
order per receiver), and the same rows computed one step ahead where they need no s(t_k).

``prefetch(k)``, called after ``push(k - 1)``: where no link at t_k reads step k's sample (every
delay in force then more than h; the first two steps, a delay of h or less, one clamped to 0 do
read it) and push(k) keeps no held sample (faults), rows(k) read only samples that are in the history
already and that push(k) leaves as they are (it writes step k's samples over step k - R's, which
no reading at t_k goes back to: R is 1 + the most steps back any reading goes). So they are
computed now, and ``coordination_rows(k)`` after push(k) returns them: the same floats. The
master calls it while the plant steps, so that a plant across processes does not wait for the
network between its workers' s and their torques (runner/master.py). Anything else (the first
step of a block too, whose tables push(k) makes): nothing is done ahead, and coordination_rows(k)
computes the rows after push(k).

``use_compiled(rowsc)``: the rows of every Network in this process computed by the compiled
rowsc.pyx (the runner loads it where it is built), which gives these floats in C.
"""
from __future__ import annotations

from math import sqrt

import numpy as np

_compiled = None         #: the compiled rowsc module (use_compiled), or None: the rows below


def use_compiled(rowsc) -> None:
    """Compute every Network's rows in this process with ``rowsc`` (the compiled rowsc.pyx's
    module; None: with the Python below, its oracle)."""
    global _compiled
    _compiled = rowsc


class CoordinationRows:
    """Network's reading side (a mixin: the history ``_hist``, the block's tables ``_K``,
    ``_idx``, ``_F`` and ``_now`` (per step of the block, whether a reading at it reads its own
    step's sample), grid steps ``_start`` .. ``_end`` - 1, ``_next``, ``_R`` and ``_pins_due``
    are Network's)."""

    _ahead = None            # (k, rows) computed by prefetch(k)
    _cblock = None           # the compiled rowsc.Block of the block's tables
    #: steps whose rows prefetch computed ahead (and coordination_rows returned)
    rows_ahead = 0

    def prefetch(self, k: int) -> bool:
        """After push(k - 1): compute coordination_rows(k) now if it needs no s(t_k) (see the
        module docstring). True if it did."""
        self._ahead = None
        r = k - self._start
        if k != self._next or not 0 <= r < self._end - self._start or self._now[r] \
                or (self._pins_due and k - self._R in self._pins_due):
            return False
        self._ahead = (k, self._rows(r))
        return True

    def coordination_rows(self, k: int) -> list[list[float]]:
        """Fast path: per receiver i a list of Python floats [K_i, S_i1, S_i2, S_i3, Phi_i].

        Needs push(k) first (k in the block in force: the last pushed step's).  Returns a
        fresh list of n lists.
        """
        if k != self._next - 1:
            self._check_past(k)
        elif self._ahead is not None and self._ahead[0] == k:
            rows, self._ahead = self._ahead[1], None
            self.rows_ahead += 1
            return rows
        return self._rows(k - self._start)   # the block in force holds the last pushed step (one block: all)

    coordination_inputs = coordination_rows  # the name runner/master.py uses

    def _check_past(self, k: int) -> None:
        if not 0 <= k < self._next:
            raise ValueError(f"coordination({k}): step {k} not pushed yet (last {self._next - 1})")
        if self._R <= self.n_steps:
            raise ValueError(f"coordination({k}): only the last pushed step {self._next - 1} (the history "
                             f"is a ring of {self._R} steps; whole-grid tables keep every step)")

    def _rows(self, r: int) -> list[list[float]]:
        """The rows of the block's step r, from the history as it is."""
        if _compiled is not None:
            b = self._cblock
            if b is None or b.tables is not self._K or b.history is not self._hist:   # a new block
                b = self._cblock = _compiled.Block(self._hist, self._K, self._idx, self._F, self.receivers)
            return b.rows(r)
        if self.backend == "numpy":
            return self._rows_numpy(r)
        H = self._hist
        out = [[K, 0.0, 0.0, 0.0, 0.0] for K in self._K[r].tolist()]
        ii = iter(self._idx[r].tolist())
        ff = iter(self._F[r].tolist())
        for rc, ia, ib, f, kj, ks in zip(self._rcv_list, ii, ii, ff, ff, ff):
            if not kj:  # link off: delivers nothing
                continue
            a0, a1, a2 = H[ia]
            b0, b1, b2 = H[ib]
            x = a0 + f * (b0 - a0)
            y = a1 + f * (b1 - a1)
            z = a2 + f * (b2 - a2)
            o = out[rc]
            o[1] += kj * x
            o[2] += kj * y
            o[3] += kj * z
            o[4] += ks * sqrt(sqrt(x * x + y * y + z * z))
        return out

    def _rows_numpy(self, r: int) -> list[list[float]]:
        L = self.n_links
        out = np.zeros((self.n_sats, 5))
        out[:, 0] = self._K[r]
        if L:
            G = self._hist.take(self._idx[r], axis=0).reshape(L, 2, 3)
            F = self._F[r].reshape(L, 3)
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
