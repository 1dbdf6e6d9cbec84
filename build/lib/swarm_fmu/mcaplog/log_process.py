"""The log's own process (what BackgroundRecorder forks): it imports the MCAP writer, makes the
McapRecorder when told to, hands it every message it is sent (a step, a raw step of a plant's
values, ``measures_pairs``, ``gather``), and finishes the log when told to or when the pipe
ends (the simulating process gone: ``<stem>.failed.mcap``, ORPHANED).

It reads ``marshal`` frames of plain values from its parent and answers in JSON lines; it never
returns into the caller's code and leaves by ``os._exit``. The parent's side: background.py.
"""
from __future__ import annotations

import json
import os
import signal
import threading

from .frames import error_fields, read_frame, uncolumn
from .links import LinkColumns
from .recovery import McapWriteError

_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: what the child writes as the log's message when the simulating process ended without closing
ORPHANED = ("the simulating process ended without closing the log (killed or crashed); the log"
            " holds every step it had sent")


def child(r: int, rw: int, keep, stepc=None, idle: bool = False):
    """The log's process: import the writer (and load the compiled encoder ``stepc``), make the
    recorder when told to (``open``), write every step it is sent, close when told or when the
    pipe ends; the steps at idle priority if ``idle``. Leaves by os._exit: no atexit handler, no inherited
    buffer flushed."""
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
        if stepc is not None:
            from .gathered import load_stepc
            load_stepc(stepc)          # loaded once per process: open()'s recorder finds it here
        out = os.fdopen(rw, "w", buffering=1)
        inp = os.fdopen(r, "rb", buffering=1 << 16)

        def say(**what):
            out.write(json.dumps(what) + "\n")
        msg = read_frame(inp)
        if msg is None or msg[0] != "open":   # discarded before it opened a log
            os._exit(0)
        _, args, kwargs = msg
        try:
            rec = McapRecorder(*args, **kwargs)
        except McapWriteError as e:
            say(error=error_fields(e))
            os._exit(0)
        except (ValueError, TypeError) as e:
            say(value_error=str(e))
            os._exit(0)
        idle = idle and can_leave_idle()
        say(ready={"path": str(rec.path), "part": str(rec.part_path), "satellites": list(rec.satellites),
                   "links": [list(lk) for lk in rec.links], "pairs": list(rec.pair_names),
                   "stale_parts": [(str(a), None if b is None else str(b), n) for a, b, n in rec.stale_parts],
                   "idle": idle})
        if idle:                       # its imports and the log's open at normal priority, while the
            set_idle(0, True)          # simulating process makes its plant; the steps at idle
        _serve(inp, rec, say)
    except BaseException:              # noqa: BLE001 - the child must never return into the caller's code
        pass
    finally:
        os._exit(0)


def set_idle(pid: int, idle: bool) -> bool:
    """Process (or thread) ``pid`` (0: the caller) at SCHED_IDLE, which runs only when a core has
    nothing else to do, or back at SCHED_OTHER; False where that is not allowed here."""
    try:
        os.sched_setscheduler(pid, os.SCHED_IDLE if idle else os.SCHED_OTHER, os.sched_param(0))
        return True
    except (AttributeError, OSError):
        return False


def can_leave_idle() -> bool:
    """Whether this process could be given SCHED_OTHER back after SCHED_IDLE (CAP_SYS_NICE, or
    RLIMIT_NICE of 20 or more): tried on a thread of its own (the policy is per thread). A log
    process goes idle only then, because the simulating process must be able to give it its
    normal priority back when it falls behind: busy programs beside the run would starve an idle
    one, and the run waiting for it (6-15 times slower beside two busy loops, measured)."""
    ok = []

    def probe():
        if set_idle(0, True) and set_idle(0, False):
            ok.append(True)
    t = threading.Thread(target=probe)
    t.start()
    t.join()
    return bool(ok)


def _serve(inp, rec, say):
    failed, refused = False, None
    while True:
        msg = read_frame(inp)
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
                say(close_error=error_fields(e))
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
                    links = LinkColumns(*map(uncolumn, links))
                rec.write_step(t, states, reference, angles, links, extras)
            elif kind == "pairs":
                rec.measures_pairs(msg[1])
            elif kind == "gather":
                rec.gather(*msg[1:])
        except McapWriteError as e:
            failed = True
            say(notice=error_fields(e))
        except Exception as e:         # noqa: BLE001 - a bad step: said, and the log ends failed at close
            at = f"the step at t_ns = {t}" if t is not None else f"its {kind!r} message"
            failed, refused = True, f"the log refused {at}: {e!r}"
            say(notice={"bug": refused})


def _open_fds():
    try:
        return [int(x) for x in os.listdir("/proc/self/fd")]
    except OSError:
        return range(3, 256)
