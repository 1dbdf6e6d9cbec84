"""What a sweep ships (runner/sweep/ship.py): the FMUs out, in one checksummed zstd frame over all
of them, unpacked on the worker into files byte-identical to the client's build (nothing is
unpacked where the files are already there; a damaged frame is an error, never a wrong file);
a large log back in chunks, dropped on the worker with the last one. The whole path over a real
cluster: tests/runner/sweep/test_sweep_cluster.py."""
import os

import pytest
import zstandard

from swarm_fmu_runner.sweep import ship


def test_squeeze_gives_back_the_parts_and_sends_what_repeats_once():
    shared = os.urandom(300_000)                  # incompressible on its own, like a shared library
    parts = [shared + os.urandom(20_000) + shared, b"", os.urandom(5), shared]
    blob = ship.squeeze(parts)
    assert ship.unsqueeze(blob, [len(p) for p in parts]) == parts
    assert len(blob) < 1.2 * (len(shared) + 20_005)          # each copy of `shared` after the first is a reference
    for sizes in ([len(p) for p in parts] + [1], [len(p) for p in parts[:-1]]):
        with pytest.raises(ValueError, match="holds"):    # more or fewer bytes listed than it holds
            ship.unsqueeze(blob, sizes)
    damaged = bytearray(blob)
    damaged[len(blob) // 2] ^= 0xFF
    with pytest.raises(zstandard.ZstdError):
        ship.unsqueeze(bytes(damaged), [len(p) for p in parts])


def _fake_build(folder, files):
    folder.mkdir()
    (folder / "BUILD-HASH").write_text("build-1")
    paths = {}
    for model, data in files.items():
        (folder / f"{model}.fmu").write_bytes(data)
        paths[model] = folder / f"{model}.fmu"
    return paths


def test_the_fmus_arrive_byte_identical_and_are_unpacked_only_when_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(ship, "worker_cache_root", lambda: tmp_path / "worker")
    common = os.urandom(200_000)
    files = {"A": common + b"a" * 1000, "B": common + os.urandom(3000), "C": os.urandom(7)}
    bundle = ship.pack_fmus(_fake_build(tmp_path / "client", files))
    assert len(bundle["blob"]) < 0.7 * sum(map(len, files.values()))
    assert {m: f[1:] for m, f in bundle["files"].items()} == {m: (len(d), ship.digest(d)) for m, d in files.items()}
    try:
        paths = ship.install_fmus(bundle)
        assert {m: p.read_bytes() for m, p in paths.items()} == files
        assert (paths["A"].parent / "BUILD-HASH").read_text() == "build-1"
        assert paths["A"].parent.name == bundle["hash"]
        ship.forget()
        assert not (tmp_path / "worker" / "fmus").exists()
        ship.install_fmus(bundle)
        ship._SHIPPED_FMUS.clear()                  # a worker restarted, its cache folder kept
        paths["B"].write_bytes(b"not the FMU")      # ... with one file damaged
        broken = dict(bundle, blob=b"not a zstd frame")
        with pytest.raises(zstandard.ZstdError):    # that file needs the frame: a bad one is an error
            ship.install_fmus(broken)
        assert paths["B"].read_bytes() == b"not the FMU"
        ship.install_fmus(bundle)
        assert paths["B"].read_bytes() == files["B"]
        ship._SHIPPED_FMUS.clear()
        assert ship.install_fmus(broken) == paths   # every file there and right: the frame is not read
    finally:
        ship.forget()


def test_a_held_log_is_read_in_chunks_and_gone_after_the_last(tmp_path, monkeypatch):
    monkeypatch.setattr(ship, "worker_cache_root", lambda: tmp_path / "worker")
    data = os.urandom(10_000)
    log = tmp_path / "run-0000.mcap"
    log.write_bytes(data)
    info = ship.send_log(log, {"mode": "return", "inline_max": 9_999, "sweep": "s1"})
    assert "data" not in info and info["size"] == 10_000 and info["sha256"] == ship.digest(data)
    token = info["held"]
    held = ship._HELD[token]
    assert not log.exists() and held.read_bytes() == data
    got = [ship.read_chunk(token, off, 4096, last=off + 4096 >= 10_000) for off in range(0, 10_000, 4096)]
    assert b"".join(got) == data and [len(g) for g in got] == [4096, 4096, 1808]
    assert token not in ship._HELD and not held.exists()           # the last read dropped it
    inline = tmp_path / "small.mcap"
    inline.write_bytes(b"abc")
    assert ship.send_log(inline, {"mode": "return", "inline_max": 3})["data"] == b"abc"
