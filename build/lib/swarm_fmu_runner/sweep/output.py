"""Where a sweep's files go, decided on the client before anything is sent: a local folder
(made absolute here) or an fsspec URL (``memory://...``, ``file:///...``, ``s3://...``).

Every file is written atomically: into a hidden ``.<name>.<random>.part`` next to it, checked
(size and sha256, when they are known), then renamed; on an object store without renames the
object is put whole, which is atomic there. A reader never sees half a file.
"""
from __future__ import annotations

import hashlib
import os
import secrets
from pathlib import Path

CHUNK = 1 << 20            #: bytes per read when hashing or copying a file


class LogMismatch(OSError):
    """The bytes that arrived are not the log the worker wrote (size or sha256 differ)."""


def is_url(where) -> bool:
    return isinstance(where, str) and "://" in where


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(CHUNK), b""):
            h.update(block)
    return h.hexdigest()


def file_chunks(path, size=CHUNK):
    with open(path, "rb") as fh:
        yield from iter(lambda: fh.read(size), b"")


def _check(name, got_size, got_sha, size, sha256):
    if size is not None and got_size != size:
        raise LogMismatch(f"{name}: {got_size} bytes arrived, the worker wrote {size}")
    if sha256 is not None and got_sha != sha256:
        raise LogMismatch(f"{name}: sha256 {got_sha[:12]}... arrived, the worker wrote {sha256[:12]}...")


class LocalOutput:
    """A folder on the client's file system."""

    url = None

    def __init__(self, root):
        self.root = Path(root).expanduser().resolve()

    def __str__(self):
        return str(self.root)

    def where(self, name: str) -> str:
        return str(self.root / name)

    def mkdir(self):
        self.root.mkdir(parents=True, exist_ok=True)

    def size(self, name: str):
        try:
            return (self.root / name).stat().st_size
        except (FileNotFoundError, NotADirectoryError):
            return None

    def sha256(self, name: str) -> str:
        return sha256_file(self.root / name)

    def unlink(self, name: str):
        (self.root / name).unlink(missing_ok=True)

    def receive(self, name: str, chunks, size=None, sha256=None):
        """Write the byte chunks as ``name``, atomically; LogMismatch if they are not the
        ``size`` bytes of sha256 ``sha256`` (then nothing is left behind)."""
        self.mkdir()
        part = self.root / f".{name}.{secrets.token_hex(4)}.part"
        h, n = hashlib.sha256(), 0
        try:
            with open(part, "wb") as fh:
                for block in chunks:
                    fh.write(block)
                    h.update(block)
                    n += len(block)
            _check(name, n, h.hexdigest(), size, sha256)
            os.replace(part, self.root / name)
        finally:
            part.unlink(missing_ok=True)

    def write_bytes(self, name: str, data: bytes):
        self.receive(name, [data])

    def put_file(self, local, name: str, size=None, sha256=None):
        self.receive(name, file_chunks(local), size, sha256)

    def clean_parts(self, pattern=".run-*.part"):
        if self.root.is_dir():
            for part in self.root.glob(pattern):
                part.unlink(missing_ok=True)

    def names(self, pattern: str) -> list[str]:
        return sorted(p.name for p in self.root.glob(pattern)) if self.root.is_dir() else []


class FsspecOutput:
    """A folder behind an fsspec URL; the workers write their logs there directly."""

    RENAMES = {"file", "local", "memory"}     #: protocols with a cheap, atomic rename

    def __init__(self, url: str):
        import fsspec
        self.fs, root = fsspec.core.url_to_fs(url)
        protocol = self.fs.protocol if isinstance(self.fs.protocol, str) else self.fs.protocol[0]
        self.root = root.rstrip("/")
        self.protocol = protocol
        # a local path is resolved here, on the client, before any worker sees the URL
        self.url = f"{protocol}://{self.root}" if protocol in ("file", "local") else url.rstrip("/")
        self._renames = bool(set(self.fs.protocol if not isinstance(self.fs.protocol, str)
                                 else [self.fs.protocol]) & self.RENAMES)

    def __str__(self):
        return self.url

    def _p(self, name):
        return f"{self.root}/{name}"

    def where(self, name: str) -> str:
        return f"{self.url}/{name}"

    def mkdir(self):
        try:
            self.fs.makedirs(self.root, exist_ok=True)
        except (FileExistsError, NotImplementedError):
            pass

    def size(self, name: str):
        try:
            return self.fs.size(self._p(name))
        except (FileNotFoundError, OSError):
            return None

    def sha256(self, name: str) -> str:
        h = hashlib.sha256()
        with self.fs.open(self._p(name), "rb") as fh:
            for block in iter(lambda: fh.read(CHUNK), b""):
                h.update(block)
        return h.hexdigest()

    def unlink(self, name: str):
        try:
            self.fs.rm(self._p(name))
        except (FileNotFoundError, OSError):
            pass

    def _atomic(self, name, put):
        self.mkdir()
        if not self._renames:               # an object store: a put is whole or nothing
            put(self._p(name))
            return
        tmp = self._p(f".{name}.{secrets.token_hex(4)}.part")
        try:
            put(tmp)
            self.fs.mv(tmp, self._p(name))
        finally:
            try:
                if self.fs.exists(tmp):
                    self.fs.rm(tmp)
            except OSError:
                pass

    def write_bytes(self, name: str, data: bytes):
        self._atomic(name, lambda p: self.fs.pipe_file(p, data))

    def put_file(self, local, name: str, size=None, sha256=None):
        self._atomic(name, lambda p: self.fs.put_file(str(local), p))

    def receive(self, name: str, chunks, size=None, sha256=None):
        h, parts = hashlib.sha256(), []
        for block in chunks:
            h.update(block)
            parts.append(block)
        data = b"".join(parts)
        _check(name, len(data), h.hexdigest(), size, sha256)
        self.write_bytes(name, data)

    def clean_parts(self, pattern=".run-*.part"):
        for p in self._glob(pattern):
            try:
                self.fs.rm(p)
            except OSError:
                pass

    def _glob(self, pattern):
        try:
            return self.fs.glob(self._p(pattern))
        except (FileNotFoundError, OSError):
            return []

    def names(self, pattern: str) -> list[str]:
        return sorted(p.rstrip("/").rsplit("/", 1)[-1] for p in self._glob(pattern))


def output_for(where) -> LocalOutput | FsspecOutput:
    """The sweep's output for ``-o`` / ``sweep.output`` / the default (a path or a URL)."""
    return FsspecOutput(str(where)) if is_url(str(where)) else LocalOutput(where)
