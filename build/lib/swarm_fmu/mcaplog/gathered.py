"""A logged step taken straight from a plant's values and the network's link bytes
(McapRecorder.gather, then write_raw): the text of every value of the step's messages, in the
order of the step's template, with no Python loop over the satellites' state values or the links.

The step's floats are gathered from the values at once into a list (or, for a large swarm, a
float64 array) laid out in the template's order of floats: the states, the reference, /pairs,
the links' delay and weight, the /tf quaternions, the extras. /pairs and the /tf quaternions are
computed with write_step's formulas (for a large swarm over all of it at once, with the same
operations: analysis.pair_angles_deg_of), so the floats are the same bit for bit; one orjson
call writes them all (the same text for a float64 array as for Python floats: the shortest that
reads back as the same float, nan and inf as null). The links' flags and the /tf stamps are
texts of their own, put into place with one itemgetter. numpy costs some µs per call, so a
small swarm stays in Python (NUMPY_FROM). write_step's bytes from the same step, either way
(tests/lib/mcaplog/test_mcap_gathered.py).

Where the compiled step encoder (stepc.pyx) is built, McapRecorder loads it (load_stepc) and
StepGather.encoder hands it this layout: it does all of the above and the records' headers in C,
with the same bytes (tests/lib/mcaplog/test_mcap_stepc.py).
"""
from __future__ import annotations

import math
import operator
import struct
from array import array

import numpy as np
from orjson import OPT_SERIALIZE_NUMPY, dumps

from ..analysis import pair_angles_deg, pair_angles_deg_of
from ..extension import load
from .links import STATE_FLOATS
from .template import pieces
from .tf import mrp_to_quat_xyzw, mrp_to_quat_xyzw_rows

_NS = 1_000_000_000
_BOOL = (b"false",) + (b"true",) * 255      #: a link flag's byte -> its JSON text (bool(): nonzero is true)
#: satellites from which a step is gathered with numpy, and pairs from which /pairs is: numpy's
#: cost per call is some µs here. Measured ad hoc on 2026-12-24 (write_raw on rings of 8-128
#: satellites, CPU time, medians of 5): the two forms equal at 64 satellites, numpy 12 % faster
#: at 128 and the lists 30 % faster at 8; numpy /pairs slower than Python's below 128 pairs
NUMPY_FROM, NUMPY_PAIRS_FROM = 100, 128


def _pair_one(r, b) -> float:
    """theta (deg) of a pair with sigma_i = r and sigma_j = b, as pair_angles_deg computes it."""
    return pair_angles_deg([r, b], [(0, 1)])[0]


def load_stepc(path):
    """The compiled step encoder's module at ``path`` (None: none), loaded once per process; None,
    after one line on stderr, if it cannot be loaded there (another interpreter's build, say)."""
    return load(path, "stepc", "writing the log in Python (slower, the same bytes)")


def text_encoder(stepc, template: bytes, channels):
    """write_step's stepc encoder for ``template`` and its messages' ``channels`` (``stepc``: the
    loaded module, or None: none), or None: none loaded, or a template it cannot take, which
    stays in Python (tests/runner/test_log_encoder.py checks that swarm-run's recorders have it)."""
    if stepc is None:
        return None
    try:
        return stepc.text_encoder(pieces(template), channels)
    except ValueError:
        return None


class StepGather:
    """Where a step's values are (``gather``'s arguments: ``size`` doubles; per satellite the
    indexes of its 22 state floats in write_step's flat order; the 6 of sigma_RN and
    omega_RN_R; the extras'), for a recorder of ``n_sats`` satellites, ``n_links`` links and
    ``n_extra`` extra values; ``pairs``: the (i, j) of the pairs /pairs carries
    (McapRecorder.measures_pairs). ``texts(t, values, link_floats, link_flags)``: the step's
    template's values. Raises ValueError for indexes that do not fit."""

    def __init__(self, size, states, reference, extras, n_sats: int, n_links: int, n_extra: int, pairs):
        self.args = size, states, reference, extras     #: as given (McapRecorder.measures_pairs makes it again)
        size = operator.index(size)
        n = len(states)
        states = [[operator.index(i) for i in ix] for ix in states]
        reference = [operator.index(i) for i in reference]
        extras = [operator.index(i) for i in extras]
        every = [i for ix in states for i in ix] + reference + extras
        if (n != n_sats or any(len(ix) != STATE_FLOATS for ix in states) or len(reference) != 6
                or len(extras) != n_extra):
            raise ValueError(f"gather: {STATE_FLOATS} indexes per satellite ({n_sats}), 6 for the reference and"
                             f" {n_extra} for the extras are needed")
        if size < 0 or any(not 0 <= i < size for i in every):
            raise ValueError(f"gather: every index must lie in the {size} values")
        self.size, self._n, self._L = size, n, n_links
        self._take = np.array([i for ix in states for i in ix] + reference, dtype=np.intp)
        self._extras = np.array(extras, dtype=np.intp)
        pairs = pairs or ()             # (None: not measured yet; write_raw refuses)
        self._pi = np.array([p[0] for p in pairs], dtype=np.intp)
        self._pj = np.array([p[1] for p in pairs], dtype=np.intp)
        P = len(self._pi)
        a = STATE_FLOATS * n + 6             # the floats' array: states and reference, pairs, ...
        b = a + P                            # ... links (delay, weight), quaternions, extras
        c = b + 2 * n_links
        d = c + 4 * (n + 1)
        self._F = np.empty(d + n_extra)
        self._cut = a, b, c, d
        #: the sigma_BN of each satellite, then sigma_RN, in the floats' array
        self._sigmas = np.array([[STATE_FLOATS * k + m for m in range(3)] for k in range(n)]
                                + [[STATE_FLOATS * n + m for m in range(3)]], dtype=np.intp)
        nf, nb = len(self._F), 4 * n_links  # the texts: the floats', the flags', the stamp's two
        slots = list(range(b))
        for k in range(n_links):             # delay, weight, active, clamped, lost, held
            slots += [b + 2 * k, b + 2 * k + 1] + [nf + col * n_links + k for col in range(4)]
        for k in range(n + 1):               # the /tf: sec, nsec, the quaternion
            slots += [nf + nb, nf + nb + 1] + list(range(c + 4 * k, c + 4 * k + 4))
        slots += range(d, d + n_extra)
        self._slots = slots
        self._order = operator.itemgetter(*slots)
        self._numpy = n >= NUMPY_FROM
        self._pairs = list(pairs)
        self._unpack = struct.Struct(f"={size}d").unpack
        self._take_py = operator.itemgetter(*self._take.tolist())
        self._extras_py = operator.itemgetter(*extras) if len(extras) > 1 else (
            (lambda v, i=extras[0]: (v[i],)) if extras else (lambda v: ()))
        self._sig_at = [STATE_FLOATS * k for k in range(n)] + [STATE_FLOATS * n]

    def encoder(self, stepc, messages, channels):
        """This layout's stepc.Encoder (``stepc``: the compiled module), for the template's
        ``messages`` (template.pieces) and their ``channels``: the records of the step whose
        texts are texts()'."""
        return stepc.Encoder(self.size, self._take, self._pi, self._pj, self._sigmas[:, 0], self._L,
                             self._extras, self._cut, self._slots, messages, channels, _pair_one,
                             math.degrees(1.0))     # its factor (CPython: x * (180 / pi))

    def check(self, values: bytes, link_floats: bytes, link_flags: bytes):
        """ValueError unless the bytes are as long as gather declared."""
        L = self._L
        if len(values) != 8 * self.size:
            raise ValueError(f"values of {len(values)} bytes: not the {self.size} doubles gather declared")
        if len(link_floats) != 16 * L or len(link_flags) != 4 * L:
            raise ValueError(f"link bytes of {len(link_floats)} and {len(link_flags)}: not 16 and 4 per link"
                             f" ({L} links)")

    def texts(self, t: int, values: bytes, link_floats: bytes, link_flags: bytes) -> tuple:
        """The step's values as JSON texts, in the template's order."""
        self.check(values, link_floats, link_flags)
        out = (self._floats_numpy if self._numpy else self._floats)(values, link_floats)
        out += map(_BOOL.__getitem__, link_flags)
        sec, nsec = divmod(t, _NS)
        out += (b"%d" % sec, b"%d" % nsec)
        return self._order(out)

    def _floats(self, values, link_floats) -> list:
        """The step's floats' texts, in Python (a small swarm)."""
        v = self._unpack(values)
        F = list(self._take_py(v))
        sig = [F[k:k + 3] for k in self._sig_at]
        if self._pairs:
            n = self._n
            F += (pair_angles_deg_of(np.array(sig[:n]), self._pi, self._pj).tolist()
                  if len(self._pairs) >= NUMPY_PAIRS_FROM else pair_angles_deg(sig[:n], self._pairs))
        L = self._L
        if L:
            lf, lw = array("d", link_floats), [0.0] * (2 * L)
            lw[0::2] = lf[:L]
            lw[1::2] = lf[L:]
            F += lw
        for s in sig:
            F += mrp_to_quat_xyzw(*s)
        F += self._extras_py(v)
        return dumps(F)[1:-1].split(b",")

    def _floats_numpy(self, values, link_floats) -> list:
        """The step's floats' texts, with numpy (a large swarm)."""
        n, L = self._n, self._L
        F, (a, b, c, d) = self._F, self._cut
        v = np.frombuffer(values)
        np.take(v, self._take, out=F[:a])
        sig = F[self._sigmas]                # (n + 1, 3): the satellites', then the reference's
        if b > a:
            F[a:b] = pair_angles_deg_of(sig[:n], self._pi, self._pj)
        if L:
            lf = np.frombuffer(link_floats)
            F[b:c:2] = lf[:L]
            F[b + 1:c:2] = lf[L:]
        mrp_to_quat_xyzw_rows(sig, F[c:d].reshape(n + 1, 4))    # every /tf frame at once
        if len(self._extras):
            np.take(v, self._extras, out=F[d:])
        return dumps(F, option=OPT_SERIALIZE_NUMPY)[1:-1].split(b",")
