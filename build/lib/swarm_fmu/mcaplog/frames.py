"""What crosses the pipe between a simulating process and its log's process (background.py,
log_process.py): frames, a 4-byte length and then ``marshal`` data of plain values or (the
length's RAW bit set) a raw step, the values and link columns made plain on the way in and
read back on the way out, writes that never cut a frame, and McapWriteError's fields as the
child's JSON answer carries them."""
from __future__ import annotations

import marshal
import os
import struct
from array import array
from pathlib import Path

from .links import STATE_FLOATS
from .recovery import McapWriteError

LEN = struct.Struct("<I")      #: a frame's length, before it
#: a length with this bit set: a raw step frame (BackgroundRecorder.write_raw), not marshal data
RAW = 1 << 31
#: a raw step frame's head: t_ns, then the byte lengths of the values, the link floats, the link flags
RAW_HEAD = struct.Struct("<qIII")
RAW_FRAME = struct.Struct("<I" + RAW_HEAD.format.lstrip("<"))   #: a raw frame's length and head


def error_fields(e: McapWriteError) -> dict:
    return {"errno": e.errno, "strerror": e.strerror, "path": str(e.path), "file": str(e.file),
            "doing": e.doing, "t_ns": e.t_ns, "kept": None if e.kept is None else str(e.kept),
            "finalized": e.finalized, "steps_kept": e.steps_kept, "t_kept_ns": e.t_kept_ns}


def error_from(d: dict) -> McapWriteError:
    e = McapWriteError(OSError(d["errno"], d["strerror"]), d["path"], d["file"], d["doing"], d["t_ns"])
    e.kept = None if d["kept"] is None else Path(d["kept"])
    e.finalized, e.steps_kept, e.t_kept_ns = d["finalized"], d["steps_kept"], d["t_kept_ns"]
    return e


def plain(values, kind) -> list:
    """A column as a list of plain ``kind`` values: a numpy array's tolist() (exact, and much
    faster than converting its items one by one), else kind() of each item."""
    return values.tolist() if type(values).__module__ == "numpy" else list(map(kind, values))


def column(values, kind):
    """A link column for the pipe: a list as the bytes of an array of doubles (``kind`` float)
    or of unsigned bytes (bool), made in C rather than value by value, with the values float()
    and bool() give; bytes as they are (already native doubles, or bytes of 0 or 1:
    Network.link_bytes); else plain (plain)."""
    if type(values) is bytes:
        return ("d", values) if kind is float else ("B", values)
    if type(values) is list:
        try:
            return ("d", array("d", values).tobytes()) if kind is float else ("B", array("B", values).tobytes())
        except (TypeError, ValueError, OverflowError):   # not a float, or a truth value not 0/1
            pass
    return plain(values, kind)


def plain_state(st) -> tuple:
    """A state as plain floats, in its form: 22 flat, or McapRecorder's nested 8 (vectors and
    theta_err_deg); a wrong shape stays wrong, for the child's McapRecorder to refuse."""
    if len(st) == STATE_FLOATS:
        return tuple(map(float, st))
    return tuple(float(v) if not hasattr(v, "__len__") else tuple(map(float, v)) for v in st)


def write_all(fd: int, data: bytes):
    """All of ``data`` into the pipe, even if a signal's exception (Ctrl-C) comes half-way: a
    frame is never cut (the child would read garbage); the exception is raised after it."""
    view, sent, pending = memoryview(data), 0, None
    while sent < len(view):
        try:
            sent += os.write(fd, view[sent:])
        except OSError:
            raise
        except BaseException as e:     # from a signal handler, before or after a whole write
            pending = pending or e
    if pending is not None:
        raise pending


def uncolumn(c):
    """column()'s value back: the list of floats or of bools."""
    if type(c) is not tuple:
        return c
    code, data = c
    return array("d", data).tolist() if code == "d" else list(map(bool, data))


def read_frame(inp):
    """The next message on the pipe, None at its end (a frame cut short included: the
    simulating process died writing it). A raw step frame comes as ("raw", t, values, link
    floats, link flags), its three strings as they were written."""
    head = inp.read(4)
    if len(head) < 4:
        return None
    n = LEN.unpack(head)[0]
    body = inp.read(n & ~RAW)
    if len(body) < n & ~RAW:
        return None
    if not n & RAW:
        return marshal.loads(body)
    t, nv, nf, nb = RAW_HEAD.unpack_from(body)
    a = RAW_HEAD.size              # (lengths that do not add up: a values or links refused)
    return "raw", t, body[a:a + nv], body[a + nv:a + nv + nf], body[a + nv + nf:]
