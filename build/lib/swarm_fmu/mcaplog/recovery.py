"""Write-error recovery of the MCAP log: the hidden .part file a recorder writes, the error
that says what failed and what was kept, cutting a .part back to its last complete chunk and
finishing it there, and the .part files that killed runs left behind.

Chunks end at step boundaries and the .part is written unbuffered (:class:`PartFile`), so after
every chunk the file is a valid MCAP prefix. :func:`snapshot` notes the mcap Writer's state at
such a point; after a write error :func:`salvage` truncates the file back to it, restores the
Writer (:func:`restore`), finishes the log with status "failed" and renames it to
``<stem>.failed.mcap`` where the disk still allows it. A .part left by a run that was killed
(SIGKILL, power loss) is recognised by the next recorder for the same path (the live one holds
an flock on it): :func:`clean_stale_parts`.
"""
import copy
import errno as _errno
import os
import secrets
from pathlib import Path

_write = os.write          #: the one call that writes log bytes (tests inject faults here)


class McapWriteError(OSError):
    """The log could not be written (ENOSPC, EIO, EROFS, EPERM ...): what failed, at what
    simulation time, and what is left on disk.

    ``path``: the log's final path; ``file``: the file the operation failed on; ``doing``:
    "creating", "writing", "finishing" or "renaming"; ``t_ns``: the step being written (None
    before the first); ``kept``: the file left (``<stem>.failed.mcap``, or a .part that could
    be neither renamed nor removed), None if nothing is; ``finalized``: whether ``kept`` is a
    complete MCAP (summary and indexes); ``steps_kept`` / ``t_kept_ns``: what it holds."""

    def __init__(self, cause: OSError, path, file, doing, t_ns=None):
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.path, self.file, self.doing, self.t_ns = Path(path), Path(file), doing, t_ns
        self.kept, self.finalized, self.steps_kept, self.t_kept_ns = None, False, 0, None

    def __str__(self):
        return f"{self.doing} {self.file}: {self.strerror}"

    @property
    def reason(self) -> str:
        """e.g. 'No space left on device (ENOSPC)'."""
        name = _errno.errorcode.get(self.errno or 0)
        return f"{self.strerror} ({name})" if name else str(self.strerror)


def part_pattern(path: Path) -> str:
    """The glob of the hidden temporary files of ``path`` (next to it)."""
    return f".{Path(path).name}.*.part"


def _lock(fd) -> bool:
    """An exclusive, non-blocking flock on fd: held by a live recorder on its .part."""
    try:
        import fcntl
    except ImportError:          # pragma: no cover - not POSIX: no liveness check
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False


def create_part(path: Path):
    """Create a new, unique hidden temporary file next to path (with the umask), locked."""
    while True:
        part = path.with_name(f".{path.name}.{secrets.token_hex(4)}.part")
        try:
            fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
        except FileExistsError:
            continue
        _lock(fd)
        return part, PartFile(fd)


def probe_path(path) -> None:
    """Raise OSError unless a recorder could write ``path``: its folder (or the nearest existing
    ancestor) is a folder where a file of the .part's name can be created (tried, then removed:
    catches /proc, read-only and immutable folders, names too long), and ``path`` is not a
    folder or other non-regular file. Creates nothing that stays."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(_errno.EISDIR, "it is a folder, not a file", str(path))
    if path.exists() and not path.is_file():
        raise OSError(_errno.EINVAL, "it exists and is not a regular file", str(path))
    folder = path.parent
    while not folder.exists():
        if folder.is_symlink():      # a dangling link: mkdir would fail
            raise FileNotFoundError(_errno.ENOENT, "a folder of it is a dangling symbolic link", str(folder))
        folder = folder.parent
    if not folder.is_dir():
        raise NotADirectoryError(_errno.ENOTDIR, "a part of it is a file, not a folder", str(folder))
    name = path.name if folder == path.parent else path.relative_to(folder).parts[0]
    part = folder / f".{name}.{secrets.token_hex(4)}.part"
    if folder != path.parent:                        # the folders are made: probe the first one
        part = folder / f".{name}.{secrets.token_hex(4)}.probe"
    try:
        fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)   # the .part's name length
    except OSError as e:
        if e.errno == _errno.ENAMETOOLONG:
            raise OSError(e.errno, f"the name is too long (its temporary file, {part.name[:12]}...,"
                                   f" has {len(part.name.encode())} bytes)", str(folder)) from None
        raise OSError(e.errno, f"cannot create a file in {folder}: {e.strerror}", str(folder)) from None
    try:
        os.close(fd)
    finally:
        os.unlink(part)


def is_finished_mcap(part: Path) -> bool:
    """Whether ``part`` ends with the MCAP magic after a footer (a complete log)."""
    try:
        with open(part, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            if fh.tell() < 8 + 29 + 8:
                return False
            fh.seek(-8, os.SEEK_END)
            return fh.read(8) == b"\x89MCAP0\r\n"
    except OSError:
        return False


def clean_stale_parts(path) -> list[tuple[Path, Path | None, int]]:
    """Deal with the .part files of ``path`` that no live recorder holds (left by a run that
    was killed, or that could not rename its log): a complete log is recovered as
    ``<stem>.recovered.mcap``; an unfinished one is removed. Returns (part, recovered-as or
    None if removed, size in bytes) for each; a .part that cannot be touched is left alone."""
    path = Path(path)
    done = []
    try:
        candidates = sorted(path.parent.glob(part_pattern(path)))
    except OSError:
        return done
    for part in candidates:
        try:
            fd = os.open(part, os.O_RDONLY)
        except OSError:
            continue
        try:
            if not _lock(fd):
                continue                      # a live recorder's
            size = os.fstat(fd).st_size
            if is_finished_mcap(part):
                target = path.with_name(f"{path.stem}.recovered.mcap")
                os.replace(part, target)
                done.append((part, target, size))
            else:
                os.unlink(part)
                done.append((part, None, size))
        except OSError:
            continue
        finally:
            os.close(fd)
    return done


class PartFile:
    """The .part file, unbuffered: each write() of mcap's Writer is a group of whole records,
    so ``pos`` after a successful write is a record boundary to cut back to."""

    def __init__(self, fd):
        self.fd, self.pos, self.closed = fd, 0, False

    def write(self, data):
        view = memoryview(data)
        while view:
            n = _write(self.fd, view)
            self.pos += n
            view = view[n:]
        return len(data)

    def tell(self):
        return self.pos

    def flush(self):
        pass

    def fileno(self):
        return self.fd

    def truncate(self, pos):
        os.ftruncate(self.fd, pos)
        os.lseek(self.fd, pos, os.SEEK_SET)
        self.pos = pos

    def close(self):
        if not self.closed:
            self.closed = True
            os.close(self.fd)


#: the mcap Writer's (1.6.0) state that a cut-back must restore (name-mangled private fields)
_LISTS = ("chunk_indices", "metadata_indexes", "attachment_indexes", "summary_offsets")


def snapshot(w):
    """The Writer's state after a complete chunk, to restore after a write error; None if this
    mcap version keeps it elsewhere (then a write error leaves the log unfinished)."""
    try:
        return ({n: len(getattr(w, f"_Writer__{n}")) for n in _LISTS},
                _copy_statistics(w._Writer__statistics), w._Writer__data_section_crc)
    except AttributeError:       # pragma: no cover - another mcap version
        return None


def _copy_statistics(stats):
    """A copy of mcap's Statistics that shares nothing mutable with it: its fields are ints and
    a dict of ints (channel_message_counts), so a copy of each container is a deep copy (at a
    tenth of copy.deepcopy's cost: it is taken at every chunk's end)."""
    out = copy.copy(stats)
    for name, value in vars(stats).items():
        if isinstance(value, (dict, list)):
            setattr(out, name, copy.copy(value))
    return out


def restore(w, state):
    lengths, stats, crc = state
    for n, k in lengths.items():
        del getattr(w, f"_Writer__{n}")[k:]
    w._Writer__statistics = _copy_statistics(stats)
    w._Writer__data_section_crc = crc
    w._Writer__record_builder.end()          # drop whatever was being written
    if w._Writer__chunk_builder is not None:
        w._Writer__chunk_builder.reset()      # and the chunk that did not make it


def salvage(err, file: PartFile, writer, good, part: Path, target: Path, info: dict, status_name: str):
    """After the write error `err` (a McapWriteError): cut `file` back to `good` = (offset,
    steps, last t, snapshot) of its last complete chunk, finish it there with the status
    metadata `info` (record `status_name`), rename `part` to `target`; sets err.kept,
    finalized, steps_kept, t_kept_ns. Where the disk allows less, the cut file is kept
    unfinished (readable by a linear scan), or removed, or (if it cannot be) named."""
    pos, steps, last_t, state = good
    err.steps_kept, err.t_kept_ns = steps, last_t
    try:
        file.truncate(pos)
        if state is not None:
            restore(writer, state)
            writer.add_metadata(status_name, info)
            writer.finish()
            os.fsync(file.fileno())
            err.finalized = True
    except OSError:
        try:
            file.truncate(pos)        # no room for the summary: whole records only
        except OSError:
            pass
    file.close()
    try:
        os.replace(part, target)
        fsync_dir(target.parent)
        err.kept = target
    except OSError:
        err.kept = part if err.finalized else remove(part)


def remove(part: Path):
    """Remove a .part (the log could not be kept); None, or the .part if that fails too."""
    try:
        os.unlink(part)
        return None
    except FileNotFoundError:
        return None
    except OSError:
        return part


def fsync_dir(folder: Path):
    if os.name != "posix":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
