"""Read swarm-fmu MCAP logs into pandas (format: docs/mcap-format.md).

Every read validates the CRCs that the file carries: chunks, attachments, the summary and (when
messages are read) the whole data section. A finished file is read through its summary and
chunk index (mcap's SeekingReader for the summary, a direct struct loop over each chunk's
records); a file without a summary (a run that crashed: its ``.part`` file) is read by a
linear scan of every complete record (mcap's StreamReader), dropping a truncated tail with a
warning.
"""
import io
import json
import struct
import warnings
import zlib

import numpy as np
import pandas as pd
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Chunk, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk

_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc
_DATA_END_LEN = 1 + 8 + 4  # opcode, length, data_section_crc


class McapFormatError(ValueError):
    """The file is not a readable MCAP (bad magic, CRC mismatch, broken summary)."""


# -- low level --------------------------------------------------------------------------------

def _footer(fh):
    """summary_start of a complete file (0: it has no summary), None without a valid footer.

    Also checks the summary CRC stored in the footer.
    """
    size = fh.seek(0, io.SEEK_END)
    if size < 2 * len(_MAGIC) + _FOOTER_LEN:
        return None
    at = size - len(_MAGIC) - _FOOTER_LEN
    fh.seek(at)
    tail = fh.read(_FOOTER_LEN + len(_MAGIC))
    if tail[-8:] != _MAGIC:
        return None
    opcode, length, start, _offsets, crc = struct.unpack_from("<BQQQI", tail)
    if opcode != Opcode.FOOTER or length != 20 or start > at:
        return None
    if start and crc:
        fh.seek(start)
        actual = zlib.crc32(fh.read(at - start) + tail[:_FOOTER_LEN - 4])
        if actual != crc:
            raise McapFormatError(f"summary CRC mismatch: stored {crc:#010x}, computed {actual:#010x}")
    return start


def _check_data_crc(fh, summary_start: int):
    """Validate the DataEnd CRC (the whole data section) when the writer stored one."""
    at = summary_start - _DATA_END_LEN
    if at < len(_MAGIC):
        return
    fh.seek(at)
    opcode, length, stored = struct.unpack("<BQI", fh.read(_DATA_END_LEN))
    if opcode != Opcode.DATA_END or length != 4 or stored == 0:
        return
    fh.seek(0)
    crc, left = 0, at
    while left:
        block = fh.read(min(left, 1 << 22))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        left -= len(block)
    if crc != stored:
        raise McapFormatError(f"data section CRC mismatch: stored {stored:#010x}, computed {crc:#010x}")


def _check_attachment_crc(record: bytes):
    """record: one whole Attachment record (opcode, length, body with trailing crc)."""
    (stored,) = struct.unpack_from("<I", record, len(record) - 4)
    if stored and zlib.crc32(record[9:-4]) != stored:
        raise McapFormatError("attachment CRC mismatch")


class _Log:
    """Everything read from one file: messages per topic, metadata, attachments."""

    def __init__(self):
        self.topics: dict[int, str] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: dict[str, bytes] = {}


def _load(path, messages: bool = True) -> _Log:
    with open(path, "rb") as fh:
        if fh.read(8) != _MAGIC:
            raise McapFormatError(f"{path}: not an MCAP file (bad magic)")
        start = _footer(fh)
        if start:
            if messages:
                _check_data_crc(fh, start)
            log = _load_indexed(fh, messages)
            if log is not None:
                return log
        fh.seek(0)
        return _load_linear(fh.read(), path, messages, complete=start is not None)


def _load_indexed(fh, messages: bool) -> _Log | None:
    log = _Log()
    fh.seek(0)
    reader = SeekingReader(fh, validate_crcs=True)
    summary = reader.get_summary()
    stats = summary.statistics
    if messages and not summary.chunk_indexes and (stats is None or stats.message_count):
        return None  # messages outside chunks (an unchunked file): only a linear scan finds them
    for cid, ch in summary.channels.items():
        log.topics[cid] = ch.topic
        log.messages.setdefault(ch.topic, [])  # every channel gets a (maybe empty) table
    if messages:
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            fh.seek(ci.chunk_start_offset)
            if fh.read(1) != bytes([Opcode.CHUNK]):
                raise McapFormatError(f"chunk index points at no chunk (offset {ci.chunk_start_offset})")
            fh.seek(8, io.SEEK_CUR)
            for cid, log_time, data in _chunk_messages(Chunk.read(ReadDataStream(fh)), log):
                log.messages[log.topics[cid]].append((log_time, data))
    for md in reader.iter_metadata():
        log.metadata[md.name] = dict(md.metadata)
    for idx in summary.attachment_indexes:
        fh.seek(idx.offset)
        record = fh.read(idx.length)
        if record[:1] != bytes([Opcode.ATTACHMENT]):
            raise McapFormatError(f"attachment index of {idx.name!r} points at no attachment")
        _check_attachment_crc(record)
        att = Attachment.read(ReadDataStream(io.BytesIO(record[9:])))
        log.attachments[att.name] = att.data
    return log


def _chunk_messages(chunk: Chunk, log: _Log):
    """(channel_id, log_time, data) of every message in a chunk, after checking its CRC.

    A plain struct loop over the decompressed records: several times faster than
    mcap.stream_reader.breakup_chunk, which remains the path for compressions other than zstd.
    """
    if chunk.compression == "zstd":
        data = zstandard.decompress(chunk.data, chunk.uncompressed_size)
    elif chunk.compression == "":
        data = chunk.data
    else:
        for rec in breakup_chunk(chunk, validate_crc=True):
            if isinstance(rec, Channel):
                log.topics.setdefault(rec.id, rec.topic)
                log.messages.setdefault(rec.topic, [])
            elif isinstance(rec, Message):
                yield rec.channel_id, rec.log_time, rec.data
        return
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise McapFormatError(f"chunk CRC mismatch (chunk of messages {chunk.message_start_time}"
                              f"..{chunk.message_end_time} ns)")
    unpack, pos, end = struct.unpack_from, 0, len(data)
    message, channel = Opcode.MESSAGE, Opcode.CHANNEL
    while pos < end:
        opcode, length = unpack("<BQ", data, pos)
        body = pos + 9
        pos = body + length
        if opcode == message:
            cid, _seq, log_time = unpack("<HIQ", data, body)
            yield cid, log_time, data[body + 22:pos]
        elif opcode == channel:
            rec = Channel.read(ReadDataStream(io.BytesIO(data[body:pos])))
            log.topics.setdefault(rec.id, rec.topic)
            log.messages.setdefault(rec.topic, [])


def _load_linear(buf: bytes, path, messages: bool, complete: bool) -> _Log:
    # Walk the record headers first to find the prefix made of complete records.
    pos, end = len(_MAGIC), len(buf)
    while pos + 9 <= end:
        opcode, length = struct.unpack_from("<BQ", buf, pos)
        nxt = pos + 9 + length
        if nxt > end:
            break
        if opcode == Opcode.ATTACHMENT:
            _check_attachment_crc(buf[pos:nxt])
        pos = nxt
        if opcode == Opcode.FOOTER:
            pos += len(_MAGIC)
            break
    if not complete:
        warnings.warn(f"{path}: no summary (unfinished run?): linear scan, read {pos} of {end} bytes",
                      stacklevel=3)
    log = _Log()
    try:
        for rec in StreamReader(io.BytesIO(buf[:pos]), validate_crcs=True).records:
            if isinstance(rec, Channel):
                log.topics[rec.id] = rec.topic
                log.messages.setdefault(rec.topic, [])
            elif isinstance(rec, Message):
                if messages:
                    log.messages[log.topics[rec.channel_id]].append((rec.log_time, rec.data))
            elif isinstance(rec, Metadata):
                log.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Attachment):
                log.attachments[rec.name] = rec.data
    except EndOfFile:  # the clean end of a prefix without footer
        if complete:
            raise
    return log


# -- tables -----------------------------------------------------------------------------------

def _flatten(obj: dict, prefix: str, out: dict):
    for key, value in obj.items():
        name = prefix + key
        if isinstance(value, list):
            for i, x in enumerate(value, 1):
                out[f"{name}[{i}]"] = x
        elif isinstance(value, dict):
            _flatten(value, name + ".", out)
        else:
            out[name] = value


def _row(topic: str, msg: dict) -> dict:
    out = {}
    if topic == "/pairs":
        out.update(msg["theta_ij_deg"])
    elif topic == "/tf":
        msg = {k: v for k, v in msg.items() if k != "timestamp"}  # the index already is the time
        _flatten(msg, "", out)
    else:
        _flatten(msg, "", out)
    return out


def _column(values: list):
    """bool column -> bool array; numbers (null -> nan) -> float64; anything else as is."""
    first = values[0] if values else None
    if type(first) is bool and all(type(v) is bool for v in values):
        return np.array(values, dtype=bool)
    if first is None or type(first) in (float, int):
        try:
            return np.array(values, dtype=float)
        except (TypeError, ValueError):
            pass
    return values


def _plan(topic: str, first: dict) -> list[tuple[str, tuple]]:
    """(column name, key path) for every leaf of the first message of a topic."""
    if topic == "/pairs":
        return [(name, ("theta_ij_deg", name)) for name in first["theta_ij_deg"]]
    plan = []

    def walk(obj, prefix, path):
        for key, value in obj.items():
            if topic == "/tf" and not path and key == "timestamp":
                continue  # the index already is the time
            if isinstance(value, list):
                plan.extend((f"{prefix}{key}[{i + 1}]", path + (key, i)) for i in range(len(value)))
            elif isinstance(value, dict):
                walk(value, f"{prefix}{key}.", path + (key,))
            else:
                plan.append((prefix + key, path + (key,)))

    walk(first, "", ())
    return plan


def _columns_fast(topic: str, msgs: list[dict]) -> dict:
    """Column lists by key path; raises if a message does not have the first one's shape."""
    keys = msgs[0].keys()
    if any(m.keys() != keys for m in msgs):
        raise KeyError("messages differ in their keys")
    out = {}
    for name, path in _plan(topic, msgs[0]):
        if len(path) == 1:
            (a,) = path
            out[name] = [m[a] for m in msgs]
        elif len(path) == 2:
            a, b = path
            out[name] = [m[a][b] for m in msgs]
        else:
            col = []
            for m in msgs:
                for p in path:
                    m = m[p]
                col.append(m)
            out[name] = col
    return out


def _columns_generic(topic: str, msgs: list[dict]) -> dict:
    rows = [_row(topic, m) for m in msgs]
    names = {}
    for row in rows:
        for key in row:
            names.setdefault(key, None)
    return {key: [row.get(key) for row in rows] for key in names}


def _table(topic: str, items: list[tuple[int, bytes]]) -> pd.DataFrame:
    if any(items[i][0] > items[i + 1][0] for i in range(len(items) - 1)):
        items = sorted(items, key=lambda it: it[0])  # stable: file order within one time
    t_ns = np.array([it[0] for it in items], dtype=np.int64)
    index = pd.Index(t_ns / 1e9, name="t")
    if not items:
        return pd.DataFrame(index=index)
    msgs = json.loads(b"[" + b",".join(data for _, data in items) + b"]")  # one C-level parse
    try:
        columns = _columns_fast(topic, msgs)
    except (KeyError, IndexError, TypeError):
        columns = _columns_generic(topic, msgs)
    return pd.DataFrame({k: _column(v) for k, v in columns.items()}, index=index)


# -- public -----------------------------------------------------------------------------------

def read_mcap(path) -> dict[str, pd.DataFrame]:
    """One DataFrame per topic, indexed by simulation time ``t`` in seconds (float).

    Vector fields become ``name[1]``, ``name[2]``, ``name[3]``; scalars keep their name;
    ``/pairs`` has one column per pair name ("sat1-sat2", degrees); ``/tf`` holds all frames,
    with columns parent_frame_id, child_frame_id, translation.x/y/z (m), rotation.x/y/z/w.
    Booleans stay bool; JSON null (a non-finite value when written) reads as nan.
    """
    log = _load(path)
    return {topic: _table(topic, items) for topic, items in log.messages.items()}


#: the type of each metadata value swarm-fmu writes (MCAP stores every value as a string):
#: record name -> key -> "float" | "int" | "json"; any other key is a string
METADATA_TYPES = {
    "swarm_fmu": {"h": "float", "t_end": "float", "seed": "int", "log_every": "int", "substeps": "int",
                  "overrides": "json", "fmus": "json",
                  "sweep_runs": "int", "sweep_master_seed": "int", "sweep_index": "int", "sweep_seed": "int",
                  "sweep_grid": "json", "sweep_values": "json", "sweep_overrides": "json"},
    "swarm_fmu_status": {"steps": "int", "t_last_ns": "int"},
}
_PARSE = {"float": float, "int": int, "json": json.loads}


def _typed(name: str, record: dict) -> dict:
    types = METADATA_TYPES.get(name, {})
    out = {}
    for key, text in record.items():
        kind = types.get(key)
        try:
            out[key] = _PARSE[kind](text) if kind else text
        except ValueError:             # written by something else: kept as written
            out[key] = text
    return out


def read_metadata(path, raw: bool = False) -> dict[str, dict]:
    """Metadata records by name: ``swarm_fmu`` (run description) and ``swarm_fmu_status``.

    Values are typed (:data:`METADATA_TYPES`): ``h``, ``t_end`` float; ``seed``, ``log_every``,
    ``substeps``, ``steps``, ``t_last_ns`` and the ``sweep_*`` counters and seeds int;
    ``overrides``, ``fmus``, ``sweep_grid``, ``sweep_values``, ``sweep_overrides`` decoded from
    JSON (list / dict); every other value, and one that does not parse, the string as written.
    ``raw=True``: every value the string stored in the file."""
    meta = _load(path, messages=False).metadata
    return meta if raw else {name: _typed(name, rec) for name, rec in meta.items()}


def read_attachment(path, name: str) -> bytes:
    """The bytes of the attachment called ``name`` (KeyError if absent)."""
    atts = _load(path, messages=False).attachments
    if name not in atts:
        raise KeyError(f"{path}: no attachment {name!r} (has {sorted(atts)})")
    return atts[name]
