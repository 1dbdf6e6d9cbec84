# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""The network's per-step coordination rows (rows.CoordinationRows._rows) in C.

It is compiled once per machine, with the compiled core (swarm_fmu_fmus.compiled_pyx.ROWS); where it
could not be, rows.py computes the rows in Python, and rows.py is its oracle: the tests require
the same floats from both, for both backends, faults included (tests/lib/network/test_rowsc.py).

For receiver i the row is [K_i, S_i1, S_i2, S_i3, Phi_i]: over the links l into i, in link
order, with s_j(t_k - T) = a + f (b - a) from the two history samples a, b the link reads,
S_i += k_j s_j(t_k - T) and Phi_i += k_s sqrt(sqrt(|s_j(t_k - T)|^2)), the same IEEE operations
in the same order as rows.py (C's sqrt is correctly rounded, as math.sqrt and numpy's are; the
compiler is kept from fusing or reordering them: compiled_core.CFLAGS).

``Block(history, K, idx, F, receivers)`` holds a Network's history and one block of its tables
(K (steps, n), idx (steps, 2 L), F (steps, 3 L); made once per block, so a step costs one call
and no buffer is acquired then); ``.rows(r)`` gives step r's rows. With the python backend's
history (a list of 3-tuples of floats) it skips, as rows.py does, a link whose k_j is 0; with
the numpy backend's ((rows, 3) float64) it adds every link, as np.add.at does there. It checks
every index it reads and raises instead of reading outside the history or the rows (a history
sample never pushed is a TypeError, as in Python).
"""
from libc.math cimport sqrt
from libc.stdint cimport int32_t, int64_t
from libc.stdlib cimport free, malloc
from libc.string cimport memset


cdef inline void _add(double *o, double x, double y, double z, double kj, double ks) noexcept nogil:
    o[0] += kj * x
    o[1] += kj * y
    o[2] += kj * z
    o[3] += ks * sqrt(sqrt(x * x + y * y + z * z))


cdef class Block:
    """A Network's history and one block of its tables; ``rows(r)``: step r's coordination rows."""
    cdef readonly object tables        # the K it was made of: rows.py makes a new Block for a new one
    cdef readonly object history       # the history it reads (the same object for a Network's life)
    cdef list H_list                   # the python backend's history, or None
    cdef const double[:, ::1] H_arr    # the numpy backend's
    cdef const double[:, ::1] K, F
    cdef const int32_t[:, ::1] idx32
    cdef const int64_t[:, ::1] idx64
    cdef const int64_t[::1] rcv
    cdef bint wide
    cdef Py_ssize_t n, L, steps
    cdef double *acc

    def __cinit__(self, history, K, idx, F, receivers):
        self.acc = NULL
        self.tables, self.history = K, history
        self.K, self.F, self.rcv = K, F, receivers
        self.steps, self.n, self.L = self.K.shape[0], self.K.shape[1], self.rcv.shape[0]
        self.wide = idx.dtype.itemsize == 8
        if self.wide:
            self.idx64 = idx
        else:
            self.idx32 = idx
        shape = idx.shape
        if not (shape[0] == self.F.shape[0] == self.steps and shape[1] == 2 * self.L and self.F.shape[1] == 3 * self.L):
            raise ValueError(f"rowsc: tables of shapes {K.shape}, {idx.shape}, {F.shape} for {self.L} links")
        if type(history) is list:
            self.H_list = history
        else:
            self.H_arr = history
            if self.H_arr.shape[1] != 3:
                raise ValueError(f"rowsc: a history of {self.H_arr.shape[1]} columns, not 3")
        self.acc = <double *> malloc((4 * self.n + 4) * sizeof(double))
        if self.acc == NULL:
            raise MemoryError()

    def __dealloc__(self):
        free(self.acc)

    cdef inline int64_t _at(self, Py_ssize_t r, Py_ssize_t c) noexcept nogil:
        return self.idx64[r, c] if self.wide else self.idx32[r, c]

    def rows(self, Py_ssize_t r):
        """Step r's rows: a list of n lists [K_i, S_i1, S_i2, S_i3, Phi_i] of Python floats."""
        cdef Py_ssize_t n = self.n, L = self.L, l, rc, i
        cdef Py_ssize_t nH = len(self.H_list) if self.H_list is not None else self.H_arr.shape[0]
        cdef int64_t ia, ib
        cdef double f, kj, a0, a1, a2, b0, b1, b2
        cdef tuple ta, tb
        cdef double *acc = self.acc
        if not 0 <= r < self.steps:
            raise ValueError(f"rowsc: no step {r} in a block of {self.steps}")
        for l in range(L):
            rc, ia, ib = self.rcv[l], self._at(r, 2 * l), self._at(r, 2 * l + 1)
            if not (0 <= rc < n and 0 <= ia < nH and 0 <= ib < nH):
                raise IndexError(f"rowsc: link {l} reads outside the history or the receivers")
        memset(acc, 0, 4 * n * sizeof(double))
        if self.H_list is not None:
            for l in range(L):
                kj = self.F[r, 3 * l + 1]
                if kj == 0.0:           # link off: delivers nothing (rows.py: ``if not kj``)
                    continue
                ta, tb = self.H_list[self._at(r, 2 * l)], self.H_list[self._at(r, 2 * l + 1)]
                if ta is None or tb is None or len(ta) != 3 or len(tb) != 3:
                    raise TypeError(f"rowsc: link {l} reads a history sample that is not a 3-tuple")
                a0, a1, a2 = ta[0], ta[1], ta[2]
                b0, b1, b2 = tb[0], tb[1], tb[2]
                f = self.F[r, 3 * l]
                _add(acc + 4 * self.rcv[l], a0 + f * (b0 - a0), a1 + f * (b1 - a1), a2 + f * (b2 - a2), kj,
                     self.F[r, 3 * l + 2])
        else:
            with nogil:
                for l in range(L):
                    ia, ib = self._at(r, 2 * l), self._at(r, 2 * l + 1)
                    f, a0, a1, a2 = self.F[r, 3 * l], self.H_arr[ia, 0], self.H_arr[ia, 1], self.H_arr[ia, 2]
                    _add(acc + 4 * self.rcv[l], (self.H_arr[ib, 0] - a0) * f + a0, (self.H_arr[ib, 1] - a1) * f + a1,
                         (self.H_arr[ib, 2] - a2) * f + a2, self.F[r, 3 * l + 1], self.F[r, 3 * l + 2])
        cdef list out = []
        for i in range(n):
            out.append([self.K[r, i], acc[4 * i], acc[4 * i + 1], acc[4 * i + 2], acc[4 * i + 3]])
        return out
