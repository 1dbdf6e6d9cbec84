"""The run summary's sink: what the master feeds it at every step, folded online into the
end-of-run measures (settling, final and floor errors, peaks, IAE, torques) with memory flat in
t_end; and which pairs the summary and the log carry (``output.pairs``)."""
import math

import numpy as np

from swarm_fmu.analysis import HOLD_S, pair_names, relative_angle_deg

from .plant import SIGMA, THETA, TORQUE, TORQUE_CMD


#: steps of the run summary kept in memory at once; each full block is processed vectorised
SUMMARY_BLOCK = 4096
#: the error floor: max and median over the last FLOOR_WINDOW_S seconds of the run
FLOOR_WINDOW_S = 10.0
#: the peak error is taken over t >= PEAK_AFTER_S
PEAK_AFTER_S = 1.0
#: pairs' angles computed at once within a block (bounds the temporaries for many pairs)
PAIR_CHUNK = 256


class SummarySink:
    """The end-of-run summary, online: memory does not grow with t_end.

    Every step goes into a block of ``SUMMARY_BLOCK`` steps (theta_e, sigma and both torques of
    every satellite: one row per satellite, ROW; with a plant whose values are one array,
    FmuPlant.values, gathered from it in one numpy call); at each block end the block is
    processed at once (the torques' peaks and saturation counts, with Python's max() and > rules
    bit for bit; the pairs' theta_ij with
    relative_angle_deg) into accumulators per column -- each satellite's theta_e, then each
    pair of ``output.pairs`` (selected_pairs) -- and per tolerance: the last step above the
    tolerance (settling, analysis.settling_times' rule and floats), the final value, the rows of
    the last FLOOR_WINDOW_S seconds (floor max and median), the peak after PEAK_AFTER_S, the IAE
    (the trapezoid summed in numpy's pairwise order over the whole run: the same float as
    ``np.sum`` of the whole-array formula for a run that reaches t_end), the torque peaks and the
    saturation counts. ``keep_series``: also keep ``theta`` (steps, N) and ``sigma`` (steps, N, 3)
    of every step, for tests that inspect the series (execute() never does).
    """

    def __init__(self, scenario, keep_series: bool = True, block: int = SUMMARY_BLOCK):
        sim = scenario.simulation
        self.names = [s.name for s in scenario.satellites]
        N = len(self.names)
        self.pairs = pair_names(self.names)      #: every pair's name (the names sigma allows)
        #: (i, j) of the pairs the accumulators (table(), run_case, sweep rows) carry, and names
        self.pair_index = selected_pairs(scenario)
        self.table_pairs = [f"{self.names[i]}-{self.names[j]}" for i, j in self.pair_index]
        self.columns = self.names + self.table_pairs   #: the accumulators' columns, in order
        self.tolerances = tuple(sim.tolerances_deg)
        self.h, self.n_steps, self.t_end = sim.h, sim.n_steps, sim.t_end
        self._umax = np.array([math.inf if s.controller.u_max is None else s.controller.u_max
                               for s in scenario.satellites], dtype=float)
        self._peak = np.zeros(N)            # commanded torque, before the limit
        self._peak_applied = np.zeros(N)    # what the dynamics gets (limit, actuator faults)
        self._saturated = np.zeros(N, dtype=np.int64)
        self._rows = None                   # FmuPlant: the values' indices of each satellite's ROW
        self.steps = 0
        n = sim.n_steps + 1
        if keep_series:
            self.t = sim.times()
            self.theta = np.full((n, N), np.nan)
            self.sigma = np.full((n, N, 3), np.nan)
        self.keep_series = keep_series
        self.block = max(1, min(int(block), n))
        self._blk = np.full((self.block, N, ROW), np.nan)  # the current block
        self._b0 = 0                                      # its first step
        self._done = 0                                    # steps processed into the accumulators
        self._ij = np.array(self.pair_index, dtype=np.int64).reshape(-1, 2)
        C, T = len(self.columns), len(self.tolerances)
        self._last = np.full((T, C), -1, dtype=np.int64)  # last step above each tolerance
        self._final = np.full(C, np.nan)
        self._peak1 = np.full(C, -np.inf)
        self._any1 = False
        # the floor's rows: every step with t_k >= t_end - FLOOR_WINDOW_S
        k0 = max(0, math.floor((sim.t_end - FLOOR_WINDOW_S) / sim.h) - 2)
        while k0 < n and _t(k0, sim.h) < sim.t_end - FLOOR_WINDOW_S:
            k0 += 1
        self._k0 = k0
        self._tail = np.full((n - k0, C), np.nan)
        self._iae = _PairwiseSum(max(sim.n_steps, 0), C)
        self._prev = None                                 # the last processed row (the trapezoid)

    def __call__(self, k, t, plant, network, s):
        if k - self._b0 >= self.block:
            self._process()
        r = k - self._b0
        if self._rows is None:
            self._rows = _row_indices(plant)
        if self._rows is not False:
            self._blk[r] = np.frombuffer(plant.values())[self._rows]
        else:
            self._blk[r] = [(o[THETA], *x[SIGMA], *o[TORQUE_CMD], *o[TORQUE]) for o, x in zip(plant.out, plant.x)]
        if self.keep_series:
            self.theta[k] = self._blk[r, :, 0]
            self.sigma[k] = self._blk[r, :, 1:4]
        self.steps = k + 1

    # the torque measures, per satellite (lists of floats, ints), current to the last step
    @property
    def peak(self):
        self._process()
        return self._peak.tolist()

    @property
    def peak_applied(self):
        self._process()
        return self._peak_applied.tolist()

    @property
    def saturated(self):
        self._process()
        return self._saturated.tolist()

    # ---- the block ----------------------------------------------------------------------

    def _process(self):
        """Fold the steps of the current block not yet processed into the accumulators."""
        a, b = self._done - self._b0, self.steps - self._b0
        if b > a:
            rows = self._blk[a:b]
            m, ma = _max_abs3(rows[:, :, 4:7]), _max_abs3(rows[:, :, 7:10])
            self._peak = _running_max(self._peak, m)
            self._peak_applied = _running_max(self._peak_applied, ma)
            self._saturated += np.count_nonzero(m > self._umax, axis=0)
            self.process_rows(self._done, rows[:, :, 0], rows[:, :, 1:4])
        if self.steps - self._b0 >= self.block:          # the block is full: start the next
            self._b0 = self.steps

    def process_rows(self, k_start, theta, sigma):
        """Steps k_start .. of theta (rows, N) and sigma (rows, N, 3) into the accumulators."""
        rows = theta.shape[0]
        err = np.empty((rows, len(self.columns)))
        N = theta.shape[1]
        err[:, :N] = theta
        ij = self._ij
        for c in range(0, ij.shape[0], PAIR_CHUNK):
            p = ij[c:c + PAIR_CHUNK]
            err[:, N + c:N + c + p.shape[0]] = relative_angle_deg(sigma[:, p[:, 0]], sigma[:, p[:, 1]])
        k = np.arange(k_start, k_start + rows)
        t = k * self.h                                    # grid.times: np.arange(...) * h
        for m, tol in enumerate(self.tolerances):
            above = err > tol
            hit = above.any(axis=0)
            last = k_start + rows - 1 - np.argmax(above[::-1], axis=0)
            self._last[m] = np.where(hit, last, self._last[m])
        self._final = err[-1].copy()
        after = t >= PEAK_AFTER_S
        if after.any():
            self._peak1 = np.maximum(self._peak1, np.max(err[after], axis=0))
            self._any1 = True
        lo = max(k_start, self._k0)
        if lo < k_start + rows:
            self._tail[lo - self._k0:k_start + rows - self._k0] = err[lo - k_start:]
        # the trapezoid's terms 0.5 (e_k + e_k+1) (t_k+1 - t_k), as the whole-array formula
        if self._prev is not None:
            e = np.concatenate([self._prev[1][None], err])
            tt = np.concatenate([[self._prev[0]], t])
        else:
            e, tt = err, t
        if e.shape[0] > 1:
            self._iae.add(0.5 * (e[1:] + e[:-1]) * np.diff(tt)[:, None])
        self._prev = (t[-1], err[-1].copy())
        self._done = k_start + rows

    # ---- the results --------------------------------------------------------------------

    def accumulators(self, hold: float = HOLD_S) -> dict:
        """Per column (self.columns): ``settling`` (tolerances, columns; inf = not settled,
        0.0 = never above), ``final``, ``peak_after_1s`` (nan if the run never reached 1 s),
        ``iae`` (deg s), and ``floor_t``/``floor_rows``: the times and rows of the last
        FLOOR_WINDOW_S seconds reached (floor_measures selects from them)."""
        self._process()
        n = self.steps
        if not hold >= 0:
            raise ValueError(f"hold must be >= 0 s, got {hold!r}")
        C = len(self.columns)
        if n == 0:
            nan = np.full(C, np.nan)
            return {"settling": np.zeros((len(self.tolerances), C)), "final": nan, "peak_after_1s": nan,
                    "iae": np.zeros(C), "floor_t": np.zeros(0), "floor_rows": np.zeros((0, C))}
        t_end = _t(n - 1, self.h)
        last = self._last
        t_last = np.where(last >= 0, last, 0) * self.h
        held = (last < n - 1) & (t_end - t_last >= hold * (1 - 1e-9))
        settling = np.where(last < 0, 0.0, np.where(held, t_last, math.inf))
        kk = np.arange(self._k0, max(self._k0, n))
        return {"settling": settling, "final": self._final.copy(),
                "peak_after_1s": self._peak1.copy() if self._any1 else np.full(C, np.nan),
                "iae": self._iae.total() if n > 1 else np.zeros(C),
                "floor_t": kk * self.h, "floor_rows": self._tail[:kk.size]}

    def table(self):
        """Rows of the summary: per satellite and per pair."""
        n = self.steps
        acc = self.accumulators()
        rows = []
        for c, name in enumerate(self.columns):
            sat = c < len(self.names)
            rows.append({"name": name,
                         "settling": [None if math.isinf(x) else float(x) for x in acc["settling"][:, c]],
                         "final_deg": float(acc["final"][c]),
                         "peak_torque": self.peak[c] if sat else math.nan,
                         "peak_applied_torque": self.peak_applied[c] if sat else math.nan,
                         "saturated_share": self.saturated[c] / max(n, 1) if sat else math.nan})
        return rows


#: a satellite's row in SummarySink's block: theta_e, sigma_BN (3), torque_cmd_B (3), the applied torque (3)
ROW = 10


def _row_indices(plant):
    """(N, ROW) indices into FmuPlant.values() of each satellite's row, or False for a plant
    without one values array (state_slots: x (6), out (13), s (3) per satellite)."""
    if not (hasattr(plant, "values") and hasattr(plant, "state_slots")):
        return False
    x, out = list(range(6)), list(range(6, 19))
    cols = [out[THETA]] + x[SIGMA] + out[TORQUE_CMD] + out[TORQUE]
    return np.array([[slots[c] for c in cols] for slots in plant.state_slots], dtype=np.intp).reshape(-1, ROW)


def _max_abs3(u):
    """max(abs(u[..., 0]), abs(u[..., 1]), abs(u[..., 2])) as Python's max() picks it (the first
    of the largest; a NaN is kept only where it comes first)."""
    a = np.abs(u)
    m = a[..., 0]
    m = np.where(a[..., 1] > m, a[..., 1], m)
    return np.where(a[..., 2] > m, a[..., 2], m)


def _running_max(peak, rows):
    """peak after `if x > peak: peak = x` for each row of x in turn (NaN never replaces)."""
    top = np.fmax.reduce(rows, axis=0) if rows.shape[0] else peak
    return np.where(top > peak, top, peak)


def floor_measures(acc: dict, floor_from: float) -> tuple[np.ndarray, np.ndarray]:
    """(max, median) per column over the rows with t >= floor_from (nan where none); floor_from
    must be at least t_end - FLOOR_WINDOW_S (the rows SummarySink keeps)."""
    tail = acc["floor_rows"][acc["floor_t"] >= floor_from]
    if not tail.shape[0]:
        nan = np.full(tail.shape[1], np.nan)
        return nan, nan.copy()
    return np.max(tail, axis=0), np.median(tail, axis=0)


def _t(k: int, h: float) -> float:
    """t_k as grid.times computes it (np.arange(...) * h)."""
    return float(np.float64(k) * h)


class _PairwiseSum:
    """Column sums of a stream of rows in numpy's pairwise order for a 1-D array of `m` terms
    (numpy's pairwise_sum: leaves of <= 128 terms summed in 8 lanes, halves split at a
    multiple of 8), so that, once all `m` rows arrived, each column's total is the float
    ``np.sum`` gives for that column as one contiguous array. Rows arrive in any chunks; memory
    is one leaf plus a stack of log2(m) partial sums. If fewer than `m` rows arrive (a run that
    ended early), the partial sums are added left to right (a different order: the last bits
    may differ from np.sum of the shorter series)."""

    def __init__(self, m: int, cols: int):
        self.cols = cols
        self._events = self._tree(0, m) if m > 0 else iter(())
        self._ev = next(self._events, False)
        self._stack: list[np.ndarray] = []
        self._pending = np.zeros((0, cols))
        self._p0 = 0                   # the first pending row's index

    @classmethod
    def _tree(cls, lo, n):
        if n <= 128:
            yield (lo, n)
            return
        n2 = n // 2
        n2 -= n2 % 8
        yield from cls._tree(lo, n2)
        yield from cls._tree(lo + n2, n - n2)
        yield None                     # add the two halves

    @staticmethod
    def leaf(a: np.ndarray) -> np.ndarray:
        """numpy's pairwise_sum of a (n, cols) block of n <= 128 rows, per column."""
        n = a.shape[0]
        if n < 8:
            res = np.full(a.shape[1], -0.0)
            for i in range(n):
                res = res + a[i]
            return res
        q = n - n % 8
        r = np.add.reduce(a[:q].reshape(q // 8, 8, a.shape[1]), axis=0)   # 8 lanes, in order
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for i in range(q, n):
            res = res + a[i]
        return res

    def add(self, rows: np.ndarray):
        self._pending = np.concatenate([self._pending, rows]) if self._pending.shape[0] else rows
        end = self._p0 + self._pending.shape[0]
        used = 0
        while self._ev is not False:
            if self._ev is None:
                b = self._stack.pop()
                self._stack.append(self._stack.pop() + b)
            else:
                lo, n = self._ev
                if lo + n > end:
                    break
                self._stack.append(self.leaf(self._pending[lo - self._p0:lo - self._p0 + n]))
                used = lo + n - self._p0
            self._ev = next(self._events, False)
        if used:
            self._pending = self._pending[used:].copy()
            self._p0 += used

    def total(self) -> np.ndarray:
        parts = self._stack + ([self.leaf_any(self._pending)] if self._pending.shape[0] else [])
        if not parts:
            return np.zeros(self.cols)
        out = parts[0]
        for p in parts[1:]:
            out = out + p
        return out

    @classmethod
    def leaf_any(cls, a: np.ndarray) -> np.ndarray:
        """Pairwise sum of any number of rows (the tail of a run that ended early)."""
        if a.shape[0] <= 128:
            return cls.leaf(a)
        n2 = a.shape[0] // 2
        n2 -= n2 % 8
        return cls.leaf_any(a[:n2]) + cls.leaf_any(a[n2:])


def selected_pairs(scenario) -> list[tuple[int, int]]:
    """(i, j), i < j, of the pairs ``output.pairs`` asks for, in pair order: every pair ("all"),
    the pairs joined by a network link in either direction ("links"), or none."""
    n = len(scenario.satellites)
    mode = getattr(scenario.output, "pairs", "all")
    if mode == "none":
        return []
    if mode == "all":
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    names = [s.name for s in scenario.satellites]
    linked = {tuple(sorted((names.index(lk.sender_name), names.index(lk.receiver_name))))
              for lk in scenario.network.links}
    return sorted(linked)


def selected_pair_names(scenario) -> list[str]:
    """The names "<i>-<j>" of selected_pairs (McapRecorder(pairs=...))."""
    names = [s.name for s in scenario.satellites]
    return [f"{names[i]}-{names[j]}" for i, j in selected_pairs(scenario)]
