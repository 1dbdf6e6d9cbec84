"""The log's own process (what BackgroundRecorder forks): it imports the MCAP writer, makes the
McapRecorder when told to, writes every step it is sent (gathering a plant's values where
``gather`` said, computing /pairs where ``measures_pairs`` asked), and finishes the log when
told to or when the pipe ends (the simulating process gone: ``<stem>.failed.mcap``, ORPHANED).

It reads ``marshal`` frames of plain values from its parent and answers in JSON lines; it never
returns into the caller's code and leaves by ``os._exit``. The parent's side: background.py.
"""
from __future__ import annotations

import json
import marshal
import operator
import os
import signal
import struct
from array import array

from ..analysis import pair_angles_deg
from .links import STATE_FLOATS, LinkColumns
from .recovery import McapWriteError

_LEN = struct.Struct("<I")      #: a frame's length, before it
#: a length with this bit set: a raw step frame (BackgroundRecorder.write_raw), not marshal data
RAW = 1 << 31
#: a raw step frame's head: t_ns, then the byte lengths of the values, the link floats, the link flags
RAW_HEAD = struct.Struct("<qIII")
_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: what the child writes as the log's message when the simulating process ended without closing
ORPHANED = ("the simulating process ended without closing the log (killed or crashed); the log"
            " holds every step it had sent")


def _error_fields(e: McapWriteError) -> dict:
    return {"errno": e.errno, "strerror": e.strerror, "path": str(e.path), "file": str(e.file),
            "doing": e.doing, "t_ns": e.t_ns, "kept": None if e.kept is None else str(e.kept),
            "finalized": e.finalized, "steps_kept": e.steps_kept, "t_kept_ns": e.t_kept_ns}


def _uncolumn(c):
    """background._column's value back: the list of floats or of bools."""
    if type(c) is not tuple:
        return c
    code, data = c
    return array("d", data).tolist() if code == "d" else list(map(bool, data))


def child(r: int, rw: int, keep):
    """The log's process: import the writer, make the recorder when told to (``open``), write
    every step it is sent, close when told or when the pipe ends. Leaves by os._exit: no atexit
    handler, no inherited buffer flushed."""
    try:
        for s in _SIGNALS:             # the simulating process says when the log ends
            signal.signal(s, signal.SIG_IGN)
        for fd in _open_fds():         # another process's pipe held here would hide its EOF
            if fd > 2 and fd not in keep:
                try:
                    os.close(fd)
                except OSError:
                    pass
        from .writer import McapRecorder  # here, not in the simulating process
        out = os.fdopen(rw, "w", buffering=1)
        inp = os.fdopen(r, "rb", buffering=1 << 16)

        def say(**what):
            out.write(json.dumps(what) + "\n")
        msg = _frame(inp)
        if msg is None or msg[0] != "open":   # discarded before it opened a log
            os._exit(0)
        _, args, kwargs = msg
        try:
            rec = McapRecorder(*args, **kwargs)
        except McapWriteError as e:
            say(error=_error_fields(e))
            os._exit(0)
        except (ValueError, TypeError) as e:
            say(value_error=str(e))
            os._exit(0)
        say(ready={"path": str(rec.path), "part": str(rec.part_path), "satellites": list(rec.satellites),
                   "links": [list(lk) for lk in rec.links], "pairs": list(rec.pair_names),
                   "stale_parts": [(str(a), None if b is None else str(b), n) for a, b, n in rec.stale_parts]})
        _serve(inp, rec, say)
    except BaseException:              # noqa: BLE001 - the child must never return into the caller's code
        pass
    finally:
        os._exit(0)


def _frame(inp):
    """The next message on the pipe, None at its end (a frame cut short included: the
    simulating process died writing it). A raw step frame comes as ("raw", t, values, link
    floats, link flags), its three strings as they were written."""
    head = inp.read(4)
    if len(head) < 4:
        return None
    n = _LEN.unpack(head)[0]
    body = inp.read(n & ~RAW)
    if len(body) < n & ~RAW:
        return None
    if not n & RAW:
        return marshal.loads(body)
    t, nv, nf, nb = RAW_HEAD.unpack_from(body)
    a = RAW_HEAD.size              # (lengths that do not add up: a values or links refused)
    return "raw", t, body[a:a + nv], body[a + nv:a + nv + nf], body[a + nv + nf:]


def _link_columns(f: bytes, b: bytes) -> LinkColumns:
    """A raw frame's links (Network.link_bytes: delay_s then weight, native doubles; active,
    clamped, lost, held, bytes of 0 or 1) as the six columns of floats and bools."""
    n = len(b) // 4
    if len(f) != 16 * n or len(b) != 4 * n:
        raise ValueError(f"link bytes of {len(f)} and {len(b)}: not 16 and 4 per link")
    cols = [("d", f[:8 * n]), ("d", f[8 * n:])] + [("B", b[k * n:(k + 1) * n]) for k in range(4)]
    return LinkColumns(*map(_uncolumn, cols))


def _serve(inp, rec, say):
    pairs, failed, refused, unpack, gets, gather_rest = None, False, None, None, None, None
    while True:
        msg = _frame(inp)
        if msg is None:                # the simulating process is gone without closing
            try:
                rec.close("failed", ORPHANED)
            except McapWriteError:
                pass
            return
        kind = msg[0]
        if kind == "step" or kind == "values" or kind == "raw":
            if failed:
                continue
            if kind == "raw":          # values, and the links as the network's bytes
                (_, t, body, f, b), angles, links = msg, None, None
            else:
                _, t, body, angles, links, columns = msg
                if columns:
                    links = LinkColumns(*map(_uncolumn, links))
            try:
                if links is None:
                    links = _link_columns(f, b)
                if kind == "step":
                    states, reference, extras = body
                elif unpack is None:
                    raise ValueError("write_values before gather")
                else:                  # write_values: the step gathered from the values
                    v = unpack(body)
                    states, (reference, extras) = [g(v) for g in gets], gather_rest(v)
                if angles is None:
                    angles = pair_angles_deg([st[0:3] if len(st) == STATE_FLOATS else st[0] for st in states],
                                             pairs)
                rec.write_step(t, states, reference, angles, links, extras)
            except McapWriteError as e:
                failed = True
                say(notice=_error_fields(e))
            except Exception as e:     # noqa: BLE001 - a bad step: said, and the log ends failed at close
                failed, refused = True, f"write_step refused the step at t_ns = {t}: {e!r}"
                say(notice={"bug": refused})
        elif kind == "pairs":
            pairs = msg[1]
        elif kind == "gather":
            unpack, gets, gather_rest = _gatherers(*msg[1:])
        elif kind == "close":
            _, status, message = msg
            if refused is not None:    # a step is missing: the log is not "ok", whatever the run says
                status, message = "failed", f"{message}; {refused}" if message else refused
            try:
                say(closed=str(rec.close(status, message=message)))
            except McapWriteError as e:
                say(close_error=_error_fields(e))
            except ValueError as e:
                say(value_error=str(e))
            return


def _gatherers(size, states, reference, extras):
    """(unpack the values, per satellite its state's getter, the (reference, extras) getter)."""
    ref = (reference[0:3], reference[3:6])
    return (struct.Struct(f"{size}d").unpack, [operator.itemgetter(*ix) for ix in states],
            lambda v: ([[v[i] for i in ix] for ix in ref], [v[i] for i in extras]))


def _open_fds():
    try:
        return [int(x) for x in os.listdir("/proc/self/fd")]
    except OSError:
        return range(3, 256)
