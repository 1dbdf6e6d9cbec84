"""read_mcap on files written by other tools' settings: other compressions, no chunks, odd shapes."""
import json

import pytest
from mcap.writer import CompressionType, Writer

from swarm_fmu.mcaplog import read_mcap, read_metadata
from swarm_fmu.mcaplog.reader import McapFormatError

MSGS = [{"x": [0.1, -0.0, 3.0], "flag": True, "n": 1e-300},
        {"x": [0.2, 1.5, None], "flag": False, "n": 2.0}]


def write_foreign(path, msgs=MSGS, **writer_kw):
    with open(path, "wb") as fh:
        w = Writer(fh, **writer_kw)
        w.start()
        sid = w.register_schema("demo", "jsonschema", b"{}")
        cid = w.register_channel("/demo", "json", sid)
        for k, m in enumerate(msgs):
            w.add_message(cid, 5_000_000 * k, json.dumps(m).encode(), 5_000_000 * k)
        w.add_metadata("swarm_fmu", {"engine": "other"})
        w.finish()
    return path


def check_demo(df):
    assert list(df.index) == [0.0, 0.005]
    assert list(df.columns) == ["x[1]", "x[2]", "x[3]", "flag", "n"]
    assert str(df["x[2]"].iloc[0]) == "-0.0"
    assert df["x[3]"].isna().tolist() == [False, True]
    assert df["flag"].dtype == bool and df["flag"].tolist() == [True, False]
    assert df["n"].tolist() == [1e-300, 2.0]


@pytest.mark.parametrize("kw", [{"compression": CompressionType.NONE},
                                {"compression": CompressionType.ZSTD},
                                {"compression": CompressionType.ZSTD, "chunk_size": 1},
                                {"use_chunking": False}],
                         ids=["uncompressed", "zstd", "one-message-chunks", "unchunked"])
def test_foreign_layouts(tmp_path, kw):
    path = write_foreign(tmp_path / "f.mcap", **kw)
    check_demo(read_mcap(path)["/demo"])
    assert read_metadata(path) == {"swarm_fmu": {"engine": "other"}}


def test_lz4_chunks(tmp_path):
    pytest.importorskip("lz4.frame")
    path = write_foreign(tmp_path / "lz4.mcap", compression=CompressionType.LZ4)
    check_demo(read_mcap(path)["/demo"])


def test_messages_of_different_shapes(tmp_path):
    msgs = [{"a": 1.0}, {"a": 2.0, "b": [1.0, 2.0]}, {"b": [3.0, 4.0]}]
    df = read_mcap(write_foreign(tmp_path / "shapes.mcap", msgs=msgs))["/demo"]
    assert list(df.columns) == ["a", "b[1]", "b[2]"]
    assert df["a"].tolist()[:2] == [1.0, 2.0] and df["a"].isna().tolist() == [False, False, True]
    assert df["b[2]"].tolist()[1:] == [2.0, 4.0]


def test_out_of_order_times_are_sorted(tmp_path):
    path = tmp_path / "ooo.mcap"
    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel("/v", "json", w.register_schema("v", "jsonschema", b"{}"))
        for t in (30, 10, 20, 10):
            w.add_message(cid, t, json.dumps({"t": t}).encode(), t)
        w.finish()
    df = read_mcap(path)["/v"]
    assert df["t"].tolist() == [10.0, 10.0, 20.0, 30.0]
    assert list(df.index) == [10e-9, 10e-9, 20e-9, 30e-9]


def test_not_an_mcap(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"hello world, definitely not an mcap file")
    with pytest.raises(McapFormatError, match="magic"):
        read_mcap(bad)
