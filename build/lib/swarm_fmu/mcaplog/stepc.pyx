# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""A logged step's Message records in C: gathered.StepGather.texts, the template filled in and
the records' headers (chunk.OpenChunk._append), the same bytes with no Python object per value.

It is compiled once per machine, with the compiled core (swarm_fmu_fmus.compiled_pyx.LOG); where it
could not be, gathered.py and chunk.py do this work in Python, and they are its oracle: the tests
require the same bytes from both (tests/lib/mcaplog/test_mcap_stepc.py).

What it does per step, for ``Encoder.records(t, sequence, values, link_floats, link_flags, base)``
(McapRecorder.write_raw; ``text_encoder(...).text_records(t, sequence, text, base)`` does the last
part for write_step, whose values come as lists, from their orjson text):

* the step's floats into one float64 array, in the template's order of floats (gathered.py):
  the states and the reference taken from the values, /pairs with core.mrp.relative and
  principal_angle's operations in their order (a pair through relative()'s shadow set, where
  |den| < 1e-9, is computed by the Python function given), the links' delay and weight, the /tf
  quaternions with tf.mrp_to_quat_xyzw's operations, the extras;
* their text by one orjson.dumps of that array (as gathered.py: the shortest text that reads
  back as the same float; nan and inf as null);
* every message's record: mcap's Message header (opcode, length, channel, sequence, log and
  publish time, little-endian) and the message's template pieces with the values' texts between
  them (the links' flags as true/false, the /tf stamps' sec and nsec in decimal).

It returns the records (bytes), their offsets in the chunk (base + their place in the step, as
native uint64 bytes, chunk._Steps.offsets' form) and the length the step's template text would
have had (McapRecorder counts it towards the chunk's size).
"""
from libc.math cimport atan, fabs, sqrt
from libc.stdint cimport int64_t, uint64_t
from libc.string cimport memcpy
from cpython.bytes cimport PyBytes_AS_STRING, PyBytes_FromStringAndSize, PyBytes_GET_SIZE

import numpy as np
from orjson import OPT_SERIALIZE_NUMPY, dumps

cdef enum:
    HEADER = 31                  # a Message record's head: opcode 1, length 8, channel 2, sequence 4, times 16
    MAX_TEXT = 32                # the longest text of one value: a float's is at most 24 bytes, a stamp's 20


cdef inline void _le(char *p, uint64_t v, int n) noexcept:
    cdef int k
    for k in range(n):
        p[k] = <char>(v & 0xFF)
        v >>= 8


cdef inline int _decimal(char *p, uint64_t v) noexcept:
    """v in decimal at p; its length."""
    cdef char tmp[24]
    cdef int n = 0, k
    if v == 0:
        p[0] = b'0'
        return 1
    while v:
        tmp[n] = <char>(48 + v % 10)
        v //= 10
        n += 1
    for k in range(n):
        p[k] = tmp[n - 1 - k]
    return n


cdef class Encoder:
    """The records of a step (see the module's doc). Its arguments are StepGather's layout:
    ``size`` doubles in the values; ``take``: the indexes of the states' and the reference's
    floats; ``pi``, ``pj``: the pairs; ``sigmas``: the index in the floats of each satellite's
    sigma_BN, then sigma_RN; ``n_links``; ``extras``; ``cut``: where the pairs, the links, the
    quaternions and the extras start in the floats; ``slots``: per value of the template, its
    source (a float's index; then the flags, column by column; then sec and nsec);
    ``messages``: per message, its template pieces (one more than its values); ``channels``:
    per message, its channel; ``pair_one(i, j)``: the angle of a pair through the shadow set;
    ``degrees``: math.degrees' factor. ``texts`` (text_encoder): no layout, and the template's
    ``texts`` values come as one JSON text (text_records)."""

    cdef int size, n_take, n_pairs, n_sig, n_links, n_extra, a, b, c, d, nf, n_slots, n_msgs, n_shadow
    cdef object F, keep, lits, pair_one, buf_obj
    cdef double *Fv
    cdef const Py_ssize_t *take
    cdef const Py_ssize_t *pi
    cdef const Py_ssize_t *pj
    cdef const Py_ssize_t *sig
    cdef const Py_ssize_t *extras
    cdef const Py_ssize_t *slots
    cdef const Py_ssize_t *lit_off
    cdef const Py_ssize_t *msg_slots
    cdef const Py_ssize_t *chan
    cdef Py_ssize_t *pos
    cdef Py_ssize_t *length
    cdef double degrees
    cdef Py_ssize_t lit_total, cap
    cdef bint texts_only

    def __init__(self, int size, take, pi, pj, sigmas, int n_links, extras, cut, slots, messages,
                 channels, pair_one, double degrees, Py_ssize_t texts=-1):
        arrays = [np.ascontiguousarray(x, dtype=np.intp).reshape(-1) for x in (take, pi, pj, sigmas, extras)]
        a, b, c, d = cut
        n_sig = len(arrays[3])
        if (a != len(arrays[0]) or b != a + len(arrays[1]) or len(arrays[2]) != len(arrays[1])
                or c != b + 2 * n_links or d != c + 4 * n_sig or n_links < 0):
            raise ValueError("Encoder: the cut does not fit the layout")
        for arr, top in zip(arrays, (size, n_sig, n_sig, a - 2, size)):
            if len(arr) and (arr.min() < 0 or arr.max() >= top):
                raise ValueError("Encoder: an index out of range")
        self.size = size
        self.n_take, self.n_pairs = len(arrays[0]), len(arrays[1])
        self.n_sig, self.n_links, self.n_extra = n_sig, n_links, len(arrays[4])
        self.a, self.b, self.c, self.d = a, b, c, d
        self.nf = d + self.n_extra
        self.texts_only = texts >= 0         # text_encoder's: every slot a value's text, in order
        if self.texts_only:
            if self.nf or n_links:
                raise ValueError("Encoder: a texts' encoder has no layout")
            self.nf = texts
        slots = np.ascontiguousarray(slots, dtype=np.intp).reshape(-1)
        if len(slots) and (slots.min() < 0 or slots.max() >= self.nf + 4 * n_links + 2):
            raise ValueError("Encoder: a slot out of range")
        self.n_slots = len(slots)
        self.n_msgs = len(messages)
        if len(channels) != self.n_msgs:
            raise ValueError("Encoder: one channel per message is needed")
        pieces, counts = [], []
        for m in messages:
            pieces += m
            counts.append(len(m) - 1)
        if sum(counts) != self.n_slots:
            raise ValueError("Encoder: the messages' pieces do not fit the slots")
        self.lits = b"".join(pieces)
        self.lit_total = len(self.lits)
        # every table as the bytes of intp integers, held here: their addresses stay valid
        self.keep = [arr.tobytes() + b"\0" * 8 for arr in arrays] + [
            x.tobytes() + b"\0" * 8 for x in (slots, np.array([0] + [len(p) for p in pieces], dtype=np.intp).cumsum(),
                                               np.array(counts, dtype=np.intp), np.array(channels, dtype=np.intp))]
        cdef list keep = self.keep
        self.take = <const Py_ssize_t *>PyBytes_AS_STRING(keep[0])
        self.pi = <const Py_ssize_t *>PyBytes_AS_STRING(keep[1])
        self.pj = <const Py_ssize_t *>PyBytes_AS_STRING(keep[2])
        self.sig = <const Py_ssize_t *>PyBytes_AS_STRING(keep[3])
        self.extras = <const Py_ssize_t *>PyBytes_AS_STRING(keep[4])
        self.slots = <const Py_ssize_t *>PyBytes_AS_STRING(keep[5])
        self.lit_off = <const Py_ssize_t *>PyBytes_AS_STRING(keep[6])
        self.msg_slots = <const Py_ssize_t *>PyBytes_AS_STRING(keep[7])
        self.chan = <const Py_ssize_t *>PyBytes_AS_STRING(keep[8])
        self.F = np.zeros(self.nf)
        self.Fv = <double *><size_t>self.F.ctypes.data
        work = bytearray(16 * self.nf + 16)      # each float's text: its place and length
        keep.append(work)
        self.pos = <Py_ssize_t *><char *>work
        self.length = self.pos + self.nf
        self.cap = self.lit_total + HEADER * self.n_msgs + MAX_TEXT * self.n_slots
        self.buf_obj = bytearray(self.cap + 1)
        self.pair_one, self.degrees = pair_one, degrees

    cdef void _floats(self, const double *v, const double *lf) noexcept:
        cdef double *F = self.Fv
        cdef Py_ssize_t k, i, j
        cdef double r1, r2, r3, b1, b2, b3, nr, nb, den, cr, cb, x1, x2, x3, n, s1, s2, s3, n2, dd
        cdef Py_ssize_t L = self.n_links
        self.n_shadow = 0
        for k in range(self.n_take):
            F[k] = v[self.take[k]]
        for k in range(self.n_pairs):            # relative(s_BN = sigma_j, s_RN = sigma_i)
            i, j = self.sig[self.pi[k]], self.sig[self.pj[k]]
            r1, r2, r3 = F[i], F[i + 1], F[i + 2]
            b1, b2, b3 = F[j], F[j + 1], F[j + 2]
            nr = r1 * r1 + r2 * r2 + r3 * r3
            nb = b1 * b1 + b2 * b2 + b3 * b3
            den = 1.0 + nr * nb + 2.0 * (r1 * b1 + r2 * b2 + r3 * b3)
            if fabs(den) < 1e-9:
                F[self.a + k] = 0.0              # filled by pair_one (_shadowed)
                self.n_shadow += 1
                continue
            cr = 1.0 - nr
            cb = 1.0 - nb
            x1 = (cr * b1 - cb * r1 + 2.0 * (b2 * r3 - b3 * r2)) / den
            x2 = (cr * b2 - cb * r2 + 2.0 * (b3 * r1 - b1 * r3)) / den
            x3 = (cr * b3 - cb * r3 + 2.0 * (b1 * r2 - b2 * r1)) / den
            n = x1 * x1 + x2 * x2 + x3 * x3
            if n > 1.0:
                x1, x2, x3 = -x1 / n, -x2 / n, -x3 / n
            n = sqrt(x1 * x1 + x2 * x2 + x3 * x3)  # principal_angle
            if n > 1.0:
                n = 1.0 / n
            F[self.a + k] = (4.0 * atan(n)) * self.degrees
        for k in range(L):
            F[self.b + 2 * k] = lf[k]
            F[self.b + 2 * k + 1] = lf[L + k]
        for k in range(self.n_sig):              # tf.mrp_to_quat_xyzw
            i = self.sig[k]
            s1, s2, s3 = F[i], F[i + 1], F[i + 2]
            n2 = s1 * s1 + s2 * s2 + s3 * s3
            dd = 1.0 + n2
            j = self.c + 4 * k
            F[j] = 2.0 * s1 / dd
            F[j + 1] = 2.0 * s2 / dd
            F[j + 2] = 2.0 * s3 / dd
            F[j + 3] = (1.0 - n2) / dd
        for k in range(self.n_extra):
            F[self.d + k] = v[self.extras[k]]

    cdef int _shadowed(self) except -1:
        """The pairs _floats left to pair_one (|den| < 1e-9), in Python."""
        cdef double *F = self.Fv
        cdef Py_ssize_t k, i, j
        cdef double r1, r2, r3, b1, b2, b3, nr, nb
        for k in range(self.n_pairs):
            i, j = self.sig[self.pi[k]], self.sig[self.pj[k]]
            r1, r2, r3 = F[i], F[i + 1], F[i + 2]
            b1, b2, b3 = F[j], F[j + 1], F[j + 2]
            nr = r1 * r1 + r2 * r2 + r3 * r3
            nb = b1 * b1 + b2 * b2 + b3 * b3
            if fabs(1.0 + nr * nb + 2.0 * (r1 * b1 + r2 * b2 + r3 * b3)) < 1e-9:
                F[self.a + k] = self.pair_one([r1, r2, r3], [b1, b2, b3])
        return 0

    def records(self, uint64_t t, uint64_t sequence, bytes values, bytes link_floats, bytes link_flags,
                uint64_t base):
        """The step's records from the plant's values and the link bytes (gathered.StepGather's
        layout): (records, offsets, the template text's length)."""
        cdef Py_ssize_t L = self.n_links
        if self.texts_only:
            raise ValueError("Encoder: made for texts (text_records)")
        if PyBytes_GET_SIZE(values) != 8 * self.size:
            raise ValueError(f"values of {len(values)} bytes: not the {self.size} doubles gather declared")
        if PyBytes_GET_SIZE(link_floats) != 16 * L or PyBytes_GET_SIZE(link_flags) != 4 * L:
            raise ValueError(f"link bytes of {len(link_floats)} and {len(link_flags)}: not 16 and 4 per link"
                             f" ({L} links)")
        self._floats(<const double *>PyBytes_AS_STRING(values), <const double *>PyBytes_AS_STRING(link_floats))
        if self.n_shadow:
            self._shadowed()
        cdef bytes text = dumps(self.F, option=OPT_SERIALIZE_NUMPY)
        self._split(text)
        return self._fill(t, sequence, text, link_flags, base)

    def text_records(self, uint64_t t, uint64_t sequence, bytes text, uint64_t base):
        """The step's records from the JSON text of its template's values, in order
        (``orjson.dumps`` of McapRecorder.write_step's values; an Encoder of ``text_encoder``):
        (records, offsets, the template text's length)."""
        if not self.texts_only:
            raise ValueError("Encoder: made for a layout (records)")
        self._split(text)
        return self._fill(t, sequence, text, b"", base)

    cdef int _split(self, bytes text) except -1:
        """The values' texts: "[x,y,...]" split at the commas, nf of them, into pos and length."""
        cdef const char *tx = PyBytes_AS_STRING(text)
        cdef Py_ssize_t tn = PyBytes_GET_SIZE(text), at = 1, k = 0, start = 1
        cdef Py_ssize_t *pos = self.pos
        cdef Py_ssize_t *length = self.length
        if tn < 2 or tx[0] != b'[' or tx[tn - 1] != b']':
            raise ValueError("Encoder: the values' text is not a JSON array")
        if self.nf:
            while at < tn - 1:
                if tx[at] == b',':
                    if k >= self.nf - 1:
                        raise ValueError("Encoder: more values than the template holds")
                    pos[k], length[k] = start, at - start
                    k += 1
                    start = at + 1
                at += 1
            if k != self.nf - 1:
                raise ValueError("Encoder: fewer values than the template holds")
            pos[k], length[k] = start, tn - 1 - start
        return 0

    cdef object _fill(self, uint64_t t, uint64_t sequence, bytes text, bytes link_flags, uint64_t base):
        """Every message's record: its head, and its template pieces with the values' texts
        (_split's), the links' flags and the /tf stamps between them."""
        cdef Py_ssize_t L = self.n_links
        cdef const char *tx = PyBytes_AS_STRING(text)
        cdef Py_ssize_t *pos = self.pos
        cdef Py_ssize_t *length = self.length
        cdef char stamp[48]
        cdef uint64_t sec = t // 1000000000, nsec = t % 1000000000
        cdef int sec_n = _decimal(stamp, sec)
        cdef int nsec_n = _decimal(stamp + 24, nsec)
        cdef const unsigned char *flags = <const unsigned char *>PyBytes_AS_STRING(link_flags)
        cdef bytearray buf = self.buf_obj
        cdef char *out = buf
        cdef const char *lits = PyBytes_AS_STRING(self.lits)
        cdef bytes offsets = PyBytes_FromStringAndSize(NULL, 8 * self.n_msgs)
        cdef uint64_t *offs = <uint64_t *>PyBytes_AS_STRING(offsets)
        cdef Py_ssize_t used = 0, head, m, q, piece = 0, slot = 0, src, nlit, cap = self.cap
        cdef const char *txt
        cdef Py_ssize_t tl
        cdef Py_ssize_t nf = self.nf
        for m in range(self.n_msgs):
            head = used
            offs[m] = base + <uint64_t>used
            if used + HEADER > cap:
                raise ValueError("Encoder: the records outgrew their buffer")
            used += HEADER
            for q in range(self.msg_slots[m] + 1):
                nlit = self.lit_off[piece + 1] - self.lit_off[piece]
                if used + nlit > cap:
                    raise ValueError("Encoder: the records outgrew their buffer")
                memcpy(out + used, lits + self.lit_off[piece], nlit)
                used += nlit
                piece += 1
                if q == self.msg_slots[m]:
                    break
                src = self.slots[slot]
                slot += 1
                if src < nf:
                    txt = tx + pos[src]
                    tl = length[src]
                elif src < nf + 4 * L:
                    if flags[src - nf]:
                        txt = b"true"
                        tl = 4
                    else:
                        txt = b"false"
                        tl = 5
                elif src == nf + 4 * L:
                    txt = stamp
                    tl = sec_n
                else:
                    txt = stamp + 24
                    tl = nsec_n
                if used + tl > cap:
                    raise ValueError("Encoder: the records outgrew their buffer")
                memcpy(out + used, txt, tl)
                used += tl
            out[head] = 0x05
            _le(out + head + 1, <uint64_t>(used - head - 9), 8)     # the record's length after it
            _le(out + head + 9, <uint64_t>self.chan[m], 2)
            _le(out + head + 11, sequence, 4)
            _le(out + head + 15, t, 8)
            _le(out + head + 23, t, 8)
        data_len = used - HEADER * self.n_msgs + self.n_msgs - 1
        return PyBytes_FromStringAndSize(out, used), offsets, data_len


def text_encoder(messages, channels):
    """An Encoder of a template's records from the JSON text of its values (text_records):
    McapRecorder.write_step's path, where there is no layout to gather from."""
    n = sum(len(m) - 1 for m in messages)
    return Encoder(0, [], [], [], [], 0, [], (0, 0, 0, 0), list(range(n)), messages, channels, None, 0.0,
                   texts=n)
