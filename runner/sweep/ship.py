"""What travels between a sweep's client and its workers, so that a worker needs no file of
the client's: the FMUs and the scenario out (a :class:`Shipment`, once per worker), each run's
log back (its bytes, or chunks of them for a large one).

- **Shipment** (client -> worker, once per worker, also to workers that join late or restart):
  the bytes of every .fmu and BUILD-HASH of the client's build, and the scenario: the sweep
  file with its ``extends`` merged in (``loader.merged_text``) and the file as written. On the
  worker the FMUs go to a cache folder named by the build's hash (kept across worker restarts;
  files already there with the right sha256 are not written again). Also the client's compiled
  modules (the log's encoder, the network's rows: ``pack_compiled``), which a worker uses
  where they fit it (the same interpreter ABI and .pyx: ``Pyx.fits``); elsewhere it runs its
  own build of them, or their Python (the same bytes and floats, slower).
- **Logs** (worker -> client): a worker writes a run's MCAP into its own temporary space. A log
  of at most ``inline_max`` bytes comes back inside the task's result; a larger one is held on
  the worker and pulled by the client in chunks of ``chunk`` bytes (``read_chunk``), then
  dropped. Either way the result carries the log's size and sha256, and the client writes the
  file atomically after checking both. With an fsspec output the worker puts the file there
  itself and the client checks that it is there, with that size.

The FMUs travel as one zstd frame whose window spans all of them: they carry the same shared
libraries and core, so each of those crosses the network once (``squeeze``; measured on this
project's build, 2.68 MB of FMUs make 0.95 MB in ~2 ms, unpacked in under 1 ms).

Environment knobs (read on the client): ``SWARM_FMU_LOG_INLINE_MAX`` (bytes, default 64 MiB)
and ``SWARM_FMU_LOG_CHUNK`` (bytes, default 16 MiB).
"""
from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import tempfile
import threading
from pathlib import Path

import zstandard

from .output import FsspecOutput, sha256_file

INLINE_MAX = 64 << 20
CHUNK = 16 << 20

_SHIPPED_FMUS: dict = {}        #: build hash -> {model: Path}, on this worker
_SHIPPED_SCENARIOS: dict = {}   #: scenario hash -> dict(text=..., source_text=..., path=...)
_HELD: dict = {}                #: token -> Path of a log waiting to be pulled
_LOCK = threading.Lock()


def log_limits() -> tuple[int, int]:
    """(inline_max, chunk) in bytes, from the environment or the defaults."""
    inline = int(os.environ.get("SWARM_FMU_LOG_INLINE_MAX", INLINE_MAX))
    chunk = max(1, int(os.environ.get("SWARM_FMU_LOG_CHUNK", CHUNK)))
    return inline, chunk


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


#: zstd level of the shipment: 2 is within 1 % of 3's size here, in three quarters of the time
LEVEL = 2


def squeeze(parts: list[bytes]) -> bytes:
    """The parts, concatenated, as one checksummed zstd frame whose window spans them all (up to
    zstd's default decoder limit, 128 MiB), so what repeats across parts is sent once."""
    total = sum(map(len, parts))
    window = min(27, max(10, total.bit_length()))
    params = zstandard.ZstdCompressionParameters.from_level(LEVEL, window_log=window, write_checksum=1)
    return zstandard.ZstdCompressor(compression_params=params).compress(b"".join(parts))


def unsqueeze(blob: bytes, sizes: list[int]) -> list[bytes]:
    """The parts of ``squeeze`` back, given their sizes; ValueError if the frame does not hold
    exactly that many bytes (or fails its checksum: zstandard.ZstdError)."""
    data = zstandard.ZstdDecompressor().decompress(blob, max_output_size=sum(sizes))
    if len(data) != sum(sizes):
        raise ValueError(f"the shipment holds {len(data)} bytes, not the {sum(sizes)} it lists")
    out, at = [], 0
    for n in sizes:
        out.append(data[at:at + n])
        at += n
    return out


# ---- the shipment: built on the client --------------------------------------------------------

def pack_fmus(fmu_paths: dict) -> dict:
    """{"hash", "build", "files": {model: (file name, size, sha256)}, "blob": squeeze(their
    bytes)} of the client's FMU build, the files in the order of "files"."""
    folder = Path(next(iter(fmu_paths.values()))).parent
    marker = folder / "BUILD-HASH"
    build = marker.read_text() if marker.exists() else ""
    data = {model: Path(p).read_bytes() for model, p in fmu_paths.items()}
    sha = {model: digest(b) for model, b in data.items()}
    h = hashlib.sha256(build.encode())
    for model in sorted(data):
        h.update(model.encode() + b"\0" + sha[model].encode())
    return {"hash": h.hexdigest()[:32], "build": build,
            "files": {model: (Path(p).name, len(data[model]), sha[model]) for model, p in fmu_paths.items()},
            "blob": squeeze(list(data.values()))}


def pack_compiled() -> list[dict]:
    """The client's compiled modules, where they are built: each one's bytes (``squeeze``d, in
    "data", with their "size" and "sha256") and what a worker checks before it loads them
    (compiled_pyx.Pyx.fits)."""
    from swarm_fmu_fmus.compiled_pyx import ALL
    out = []
    for ext in ALL:
        path = ext.path()
        if path is not None:
            data = path.read_bytes()
            out.append({"name": ext.name, "file": path.name, "data": squeeze([data]), "size": len(data),
                        "sha256": digest(data), "fits": ext.fits()})
    return out


def install_compiled(items: list[dict]) -> list[str]:
    """The shipped compiled modules that fit this worker, written into its cache (by their
    sha256) and made the ones its runs load (Pyx.shipped); the names of those."""
    from swarm_fmu_fmus.compiled_pyx import ALL
    mine = {ext.name: ext for ext in ALL}
    used = []
    with _LOCK:
        for item in items:
            ext = mine.get(item["name"])
            if ext is None or item["fits"] is None or item["fits"] != ext.fits():
                continue                   # another interpreter or version of the project
            path = worker_cache_root() / "compiled" / item["sha256"][:32] / item["file"]
            if not (path.is_file() and sha256_file(path) == item["sha256"]):   # unpacked only then
                path.parent.mkdir(parents=True, exist_ok=True)
                _put(path, unsqueeze(item["data"], [item["size"]])[0])
            ext.shipped = path
            used.append(ext.name)
    return used


def pack(fmu_paths, scenario) -> dict:
    """A sweep's shipment: its FMUs (None for the direct engine, no ``fmu_paths``), its
    scenario and the client's compiled modules (``install`` puts them in place on a worker)."""
    return {"fmus": pack_fmus(fmu_paths) if fmu_paths else None, "scenario": pack_scenario(scenario),
            "compiled": pack_compiled()}


def pack_scenario(scenario) -> dict:
    """The sweep's scenario as text: merged with its bases, and the file as written."""
    from swarm_fmu.scenario.loader import merged_text
    text = merged_text(scenario.source_path)
    return {"hash": digest((text + "\0" + scenario.source_text + "\0" + scenario.source_path).encode())[:32],
            "text": text, "source_text": scenario.source_text, "path": scenario.source_path}


# ---- the shipment: installed on the worker ----------------------------------------------------

def worker_cache_root() -> Path:
    return Path(tempfile.gettempdir()) / f"swarm-fmu-worker-{os.getuid() if hasattr(os, 'getuid') else 0}"


def _put(path: Path, data: bytes):
    """``data`` as the file ``path``, atomically (another worker process may read it meanwhile)."""
    tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
    tmp.write_bytes(data)
    os.replace(tmp, path)


def install_fmus(bundle: dict) -> dict:
    """Write the bundle's FMUs into this machine's cache (by hash); {model: Path}."""
    with _LOCK:
        if bundle["hash"] in _SHIPPED_FMUS:
            return _SHIPPED_FMUS[bundle["hash"]]
        folder = worker_cache_root() / "fmus" / bundle["hash"]
        folder.mkdir(parents=True, exist_ok=True)
        paths, datas = {}, None
        for k, (model, (name, size, sha)) in enumerate(bundle["files"].items()):
            path = folder / name
            if not (path.is_file() and path.stat().st_size == size and sha256_file(path) == sha):
                if datas is None:          # unpacked (and checksummed) only when a file is missing
                    datas = unsqueeze(bundle["blob"], [f[1] for f in bundle["files"].values()])
                _put(path, datas[k])
            paths[model] = path
        marker = folder / "BUILD-HASH"
        if not marker.is_file() or marker.read_text() != bundle["build"]:
            _put(marker, bundle["build"].encode())
        _SHIPPED_FMUS[bundle["hash"]] = paths
        return paths


def install_scenario(scenario: dict):
    _SHIPPED_SCENARIOS[scenario["hash"]] = scenario


def install(shipment: dict):
    if shipment.get("fmus"):
        install_fmus(shipment["fmus"])
    if shipment.get("compiled"):
        install_compiled(shipment["compiled"])
    install_scenario(shipment["scenario"])


def shipped_fmus(h: str) -> dict:
    paths = _SHIPPED_FMUS.get(h)
    if paths is None:
        raise LookupError(f"the FMUs of build {h} were not shipped to this worker")
    return paths


def shipped_scenario(h: str) -> dict:
    sc = _SHIPPED_SCENARIOS.get(h)
    if sc is None:
        raise LookupError(f"the scenario {h} was not shipped to this worker")
    return sc


# ---- temporary space and logs on the worker ---------------------------------------------------

def _space() -> Path:
    """This worker's own temporary space: the Dask worker's local directory (removed with the
    worker), else a folder in the system's temporary folder."""
    base = None
    try:
        from distributed import get_worker
        base = get_worker().local_directory
    except (ImportError, ValueError):
        pass
    base = Path(base) / "swarm-fmu" if base else worker_cache_root() / "runs"
    base.mkdir(parents=True, exist_ok=True)
    return base


def scratch_dir() -> Path:
    """A new folder in this worker's own temporary space, for one run."""
    return Path(tempfile.mkdtemp(prefix="run-", dir=_space()))


def send_log(path: Path, how: dict) -> dict:
    """The row's ``log`` entry for the closed MCAP at ``path`` (in the worker's scratch space):
    uploaded to an fsspec output, returned inline, or held to be pulled in chunks."""
    path = Path(path)
    info = {"name": path.name, "size": path.stat().st_size, "sha256": sha256_file(path)}
    if how["mode"] == "fsspec":
        FsspecOutput(how["url"]).put_file(path, path.name)
        info["written"] = how["url"]
        return info
    if info["size"] <= how["inline_max"]:
        info["data"] = path.read_bytes()
        return info
    token = f"{how.get('sweep', 'sweep')}-{secrets.token_hex(8)}"
    target = _space() / f"held-{token}.mcap"
    shutil.move(str(path), target)
    with _LOCK:
        _HELD[token] = target
    info["held"] = token
    try:
        from distributed import get_worker
        info["worker"] = get_worker().address
    except (ImportError, ValueError):
        info["worker"] = None
    return info


def read_chunk(token: str, offset: int, size: int, last: bool = False) -> bytes:
    """``size`` bytes at ``offset`` of a held log (run by the client with ``client.run``); with
    ``last`` the log is dropped once they are read (one round trip fewer than ``drop_held``)."""
    with open(_HELD[token], "rb") as fh:
        fh.seek(offset)
        data = fh.read(size)
    if last:
        drop_held([token])
    return data


def drop_held(tokens=None, prefix=None) -> int:
    """Delete held logs (these tokens, or every one starting with ``prefix``); how many."""
    with _LOCK:
        keys = [t for t in _HELD if (tokens is not None and t in tokens)
                or (prefix is not None and t.startswith(prefix))]
        for t in keys:
            _HELD.pop(t).unlink(missing_ok=True)
    return len(keys)


def forget() -> None:
    """Drop what was shipped to this process and its FMU cache folder (benchmarks, tests)."""
    from swarm_fmu_fmus.compiled_pyx import ALL
    with _LOCK:
        _SHIPPED_FMUS.clear()
        _SHIPPED_SCENARIOS.clear()
        for ext in ALL:
            ext.shipped = None
        shutil.rmtree(worker_cache_root() / "fmus", ignore_errors=True)
        shutil.rmtree(worker_cache_root() / "compiled", ignore_errors=True)
