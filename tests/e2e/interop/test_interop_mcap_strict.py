"""swarm-run's MCAP files, read strictly with the `mcap` package: chunk and data-section CRCs
checked, summary (schemas, channels, statistics, chunk indexes with message indexes) present,
and the summary CRC recomputed; for a finished run and for one that failed midway."""
import struct
import zlib

import pytest
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer
from mcap.stream_reader import StreamReader

from swarm_fmu.mcaplog import read_metadata

MAGIC = b"\x89MCAP0\r\n"


def strict_read(path):
    """Everything the mcap package can check, plus the summary CRC; returns (summary, metadata)."""
    data = path.read_bytes()
    assert data.startswith(MAGIC) and data.endswith(MAGIC)
    with open(path, "rb") as fh:
        records = list(StreamReader(fh, validate_crcs=True).records)      # chunk + data-section CRCs
    data_end = [r for r in records if isinstance(r, DataEnd)]
    footer = [r for r in records if isinstance(r, Footer)]
    assert len(data_end) == 1 and data_end[0].data_section_crc != 0
    assert len(footer) == 1 and footer[0].summary_start > 0 and footer[0].summary_crc != 0
    # Footer: opcode, length, summary_start, summary_offset_start, summary_crc; then the magic.
    crc_at = len(data) - len(MAGIC) - 4
    assert struct.unpack("<I", data[crc_at:crc_at + 4])[0] == footer[0].summary_crc
    assert zlib.crc32(data[footer[0].summary_start:crc_at]) == footer[0].summary_crc
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.schemas and summary.channels and summary.chunk_indexes
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        n = sum(1 for _ in reader.iter_messages())                          # every chunk CRC again
    assert n == summary.statistics.message_count == sum(summary.statistics.channel_message_counts.values())
    return summary, read_metadata(path)


def test_a_finished_run_reads_strictly(paper_run):
    summary, meta = strict_read(paper_run[0])
    assert meta["swarm_fmu_status"]["status"] == "ok"
    assert summary.statistics.message_end_time == 8_000_000_000
    assert summary.statistics.attachment_count == 2 and summary.statistics.metadata_count == 2   # scenario, effective


def test_a_run_that_failed_midway_reads_strictly(failed_run):
    summary, meta = strict_read(failed_run)
    status = meta["swarm_fmu_status"]
    assert status["status"] == "failed" and "t = 1 s" in status["message"] and "non-finite" in status["message"]
    # logged every 10 steps of 0.5 s: only t = 0 made it into the file before the failure at t = 1 s
    assert int(status["t_last_ns"]) == summary.statistics.message_end_time == 0
    topics = {ch.topic for ch in summary.channels.values()}
    assert {"/sat/sat1/state", "/reference", "/pairs", "/tf"} <= topics


def test_the_one_satellite_run_reads_strictly(ours):
    summary, meta = strict_read(ours["path"])
    assert meta["swarm_fmu"]["scenario"] == "single"
    assert not any(ch.topic.startswith("/link/") for ch in summary.channels.values())
    assert summary.statistics.message_end_time == pytest.approx(20e9)
