"""The open chunk of mcap's Writer, filled a step at a time and ended with the zstd level chosen.

``Writer.add_message`` builds a Message record object and writes its six fields one call at a
time into a growing buffer (about 4 µs a message, and the buffer is copied as it grows); a
logged step of the paper's swarm is 23 messages with one log time. :class:`OpenChunk` keeps a
step's Message records as the list of their pieces (headers packed by map, no Python loop per
message), joins the chunk's pieces once when it ends, compresses them with zstd at the level
chosen (``Writer`` always uses zstandard's default, 3; level 1 takes half the time and, on these
JSON messages, compresses as well: benchmarks/bench_mcap.py) and writes the chunk, its message
indexes (built from the steps' offsets with numpy, a run of channels at a time) and its chunk
index (its offsets packed at once) as ``Writer.flush`` would. The bytes, indexes and statistics are those of ``add_message`` and
``flush`` (tests/lib/mcaplog/test_mcap_chunk.py checks the files byte for byte at level 3).

It works on mcap 1.6.0's private fields (the pinned version); where they are not found, or with
``fast=False``, it is ``add_message`` one message at a time and ``Writer.flush``.
"""
import struct
import zlib
from array import array
from itertools import accumulate, chain, groupby, repeat

import numpy as np
import zstandard
from mcap.records import Chunk, ChunkIndex, MessageIndex
from mcap.writer import IndexType

_HEADER = struct.Struct("<BQHIQQ")        # opcode, record length, channel, sequence, log, publish time
_MESSAGE = 0x05
_MESSAGE_INDEX = 0x07
_CHUNK_INDEX = 0x08
_CHUNK_INDEX_HEAD = struct.Struct("<BQQQQQI")   # opcode, length; start, end, offset, length; offsets' bytes
_CHUNK_INDEX_TAIL = struct.Struct("<QI")        # message index length, compression's length
_Q, _Q2 = struct.Struct("<Q"), struct.Struct("<QQ")
_FIELDS = ("chunk_builder", "statistics", "record_builder", "stream", "chunk_indices", "index_types",
           "enable_crcs", "flush")


class _Index(MessageIndex):
    """A channel's MessageIndex: its records (log time, offset) are the open chunk's steps'
    (the messages at ``positions`` of every step); OpenChunk._finish writes a run of channels'
    at once (_indexes), this write() one alone."""

    def __init__(self, channel_id, chunk, positions):
        super().__init__(channel_id=channel_id, records=[])
        self.chunk, self.positions = chunk, positions

    def write(self, stream):
        stream.write(_indexes(self.chunk._steps, [(self.channel_id,)], [self.positions]))


def _indexes(steps, cids, positions) -> bytes:
    """The MessageIndex records of channels (``cids``) that each have ``len(positions[0])``
    messages in every step of ``steps``, at those positions: as Writer.flush writes them, one
    after the other, built with numpy at once."""
    ts, per_step, k = steps.times(), steps.per_step, len(positions[0])
    n = len(ts) * k
    rec = np.empty(len(cids), np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("bytes", "<u4"),
                                        ("r", "<u8", (n, 2))]))          # packed: 15 + 16 n bytes each
    rec["op"], rec["len"], rec["ch"], rec["bytes"] = _MESSAGE_INDEX, 6 + 16 * n, cids, 16 * n
    offs = np.frombuffer(steps.offsets, np.uint64).reshape(len(ts), per_step)
    r = rec["r"]                                           # (channels, steps x k, 2): step by step
    r[:, :, 0] = np.repeat(np.frombuffer(ts, np.uint64), k)
    r[:, :, 1] = offs[:, np.asarray(positions)].transpose(1, 0, 2).reshape(len(cids), n)
    return rec.tobytes()


class _ChunkIndex(ChunkIndex):
    """mcap's ChunkIndex with its message index offsets packed at once (the same bytes)."""

    def write(self, stream):
        offsets = self.message_index_offsets
        head = _CHUNK_INDEX_HEAD.pack(_CHUNK_INDEX, 0, self.message_start_time, self.message_end_time,
                                      self.chunk_start_offset, self.chunk_length, 10 * len(offsets))
        body = struct.pack(f"<{'HQ' * len(offsets)}", *chain.from_iterable(offsets.items()))
        comp = self.compression.encode()
        tail = _CHUNK_INDEX_TAIL.pack(self.message_index_length, len(comp)) + comp + \
            _Q2.pack(self.compressed_size, self.uncompressed_size)
        n = len(head) - 9 + len(body) + len(tail)
        stream.write(head[:1] + _Q.pack(n) + head[9:] + body + tail)


class _Steps:
    """The open chunk's steps: their log times, and the offsets of all their messages in a row."""

    def __init__(self, per_step):
        self.per_step, self.ts, self.offsets, self._ts = per_step, [], array("Q"), None

    def times(self):
        if self._ts is None or len(self._ts) != len(self.ts):
            self._ts = array("Q", self.ts)
        return self._ts


class OpenChunk:
    """``append(t, datas, sequence)``: one message per channel of ``channels`` (in that order;
    a channel may recur), all at log and publish time t; or, with ``fast``, ``begin()`` and
    ``add()`` of those messages' records made elsewhere. ``finish()``: end the chunk and write
    it out (``Writer.flush``); call it before ``Writer.finish``. The statistics (message counts,
    first and last log times) of a chunk's messages are added when it ends."""

    def __init__(self, writer, channels, level: int = 3, fast: bool = True):
        self.channels = channels = tuple(channels)
        self.fast = fast
        if fast:
            try:
                f = {n: getattr(writer, f"_Writer__{n}") for n in _FIELDS}
                f["chunk_builder"].message_indices, f["chunk_builder"].num_messages  # noqa: B018
            except AttributeError:                     # pragma: no cover - another mcap version
                self.fast = False
        if not self.fast:
            add = writer.add_message

            def append_each(t, datas, sequence):
                for cid, data in zip(channels, datas):
                    add(cid, t, data, t, sequence)
            self.append, self.finish = append_each, writer.flush
            return
        self._b, self._stats, self._records, self._stream = (
            f["chunk_builder"], f["statistics"], f["record_builder"], f["stream"])
        self._chunk_indices, self._write_out, self._crcs = f["chunk_indices"], f["flush"], f["enable_crcs"]
        self._message_indexes = bool(f["index_types"] & IndexType.MESSAGE)
        self._compress = zstandard.ZstdCompressor(level=level).compress
        self._positions = {}                           # channel -> its positions in a step
        for k, cid in enumerate(channels):
            self._positions.setdefault(cid, []).append(k)
        # the chunk's MessageIndex per channel, in the order add_message creates them; runs of
        # channels with as many messages a step, each run's records written at once
        self._indices = {cid: _Index(cid, self, pos) for cid, pos in self._positions.items()}
        self._runs = [list(run) for _, run in groupby(self._positions.items(), key=lambda kv: len(kv[1]))]
        self._per_channel = [(cid, len(p)) for cid, p in self._positions.items()]
        self._opcodes = (_MESSAGE,) * len(channels)
        self._pieces, self._steps, self._size = [], _Steps(len(channels)), 0
        self.append, self.finish = self._append, self._finish

    def begin(self) -> int:
        """Before a step's records go in (add): the chunk opened if it is new, the records the
        Writer put into it taken; the offset in the chunk at which the step starts."""
        b = self._b
        indices = b.message_indices
        if not indices:                                # a new chunk (or the builder was reset)
            self._pieces, self._steps, self._size = [], _Steps(len(self.channels)), 0
            indices.update(self._indices)
        self._take_records()
        return self._size

    def add(self, t, records: bytes, offsets: bytes):
        """A step's Message records, made after begin() (stepc.Encoder.records: one per channel
        of ``channels``, at log time ``t``), and their offsets in the chunk (native uint64)."""
        self._pieces.append(records)
        self._size += len(records)
        self._steps.ts.append(t)
        self._steps.offsets.frombytes(offsets)
        self._b.num_messages += len(self.channels)

    def _append(self, t, datas, sequence):
        n = len(self.channels)
        self.begin()
        b = self._b
        lens = list(map(len, datas))
        heads = map(_HEADER.pack, self._opcodes, map((22).__add__, lens), self.channels,
                    repeat(sequence, n), repeat(t, n), repeat(t, n))
        offs = list(accumulate(map((31).__add__, lens), initial=self._size))
        self._size = offs.pop()
        self._pieces += chain.from_iterable(zip(heads, datas))
        self._steps.ts.append(t)
        self._steps.offsets.extend(offs)
        b.num_messages += n             # the Writer's own checks see the chunk; times: _settle

    def _take_records(self):
        """Records the Writer put into the chunk itself (its Schema and Channel records, when
        they are registered) go into the pieces where they stand."""
        rb = self._b.record_writer
        if rb.count:
            data = rb.end()
            self._pieces.append(data)
            self._size += len(data)

    def _settle(self):
        """The chunk's and the file's first and last log times and message counts, as
        add_message would have kept them, for the chunk's steps."""
        b, stats, ts = self._b, self._stats, self._steps.ts
        lo, hi, n = min(ts), max(ts), len(ts) * len(self.channels)
        b.message_start_time, b.message_end_time = lo, hi
        if stats.message_count == 0:
            stats.message_start_time = lo
        else:
            stats.message_start_time = min(lo, stats.message_start_time)
        stats.message_end_time = max(hi, stats.message_end_time)
        stats.message_count += n
        counts = stats.channel_message_counts
        for cid, k in self._per_channel:
            counts[cid] += k * len(ts)

    def _finish(self):                                 # mcap 1.6.0's Writer.__finalize_chunk, then flush
        b, records, stream, write_out = self._b, self._records, self._stream, self._write_out
        if b.num_messages and b.message_indices and self._steps.ts:   # (not reset since: recovery.restore)
            self._settle()
            self._take_records()
            self._stats.chunk_count += 1
            data = b"".join(self._pieces)
            packed = self._compress(data)
            chunk = Chunk(compression="zstd", data=packed, message_start_time=b.message_start_time,
                          message_end_time=b.message_end_time,
                          uncompressed_crc=zlib.crc32(data) if self._crcs else 0, uncompressed_size=len(data))
            write_out()
            start = stream.tell()
            chunk.write(records)
            index = _ChunkIndex(message_start_time=chunk.message_start_time,
                                message_end_time=chunk.message_end_time, chunk_start_offset=start,
                                chunk_length=records.count, message_index_offsets={}, message_index_length=0,
                                compression="zstd", compressed_size=len(packed), uncompressed_size=len(data))
            write_out()
            at = stream.tell()
            if self._message_indexes:
                offsets = index.message_index_offsets
                for run in self._runs:
                    recs = _indexes(self._steps, [cid for cid, _ in run], [pos for _, pos in run])
                    size = len(recs) // len(run)
                    base = at + records.count
                    offsets.update((cid, base + size * i) for i, (cid, _) in enumerate(run))
                    records.write(recs)
            index.message_index_length = records.count
            write_out()
            self._chunk_indices.append(index)
            b.reset()
        self._pieces, self._steps, self._size = [], _Steps(len(self.channels)), 0
        write_out()
        stream.flush()
