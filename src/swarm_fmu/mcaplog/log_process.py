"""The log's own process (what BackgroundRecorder forks): it imports the MCAP writer, makes the
McapRecorder when told to, hands it every message it is sent (a step, a raw step of a plant's
values, ``measures_pairs``, ``gather``), and finishes the log when told to or when the pipe
ends (the simulating process gone: ``<stem>.failed.mcap``, ORPHANED).

It reads ``marshal`` frames of plain values from its parent and answers in JSON lines; it never
returns into the caller's code and leaves by ``os._exit``. The parent's side: background.py.
"""
from __future__ import annotations

import json
import marshal
import os
import signal
import struct
from array import array

from .links import LinkColumns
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


def child(r: int, rw: int, keep, stepc=None, idle: bool = False):
    """The log's process: import the writer (and load the compiled encoder ``stepc``), make the
    recorder when told to (``open``), write every step it is sent, close when told or when the
    pipe ends; at idle priority if ``idle``. Leaves by os._exit: no atexit handler, no inherited
    buffer flushed."""
    try:
        if idle:
            _idle_priority()
        for s in _SIGNALS:             # the simulating process says when the log ends
            signal.signal(s, signal.SIG_IGN)
        for fd in _open_fds():         # another process's pipe held here would hide its EOF
            if fd > 2 and fd not in keep:
                try:
                    os.close(fd)
                except OSError:
                    pass
        from .writer import McapRecorder  # here, not in the simulating process
        if stepc is not None:
            from .gathered import load_stepc
            load_stepc(stepc)          # loaded once per process: open()'s recorder finds it here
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


def _idle_priority():
    """This process runs only when a core has nothing else to do: SCHED_IDLE, else (no such
    policy here) the lowest nice value."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        try:
            os.nice(19)
        except OSError:
            pass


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


def _serve(inp, rec, say):
    failed, refused = False, None
    while True:
        msg = _frame(inp)
        if msg is None:                # the simulating process is gone without closing
            try:
                rec.close("failed", ORPHANED)
            except McapWriteError:
                pass
            return
        kind = msg[0]
        if kind == "close":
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
        if failed:
            continue
        t = None
        try:
            if kind == "raw":          # the step gathered from the plant's values, the links as bytes
                _, t, values, f, b = msg
                rec.write_raw(t, values, f, b)
            elif kind == "step":
                _, t, (states, reference, extras), angles, links, columns = msg
                if columns:
                    links = LinkColumns(*map(_uncolumn, links))
                rec.write_step(t, states, reference, angles, links, extras)
            elif kind == "pairs":
                rec.measures_pairs(msg[1])
            elif kind == "gather":
                rec.gather(*msg[1:])
        except McapWriteError as e:
            failed = True
            say(notice=_error_fields(e))
        except Exception as e:         # noqa: BLE001 - a bad step: said, and the log ends failed at close
            at = f"the step at t_ns = {t}" if t is not None else f"its {kind!r} message"
            failed, refused = True, f"the log refused {at}: {e!r}"
            say(notice={"bug": refused})


def _open_fds():
    try:
        return [int(x) for x in os.listdir("/proc/self/fd")]
    except OSError:
        return range(3, 256)
