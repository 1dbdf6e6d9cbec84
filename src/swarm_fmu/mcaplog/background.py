"""BackgroundRecorder: an McapRecorder in a process of its own, so that a run's log is encoded,
compressed and written on another core while the simulation goes on.

The simulating process forks a child when the recorder is opened (Linux; the caller checks
that no other thread runs: runner.procs_policy.background_log). The child makes the
McapRecorder and answers whether that worked, so a log that cannot be created fails here, at
once, as it would in process. Then every ``write_step`` is one marshalled frame down a pipe
(the child's McapRecorder does the rest, /pairs included: ``measures_pairs``), and ``close``
waits for the child to finish the file. A plant whose values are one array (the FMU engine's)
sends each step as one copy of it instead (``gather`` once, then ``write_raw`` with the links
as the network's table rows): the child's McapRecorder gathers the step there. The bytes are
the in-process recorder's: the same McapRecorder gets the same values, in the same order.

What crosses: frames from this process to its own child, as ``marshal`` data of plain types
only (str, int, float, bool, None, bytes, tuples, lists, dicts: the values are made plain here,
floats with float() as McapRecorder does; unmarshalling builds no other object and runs no
code) or, for ``write_raw``, a fixed head and four byte strings; and the child's answers back
as JSON lines (McapWriteError's fields). A write error in the child (disk full, ...) comes
back as the McapWriteError of the next ``write_step`` (the child finished the chunks before it;
up to a pipe's worth of steps later than in process) or of ``close``. If this process dies without closing (SIGKILL, a crash in an FMU), the child sees
the pipe end and finishes the log as ``<stem>.failed.mcap``, with every step it received.
"""
from __future__ import annotations

import json
import marshal
import operator
import os
import select
from array import array
from pathlib import Path

from .frames import LEN, RAW, RAW_FRAME, RAW_HEAD, column, error_from, plain, plain_state, write_all
from .links import LinkColumns, check_attachments, check_metadata
from .log_process import ORPHANED, child as _child, set_idle
from .recovery import McapWriteError

__all__ = ["BackgroundRecorder", "ORPHANED"]

PIPE_BYTES = 1 << 20            #: the step pipe's capacity asked for (Linux F_SETPIPE_SZ)
BATCH_BYTES = 1 << 16           #: frames gathered before one write into the pipe


class BackgroundRecorder:
    """McapRecorder's interface (write_step, close, the names), the work in a child process.

    ``BackgroundRecorder(path, satellites, links, **kw)``: McapRecorder's arguments. Or in two
    steps, ``BackgroundRecorder.start()`` (the process forked now, e.g. before the FMUs are
    loaded, while it imports the writer) and then ``.open(path, satellites, links, **kw)``;
    ``.discard()`` ends a started one that is not opened. Raises what McapRecorder raises when
    the log cannot be created (McapWriteError, ValueError for bad names), or a plain OSError if
    no process can be made (the caller then records in process: runner.assemble.open_recorder).

    Unlike McapRecorder, write_step does not check its arguments here: a step McapRecorder would
    refuse (ValueError) is refused in the child, comes back as the McapWriteError (errno 0) of a
    later write_step or of close, and the log ends ``failed``, saying so."""

    def __init__(self, path, satellites, links=(), **kwargs):
        self._start(kwargs.get("stepc"))
        self.open(path, satellites, links, **kwargs)

    @classmethod
    def start(cls, stepc=None, idle: bool = False) -> "BackgroundRecorder":
        """The process, forked now; ``stepc``: the compiled encoder open() will name, loaded
        there while it waits (its first load, ~1 ms, is then not in open()'s answer); ``idle``:
        after the open, it writes the steps at idle priority (SCHED_IDLE) where it may leave it
        again (log_process.can_leave_idle), and _pace gives it its normal priority back when it
        falls behind."""
        self = cls.__new__(cls)
        self._start(stepc, idle)
        return self

    def _start(self, stepc=None, idle: bool = False):
        _reap()                        # earlier log processes that have exited since
        r, w = os.pipe()
        rr, rw = os.pipe()
        self._pipe_size = 1 << 16
        try:
            import fcntl
            fcntl.fcntl(w, fcntl.F_SETPIPE_SZ, PIPE_BYTES)
            self._pipe_size = fcntl.fcntl(w, fcntl.F_GETPIPE_SZ)
        except (ImportError, AttributeError, OSError):   # the default 64 KiB is fine too
            pass
        try:
            pid = os.fork()
        except OSError:                # EAGAIN, ENOMEM: nothing made, nothing left open
            for fd in (r, w, rr, rw):
                os.close(fd)
            raise
        if pid == 0:                   # the child: never returns
            _child(r, rw, keep={r, rw}, stepc=None if stepc is None else str(stepc), idle=idle)
        os.close(r)
        os.close(rw)
        self._pid, self._w, self._r = pid, w, os.fdopen(rr, "rb")
        self._poll = select.poll()
        self._poll.register(rr, select.POLLIN)
        self._closed, self._final, self._error, self._opened, self._ready = False, None, None, False, False
        self._told = None              # finish(): True once the close is sent, or its McapWriteError
        self._idle = False             # the child at idle priority now (open() says if it went idle)
        self._may_idle = False         # its priority is the master's to toggle (_pace)
        self._buf = bytearray()
        self._steps, self._last_t = 0, None

    def open(self, path, satellites, links=(), **kwargs):
        """Make the log (McapRecorder's arguments) in the started process; waits for it."""
        if self._opened or self._closed:
            raise RuntimeError("the log's process has opened its log already")
        self._opened = True
        kwargs = dict(kwargs)
        kwargs["metadata"] = check_metadata(kwargs.get("metadata"))      # McapRecorder's own checks
        kwargs["attachments"] = check_attachments(kwargs.get("attachments", ()))
        kwargs["components"] = [(str(t), [(str(b), int(n)) for b, n in fields])
                                for t, fields in kwargs.get("components", ())]
        if kwargs.get("pairs") is not None:
            kwargs["pairs"] = [str(p) for p in kwargs["pairs"]]
        args = (str(path), [str(x) for x in satellites], [tuple(map(str, lk)) for lk in links])
        try:
            self._send(("open", args, kwargs))
            got = self._answer()
        except OSError:
            got = {}
        if "ready" not in got:
            self._closed = True
            self._end()
            if "value_error" in got:
                raise ValueError(got["value_error"])
            if "error" in got:
                raise error_from(got["error"])
            raise OSError(0, f"the log's process could not open the log: {got or 'it ended'}")
        r = got["ready"]
        self._ready = True
        self._idle = self._may_idle = bool(r.get("idle"))
        self._path, self._part = Path(r["path"]), Path(r["part"])
        self._satellites, self._pair_names = tuple(r["satellites"]), tuple(r["pairs"])
        self._links = tuple(tuple(lk) for lk in r["links"])
        self.stale_parts = [(Path(a), None if b is None else Path(b), n) for a, b, n in r["stale_parts"]]
        return self

    def discard(self):
        """End a started process that opened no log (it creates nothing)."""
        if not self._opened and not self._closed:
            self._closed = True
            self._end()

    # -- McapRecorder's interface ------------------------------------------------------------

    path = property(lambda self: self._path)
    part_path = property(lambda self: self._part)
    satellites = property(lambda self: self._satellites)
    links = property(lambda self: self._links)
    pair_names = property(lambda self: self._pair_names)
    closed = property(lambda self: self._closed)
    steps = property(lambda self: self._steps, doc="Steps sent so far.")

    def measures_pairs(self, pairs):
        """From now on write_step may pass ``pairs=None``: the child computes theta_ij from the
        states' sigma_BN (pair_angles_deg over ``pairs``: (i, j) indexes, None for every pair)."""
        self._send(("pairs", None if pairs is None else [tuple(map(int, p)) for p in pairs]))

    def write_step(self, t_ns, states, reference, pairs, links, extras=()):
        """McapRecorder.write_step, sent to the child; raises the child's McapWriteError (an
        earlier step's) once it is known."""
        self._live()
        # plain values only (marshal): float() and bool() as McapRecorder._values applies them
        self._write("step", t_ns, ([plain_state(st) for st in states], [plain(v, float) for v in reference],
                                   plain(extras, float)), pairs, links)

    def gather(self, size: int, states, reference, extras=()):
        """McapRecorder.gather, in the child: where write_raw's values are (``size`` doubles;
        per satellite the indexes of its flat state's 22 floats, in write_step's flat order; the
        6 of sigma_RN and omega_RN_R; the extras'). One copy of the values crosses per step
        instead of a step's floats made plain one by one here."""
        self._send(("gather", int(size), [tuple(map(operator.index, ix)) for ix in states],
                    tuple(map(operator.index, reference)), tuple(map(operator.index, extras))))

    def write_raw(self, t_ns, values: bytes, link_floats: bytes, link_flags: bytes):
        """McapRecorder.write_raw, in the child (the values where gather() said; the links as
        Network.link_bytes gives them: delay_s then weight as 2L native doubles; active,
        clamped, lost, held as 4L bytes of 0 or 1; the pairs measured): the four strings framed
        as they are, no marshal data built (the McapSink's form, a few us a step)."""
        if type(values) is not bytes or type(link_floats) is not bytes or type(link_flags) is not bytes:
            raise TypeError("write_raw: values and links must be bytes")
        self._live()
        t = operator.index(t_ns)
        n = RAW_HEAD.size + len(values) + len(link_floats) + len(link_flags)
        buf = self._buf
        buf += RAW_FRAME.pack(RAW | n, t, len(values), len(link_floats), len(link_flags))
        buf += values
        buf += link_floats
        buf += link_flags
        if len(buf) >= BATCH_BYTES:
            self._flush()
        self._sent(t)

    def _live(self):
        if self._closed:
            raise RuntimeError("McapRecorder is closed")
        if self._error is not None:
            raise self._error

    def _write(self, kind, t_ns, body, pairs, links):
        """A step's message: the links and pairs made plain here, the body as it is."""
        columns = type(links) is LinkColumns       # sent as a tuple of columns (column)
        if columns:
            links = tuple(map(column, links, (float, float, bool, bool, bool, bool)))
        else:
            links = [(float(lk[0]), float(lk[1]), *map(bool, lk[2:])) for lk in links]
        self._send((kind, operator.index(t_ns), body, None if pairs is None else plain(pairs, float),
                    links, columns), flush=False)
        self._sent(t_ns)

    def _sent(self, t_ns):
        """A step is queued (and flushed with its batch, if that is full)."""
        if not self._buf and self._poll.poll(0):   # just flushed: has the child said something?
            self._notice()
        self._steps += 1
        self._last_t = t_ns

    def finish(self, status: str = "ok", message: str | None = None) -> None:
        """close()'s first half: the child told to finish the file (McapRecorder.close with
        these arguments), not waited for; close() then waits for it and answers as it would
        have (execute closes the plant in between). Nothing for a log not opened, or once told."""
        if not self._opened or self._closed or self._told is not None:
            return
        self._normal()                 # the run is over: the log gets every core it can
        try:
            self._send(("close", status, message))
            self._told = True
        except McapWriteError as e:    # the child is gone: close() says so
            self._told = e

    def close(self, status: str = "ok", message: str | None = None) -> Path:
        """McapRecorder.close, done by the child; waits for it (after finish(), with finish's
        status and message). (Started, never opened: ends the process, returns None.)"""
        if not self._opened:
            self.discard()
            return None
        if self._closed:
            if self._error is not None and self._final is None:
                raise self._error
            return self._final
        self._closed = True
        self._normal()
        try:
            if self._told is None:
                self._send(("close", status, message))
            elif self._told is not True:
                raise self._told
            got = self._answer()
        except McapWriteError:
            got = {}
        while "notice" in got:         # an error notice the loop had not read yet
            got = self._answer()
        self._end(wait=False)          # the file is final (or the child gone): reap() waits for it
        if "closed" in got:
            self._final = Path(got["closed"])
            return self._final
        if "close_error" in got:
            self._error = error_from(got["close_error"])
            self._final = self._error.kept
            raise self._error
        if "value_error" in got:
            raise ValueError(got["value_error"])
        self._error = self._lost("finishing")
        raise self._error

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        from .writer import McapRecorder
        return McapRecorder.__exit__(self, exc_type, exc, tb)

    # -- the pipe ----------------------------------------------------------------------------

    def _send(self, msg, flush=True):
        frame = marshal.dumps(msg)
        if len(frame) >= RAW:          # (a length that big would read as a raw frame's)
            raise ValueError(f"a message of {len(frame)} bytes for the log's process: too large")
        self._buf += LEN.pack(len(frame))
        self._buf += frame
        if flush or len(self._buf) >= BATCH_BYTES:
            self._flush()

    def _flush(self):
        """The frames gathered so far down the pipe at once: one wake-up of the child per
        BATCH_BYTES, not per step (measured: a write that wakes the other core costs ~25 us here)."""
        data, self._buf = bytes(self._buf), bytearray()
        if self._may_idle:
            self._pace(len(data))
        try:
            write_all(self._w, data)
        except OSError as e:           # the child is gone (EPIPE)
            if not self._ready:        # before its log exists: a plain OSError (open() says so)
                raise OSError(e.errno, f"the log's process ended before opening the log: {e.strerror}") from None
            self._error = self._lost("writing", e)
            raise self._error from None

    def _queued(self) -> int:
        """Bytes in the pipe that the child has not read yet."""
        import fcntl
        import termios
        n = array("i", [0])
        try:
            fcntl.ioctl(self._w, termios.FIONREAD, n, True)
        except OSError:
            return 0
        return n[0]

    def _pace(self, n: int):
        """An idle child that has fallen behind (``n`` more bytes would not fit in the pipe: the
        write would wait for it) back at normal priority; idle again once it has caught up (a
        quarter of the pipe left to read). Busy programs beside the run would otherwise leave
        an idle child almost no time, and the run waiting for it (6-15 times slower beside two
        busy loops, measured)."""
        queued = self._queued()
        if self._idle and queued + n > self._pipe_size:
            self._idle = not set_idle(self._pid, False)
        elif not self._idle and queued < self._pipe_size // 4:
            self._idle = set_idle(self._pid, True)

    def _normal(self):
        """The child at normal priority for good (the run is over)."""
        if self._idle:
            set_idle(self._pid, False)
        self._idle = self._may_idle = False

    def _answer(self) -> dict:
        line = self._r.readline()
        return json.loads(line) if line else {}

    def _notice(self):
        got = self._answer()
        if "notice" in got:
            self._error = error_from(got["notice"]) if "errno" in got["notice"] else \
                McapWriteError(OSError(0, got["notice"]["bug"]), self._path, self._part, "writing", self._last_t)
            raise self._error
        if not got:                    # EOF: the child died
            self._error = self._lost("writing")
            raise self._error

    def _lost(self, doing, cause=None) -> McapWriteError:
        """The child died (killed, out of memory): the .part is what is left, unfinished."""
        e = McapWriteError(cause or OSError(0, "the log's process ended unexpectedly"), self._path,
                           self._part, doing, self._last_t)
        e.kept = self._part if self._part.exists() else None
        return e

    def reap(self):
        """Wait until the log's process has exited. close() answers once the file is final and
        leaves the child's exit to this (or to the next start()): a forked child takes ~5 ms
        here to unmap its copy of the simulating process, which can overlap what the caller
        does next (execute: closing the plant)."""
        _reap(self._pid, block=True)

    def _end(self, wait=True):
        for f in (lambda: os.close(self._w), self._r.close):
            try:
                f()
            except OSError:
                pass
        _EXITING.add(self._pid)
        if wait:
            self.reap()


#: log processes told to end and not yet waited for (BackgroundRecorder.reap; start() reaps
#: those that have exited, so none stays a zombie for long)
_EXITING: set = set()


def _reap(pid=None, block=False):
    """waitpid for ``pid`` (or every process in _EXITING, without blocking); a pid that is
    not our child (reaped already, or this is a forked copy) is forgotten."""
    for p in ([pid] if pid is not None else list(_EXITING)):
        if p not in _EXITING:
            continue
        try:
            done, _ = os.waitpid(p, 0 if block else os.WNOHANG)
        except ChildProcessError:
            done = p
        if done:
            _EXITING.discard(p)

