"""A finished file read strictly with the mcap package, and CRC checks of our reader."""
import json

import pytest
from mcap.reader import make_reader
from mcap.records import DataEnd
from mcap.stream_reader import StreamReader

from swarm_fmu.mcaplog import McapRecorder, read_attachment, read_mcap, read_metadata
from swarm_fmu.mcaplog.reader import McapFormatError

SCENARIO = b"name: paper\nsatellites:\n  - name: sat1\n"
META = {"version": "0.1.0", "scenario": "paper", "h": "0.01", "t_end": "30", "seed": "7", "engine": "fmpy"}


@pytest.fixture
def finished(tmp_path, swarm):
    steps = 40
    path = swarm.record(tmp_path / "run.mcap", steps=steps, metadata=META, chunk_size=4096,
                        attachments=[("scenario.yaml", SCENARIO, "application/yaml")])
    return path, steps


def per_step(swarm):
    n = len(swarm.SATS)
    return n + 1 + 1 + len(swarm.LINKS) + n + 1


def test_summary_and_chunk_index(finished, swarm):
    path, steps = finished
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None
        assert len(summary.chunk_indexes) > 1  # 4 KiB chunks: several
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
        stats = summary.statistics
        assert stats.message_count == steps * per_step(swarm)
        assert stats.message_start_time == 0
        assert stats.message_end_time == (steps - 1) * swarm.H_NS
        assert stats.metadata_count == 2 and stats.attachment_count == 1
        topics = {ch.topic: ch for ch in summary.channels.values()}
        tf = topics["/tf"]
        assert summary.schemas[tf.schema_id].name == "foxglove.FrameTransform"
        assert summary.schemas[tf.schema_id].encoding == "jsonschema"
        assert {ch.message_encoding for ch in topics.values()} == {"json"}
        assert stats.channel_message_counts[tf.id] == steps * (len(swarm.SATS) + 1)
        times = []
        for _, channel, msg in reader.iter_messages():  # validates every chunk CRC
            assert msg.log_time == msg.publish_time
            times.append(msg.log_time)
        assert times == sorted(times) and len(times) == stats.message_count
        assert set(times) == {k * swarm.H_NS for k in range(steps)}


def test_linear_strict_read_checks_data_section_crc(finished, swarm):
    path, steps = finished
    with open(path, "rb") as fh:
        records = list(StreamReader(fh, validate_crcs=True).records)  # checks chunk + data CRCs
    data_end = [r for r in records if isinstance(r, DataEnd)]
    assert len(data_end) == 1 and data_end[0].data_section_crc != 0
    assert sum(type(r).__name__ == "Message" for r in records) == steps * per_step(swarm)


def test_metadata_and_attachment(finished):
    path, _ = finished
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = list(reader.iter_attachments())
    assert metadata["swarm_fmu"] == META
    assert metadata["swarm_fmu_status"] == {"status": "ok", "steps": "40", "t_last_ns": str(39 * 10_000_000)}
    assert [(a.name, a.media_type, a.data) for a in attachments] == [("scenario.yaml", "application/yaml", SCENARIO)]
    assert read_metadata(path, raw=True) == metadata
    assert read_metadata(path) == {
        "swarm_fmu": {"version": "0.1.0", "scenario": "paper", "h": 0.01, "t_end": 30.0, "seed": 7, "engine": "fmpy"},
        "swarm_fmu_status": {"status": "ok", "steps": 40, "t_last_ns": 39 * 10_000_000}}
    assert read_attachment(path, "scenario.yaml") == SCENARIO
    with pytest.raises(KeyError):
        read_attachment(path, "missing.yaml")


def test_metadata_values_are_stored_as_strings_and_read_back_typed(tmp_path):
    path = tmp_path / "m.mcap"
    McapRecorder(path, ["a"], metadata={"h": 0.01, "seed": 7, "name": "x"}).close()
    assert read_metadata(path, raw=True)["swarm_fmu"] == {"h": "0.01", "seed": "7", "name": "x"}
    assert read_metadata(path)["swarm_fmu"] == {"h": 0.01, "seed": 7, "name": "x"}


def test_typed_metadata_of_every_kind_and_what_does_not_parse(tmp_path):
    import json
    path = tmp_path / "m.mcap"
    meta = {"h": "0.001", "t_end": "60", "seed": "3", "log_every": "10", "substeps": "2",
            "overrides": json.dumps(["simulation.h=0.001"]), "fmus": json.dumps({"M": {"guid": "g"}}),
            "sweep_index": "12", "sweep_grid": json.dumps({"controller.a": 0.6}), "engine": "fmu",
            "scenario": "17", "version": "0.1.0"}
    McapRecorder(path, ["a"], metadata=meta).close()
    got = read_metadata(path)
    assert got["swarm_fmu"] == {"h": 0.001, "t_end": 60.0, "seed": 3, "log_every": 10, "substeps": 2,
                                "overrides": ["simulation.h=0.001"], "fmus": {"M": {"guid": "g"}},
                                "sweep_index": 12, "sweep_grid": {"controller.a": 0.6}, "engine": "fmu",
                                "scenario": "17", "version": "0.1.0"}     # names stay strings
    assert type(got["swarm_fmu"]["t_end"]) is float and type(got["swarm_fmu"]["seed"]) is int
    assert got["swarm_fmu_status"] == {"status": "ok", "steps": 0}
    odd = tmp_path / "odd.mcap"
    McapRecorder(odd, ["a"], metadata={"h": "fast", "overrides": "[unclosed"}).close()
    assert read_metadata(odd)["swarm_fmu"] == {"h": "fast", "overrides": "[unclosed"}   # kept as written


def test_messages_match_their_json_schemas(finished):
    jsonschema = pytest.importorskip("jsonschema")
    path, _ = finished
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        validators = {}
        seen = set()
        for schema, channel, msg in reader.iter_messages():
            if schema.id not in validators:
                doc = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(doc)
                validators[schema.id] = jsonschema.Draft202012Validator(doc)
            validators[schema.id].validate(json.loads(msg.data))
            seen.add(schema.name)
    assert seen == {"swarm_fmu.SatelliteState", "swarm_fmu.Reference", "swarm_fmu.Pairs",
                    "swarm_fmu.Link", "foxglove.FrameTransform"}


def test_schema_rejects_missing_field(finished):
    """The schemas are strict enough to catch a malformed message."""
    jsonschema = pytest.importorskip("jsonschema")
    path, _ = finished
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    state = next(s for s in summary.schemas.values() if s.name == "swarm_fmu.SatelliteState")
    validator = jsonschema.Draft202012Validator(json.loads(state.data))
    good = {"sigma_BN": [0, 0, 0], "omega_BN_B": [0, 0, 0], "sigma_BR": [0, 0, 0], "omega_BR_B": [0, 0, 0],
            "theta_err_deg": 0, "torque_cmd_B": [0, 0, 0], "torque_B": [0, 0, 0], "s": [0, 0, None]}
    validator.validate(good)
    assert not validator.is_valid({**good, "s": [0, 0]})
    assert not validator.is_valid({k: v for k, v in good.items() if k != "torque_B"})


def _flip(path, offset):
    data = bytearray(path.read_bytes())
    data[offset] ^= 0x01
    path.write_bytes(bytes(data))


def test_reader_detects_corrupt_chunk(finished):
    path, _ = finished
    with open(path, "rb") as fh:
        chunk = make_reader(fh).get_summary().chunk_indexes[1]
    _flip(path, chunk.chunk_start_offset + chunk.chunk_length - 10)  # inside compressed data
    with pytest.raises(McapFormatError, match="data section CRC"):
        read_mcap(path)


def test_reader_detects_corrupt_summary(finished):
    path, _ = finished
    size = path.stat().st_size
    _flip(path, size - 8 - 29 - 40)  # inside the summary section
    with pytest.raises(McapFormatError, match="summary CRC"):
        read_metadata(path)


def test_reader_detects_corrupt_attachment(finished):
    path, _ = finished
    with open(path, "rb") as fh:
        idx = make_reader(fh).get_summary().attachment_indexes[0]
    _flip(path, idx.offset + idx.length - 6)  # last byte of the attachment data
    with pytest.raises(McapFormatError, match="attachment CRC"):
        read_attachment(path, "scenario.yaml")
