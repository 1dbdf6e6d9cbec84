"""What a Network says of its links for the log and the run's summary: each step's six link
columns (delay in force, weight, active, clamped, lost, held), read from the block's two tables
(Network._prepare makes them: the one place of the rule), as arrays, Python values or bytes;
and the warnings and clamp counts over the whole grid (link_stats.LinkStats)."""
from __future__ import annotations

import numpy as np


class LinkViews:
    """Network's link views (a mixin: the tables ``_log_f``, ``_log_b`` of the block in force,
    grid steps ``_start`` .. ``_end`` - 1, and the statistics ``_stats`` / ``_stats_all`` are
    Network's)."""

    def _row(self, k: int, what: str) -> int:
        """Step k's row in the block in force."""
        r = k - self._start
        if not 0 <= r < self._end - self._start:
            raise ValueError(f"{what}({k}): only grid steps {self._start}..{self._end - 1} (the block "
                             f"in force) are at hand")
        return r

    def _link_rows(self, k: int, caller: str) -> tuple:
        """The six link columns at t_k, views of the block's tables (_prepare makes them):
        delay_s, weight, active, clamped, lost, held."""
        r = self._row(k, caller)
        f, b = self._log_f[r], self._log_b[r]
        return f[0], f[1], b[0], b[1], b[2], b[3]

    def link_state(self, k: int):
        """For logging at t_k (k in the block in force): (delay_s (L,) in force (jitter added,
        then clamped), weight (L,) = k_j as written, active (L,) bool = k_j != 0 and this
        step's sample arrived, clamped (L,) bool), in the given link order."""
        return tuple(a.copy() for a in self._link_rows(k, "link_state")[:4])

    def link_faults(self, k: int):
        """For logging at t_k (k in the block in force): (lost (L,) bool: this step's sample
        did not arrive (drop-out, packet loss, silent sender); held (L,) bool: the receiver
        uses the last value it received on the link instead)."""
        return tuple(a.copy() for a in self._link_rows(k, "link_faults")[4:])

    def link_columns(self, k: int) -> tuple:
        """link_state(k) and link_faults(k) as six lists of Python values (delay_s, weight
        floats; active, clamped, lost, held bools), read once from the tables: what the log
        takes, in two numpy calls (a float and a bool table per step)."""
        r = self._row(k, "link_columns")
        (d, w), (a, c, lost, held) = self._log_f[r].tolist(), self._log_b[r].tolist()
        return d, w, a, c, lost, held

    def link_bytes(self, k: int) -> tuple[bytes, bytes]:
        """link_columns(k) as the tables' native bytes, for a log in another process: (delay_s
        then weight, 2L doubles; active, clamped, lost, held, 4L bytes of 0 or 1)."""
        r = self._row(k, "link_bytes")
        return self._log_f[r].tobytes(), self._log_b[r].tobytes()

    @property
    def clamp_count(self) -> np.ndarray:
        """int array (L,): on how many grid steps each link's delay (with jitter) was clamped at 0.

        About the whole grid: blocks the run has not reached yet are evaluated for it."""
        self._stats_all()
        return self._stats.clamp_eff.copy()

    @property
    def warnings(self) -> list[str]:
        """Messages about clamping, dT/dt >= 1 (Theorem 1; np.gradient of the clamped
        delay on the grid) and k_s on off links; satellites numbered from 1. About the
        delays and weights as given: jitter and other faults are not judged. About the
        whole grid: blocks the run has not reached yet are evaluated for it."""
        self._stats_all()
        return self._stats.warnings()
