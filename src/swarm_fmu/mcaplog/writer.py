"""McapRecorder: the swarm-fmu MCAP sink (format: docs/mcap-format.md).

Speed: each step is rendered with one pre-built %-template covering all of the step's
messages (one line each), so the per-message cost is float formatting (repr, exact) plus
``mcap.writer.Writer.add_message``. benchmarks/bench_mcap.py measures it.

Atomic output: messages go to a hidden ``.<name>.<random>.part`` file next to ``path``; close()
finishes the MCAP and renames it onto ``path`` (status "ok") or onto ``<stem>.failed.mcap`` /
``<stem>.interrupted.mcap`` (never touching ``path``).

Write errors (disk full, I/O error, a folder made read-only or immutable): chunks end at step
boundaries and the file is written unbuffered, so after every chunk the file is a valid prefix;
on an error the .part is cut back to the last complete chunk and finished there as
``<stem>.failed.mcap`` (where the disk still allows it), and :class:`McapWriteError` says what
was kept. A .part left by a run that was killed (SIGKILL, power loss) is recognised by the next
recorder for the same path (the live one holds an flock on it): :func:`clean_stale_parts`.
"""
import copy
import errno as _errno
import json
import operator
import os
import secrets
from pathlib import Path

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

from .. import __version__
from . import schemas as S
from .tf import layout, mrp_to_quat_xyzw

STATUSES = ("ok", "failed", "interrupted")
METADATA_NAME = "swarm_fmu"
STATUS_METADATA_NAME = "swarm_fmu_status"

_NS = 1_000_000_000


class _Null:
    """Formats as JSON null under %r: stands in for a non-finite float."""

    def __repr__(self):
        return "null"


_NULL = _Null()


def _vec3(name: str) -> dict:
    return {"type": "array", "items": {"type": ["number", "null"]}, "minItems": 3, "maxItems": 3,
            "description": name}


def _numf(name: str) -> dict:
    return {"type": ["number", "null"], "description": name}


def _jstr(text: str) -> str:
    """A JSON string literal, escaped for use inside a %-template."""
    return json.dumps(text).replace("%", "%%")


def _state_template() -> str:
    vec = "[%r,%r,%r]"
    return ('{"sigma_BN":' + vec + ',"omega_BN_B":' + vec + ',"sigma_BR":' + vec
            + ',"omega_BR_B":' + vec + ',"theta_err_deg":%r,"torque_cmd_B":' + vec
            + ',"torque_B":' + vec + ',"s":' + vec + '}')


def _tf_template(child: str, xyz) -> str:
    x, y, z = (repr(float(v)) for v in xyz)
    return ('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"world","child_frame_id":'
            + _jstr(child) + ',"translation":{"x":' + x + ',"y":' + y + ',"z":' + z
            + '},"rotation":{"x":%r,"y":%r,"z":%r,"w":%r}}')


def _check_names(satellites, links):
    sats = tuple(satellites)
    problems = []
    if not sats:
        problems.append("satellites: at least one satellite is needed")
    for name in sats:
        if not isinstance(name, str) or not name or "/" in name:
            problems.append(f"satellite name {name!r}: must be a non-empty string without '/'")
        elif name in ("world", "reference"):
            problems.append(f"satellite name {name!r}: reserved for a /tf frame")
    if len(set(sats)) != len(sats):
        problems.append(f"satellite names must be unique: {list(sats)}")
    lks = tuple((a, b) for a, b in links)
    for a, b in lks:
        if a not in sats or b not in sats or a == b:
            problems.append(f"link {a!r} -> {b!r}: both ends must be distinct known satellites")
    if len(set(lks)) != len(lks):
        problems.append("links must be unique")
    if problems:
        raise ValueError("McapRecorder: " + "; ".join(problems))
    return sats, lks


def _check_metadata(metadata) -> dict[str, str]:
    out = {}
    for k, v in dict(metadata or {}).items():
        if not isinstance(k, str):
            raise TypeError(f"metadata key {k!r} is not a string")
        out[k] = v if isinstance(v, str) else str(v)
    return out


def _check_attachments(attachments) -> list[tuple[str, bytes, str]]:
    out = []
    for name, data, media_type in attachments or ():
        if isinstance(data, str):
            data = data.encode()
        out.append((str(name), bytes(data), str(media_type)))
    return out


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


def _create_part(path: Path):
    """Create a new, unique hidden temporary file next to path (with the umask), locked."""
    while True:
        part = path.with_name(f".{path.name}.{secrets.token_hex(4)}.part")
        try:
            fd = os.open(part, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
        except FileExistsError:
            continue
        _lock(fd)
        return part, _PartFile(fd)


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


def _is_finished_mcap(part: Path) -> bool:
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
            if _is_finished_mcap(part):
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


class _PartFile:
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


def _state(w):
    """The Writer's state after a complete chunk, to restore after a write error; None if this
    mcap version keeps it elsewhere (then a write error leaves the log unfinished)."""
    try:
        return ({n: len(getattr(w, f"_Writer__{n}")) for n in _LISTS},
                copy.deepcopy(w._Writer__statistics), w._Writer__data_section_crc)
    except AttributeError:       # pragma: no cover - another mcap version
        return None


def _restore(w, state):
    lengths, stats, crc = state
    for n, k in lengths.items():
        del getattr(w, f"_Writer__{n}")[k:]
    w._Writer__statistics = copy.deepcopy(stats)
    w._Writer__data_section_crc = crc
    w._Writer__record_builder.end()          # drop whatever was being written
    if w._Writer__chunk_builder is not None:
        w._Writer__chunk_builder.reset()      # and the chunk that did not make it


class McapRecorder:
    """Writes one simulation run to an MCAP file, atomically.

    :param path: final file (conventionally ``*.mcap``); its folder is created if missing.
    :param satellites: satellite names, in swarm order (topics ``/sat/<name>/state``).
    :param links: directed links ``(from, to)``, topics ``/link/<from>/<to>``.
    :param metadata: written as the metadata record ``swarm_fmu`` (values converted with str()).
    :param attachments: ``(name, data, media_type)``, e.g. ``("scenario.yaml", b"...",
        "application/yaml")``.
    :param tf_spacing_m: distance in metres between satellite frames on /tf (reference at the
        origin, satellite k at ``((k+1) spacing, 0, 0)``).
    :param chunk_size: uncompressed bytes per zstd chunk.
    """

    def __init__(self, path, satellites, links=(), metadata=None, attachments=(),
                 tf_spacing_m: float = 3.0, *, chunk_size: int = 1 << 20, components=(), pairs=None):
        sats, lks = _check_names(satellites, links)
        #: extra components' outputs: ((topic, ((field, size), ...)), ...), written by write_step(extras=)
        self._components = tuple((str(t), tuple((str(b), int(n)) for b, n in fields)) for t, fields in components)
        self._n_extra = sum(n for _, fields in self._components for _, n in fields)
        meta = _check_metadata(metadata)
        atts = _check_attachments(attachments)
        self._path = Path(path)
        self._satellites = sats
        self._links = lks
        every = tuple(f"{sats[i]}-{sats[j]}" for i in range(len(sats)) for j in range(i + 1, len(sats)))
        #: the pairs /pairs carries (scenario output.pairs): default all, else a subset in pair order
        want = None if pairs is None else set(pairs)
        self._pair_names = every if want is None else tuple(p for p in every if p in want)
        if want is not None and len(self._pair_names) != len(want):
            raise ValueError(f"pairs: not pairs '<i>-<j>' (i < j) of these satellites: "
                             f"{sorted(want - set(self._pair_names))[:5]}")
        self._n = len(sats)
        self._spacing = float(tf_spacing_m)
        if not self._spacing > 0.0 or self._spacing == float("inf"):
            raise ValueError(f"tf_spacing_m must be a positive finite distance, not {tf_spacing_m!r}")
        self._closed = False
        self._final = None
        self._steps = 0
        self._last_t = None

        self._error = None       #: the McapWriteError that stopped writing, if any
        #: (part's offset, steps, last t, Writer state) after the last complete chunk
        self._good = None
        self._chunk_size = int(chunk_size)
        self._pending = 0        #: bytes added since the last chunk (approximately, as mcap counts)

        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            #: .part files left by killed runs into this path, dealt with: (part, recovered as, size)
            self.stale_parts = clean_stale_parts(self._path)
            self._part, self._file = _create_part(self._path)
        except OSError as e:
            raise McapWriteError(e, self._path, e.filename or self._path, "creating") from None
        try:
            # chunks are ended here, at step boundaries (write_step), never inside a step
            self._writer = w = Writer(self._file, chunk_size=1 << 62,
                                      compression=CompressionType.ZSTD,
                                      index_types=IndexType.ALL, enable_data_crcs=True)
            w.start(profile="", library=f"swarm-fmu/{__version__}; {LIBRARY_IDENTIFIER}")
            self._register()
            w.add_metadata(METADATA_NAME, meta)
            for name, data, media_type in atts:
                w.add_attachment(create_time=0, log_time=0, name=name,
                                 media_type=media_type, data=data)
            # a run that dies early still leaves its header and metadata (the file is unbuffered)
        except BaseException as e:
            self._file.close()
            try:
                self._part.unlink(missing_ok=True)
            except OSError:
                pass
            if isinstance(e, OSError):
                raise McapWriteError(e, self._path, self._part, "writing") from None
            raise
        self._mark()
        self._add = w.add_message

    def _register(self):
        w = self._writer
        enc, msg = S.SCHEMA_ENCODING, S.MESSAGE_ENCODING
        sid_state = w.register_schema(S.STATE_SCHEMA_NAME, enc, S.encode(S.STATE_SCHEMA))
        sid_ref = w.register_schema(S.REFERENCE_SCHEMA_NAME, enc, S.encode(S.REFERENCE_SCHEMA))
        sid_pairs = w.register_schema(S.PAIRS_SCHEMA_NAME, enc, S.encode(S.pairs_schema(self._pair_names)))
        sid_link = w.register_schema(S.LINK_SCHEMA_NAME, enc, S.encode(S.LINK_SCHEMA))
        sid_tf = w.register_schema(S.TF_SCHEMA_NAME, enc, S.encode(S.TF_SCHEMA))

        cids, parts = [], []
        for name in self._satellites:
            cids.append(w.register_channel(f"/sat/{name}/state", msg, sid_state))
            parts.append(_state_template())
        cids.append(w.register_channel("/reference", msg, sid_ref))
        parts.append('{"sigma_RN":[%r,%r,%r],"omega_RN_R":[%r,%r,%r]}')
        cids.append(w.register_channel("/pairs", msg, sid_pairs))
        parts.append('{"theta_ij_deg":{' + ",".join(_jstr(p) + ":%r" for p in self._pair_names) + "}}")
        for a, b in self._links:
            cids.append(w.register_channel(f"/link/{a}/{b}", msg, sid_link))
            parts.append('{"delay_s":%r,"weight":%r,"active":%s,"clamped":%s,"lost":%s,"held":%s}')
        tf_cid = w.register_channel("/tf", msg, sid_tf)
        xyz = layout(self._n, self._spacing)
        for name, pos in zip(self._satellites, xyz):
            cids.append(tf_cid)
            parts.append(_tf_template(name, pos))
        cids.append(tf_cid)
        parts.append(_tf_template("reference", (0.0, 0.0, 0.0)))
        for topic, fields in self._components:   # extra components (e.g. /sat/sat1/wheels)
            props = {b: (_vec3 if n == 3 else _numf)(b) for b, n in fields}
            sid = w.register_schema(f"swarm_fmu.Component{topic.replace('/', '.')}", enc,
                                    S.encode({"title": topic, "type": "object", "properties": props}))
            cids.append(w.register_channel(topic, msg, sid))
            parts.append("{" + ",".join(_jstr(b) + ":" + ("[" + ",".join(["%r"] * n) + "]" if n > 1 else "%r")
                                        for b, n in fields) + "}")
        # One template for the whole step; JSON text never holds a raw newline.
        self._template = "\n".join(parts)
        self._overhead = 30 * len(cids)       # a Message record's header (mcap's ChunkBuilder.count)
        self._sigma_offsets = tuple(range(0, 22 * self._n + 1, 22))  # 22 floats per state
        self._cids = tuple(cids)

    # -- public ---------------------------------------------------------------------------

    @property
    def path(self) -> Path:
        """The final path for status "ok"."""
        return self._path

    @property
    def part_path(self) -> Path:
        """The hidden temporary file written while the recorder is open."""
        return self._part

    @property
    def satellites(self) -> tuple[str, ...]:
        return self._satellites

    @property
    def links(self) -> tuple[tuple[str, str], ...]:
        return self._links

    @property
    def pair_names(self) -> tuple[str, ...]:
        """Pair names "<i>-<j>", i < j in satellite order: the order of write_step's pairs."""
        return self._pair_names

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def steps(self) -> int:
        """Steps written so far."""
        return self._steps

    def write_step(self, t_ns, states, reference, pairs, links, extras=()):
        """Log one time: state, reference, pairs, link and /tf messages, all at t_ns.

        :param t_ns: simulation time, integer nanoseconds, >= 0, non-decreasing.
        :param states: per satellite (in order): (sigma_BN, omega_BN_B [rad/s], sigma_BR,
            omega_BR_B [rad/s], theta_err_deg [deg], torque_cmd_B [N m], torque_B [N m], s),
            each vector 3 floats.
        :param reference: (sigma_RN, omega_RN_R [rad/s]).
        :param pairs: theta_ij_deg [deg] per pair, aligned with ``pair_names``.
        :param links: per link (aligned with ``links``): (delay_s [s], weight, active, clamped)
            or (delay_s, weight, active, clamped, lost, held); lost and held default to false.
        """
        if self._closed:
            raise RuntimeError("McapRecorder is closed")
        t = operator.index(t_ns)
        if t < 0 or (self._last_t is not None and t < self._last_t):
            raise ValueError(f"t_ns={t}: must be >= 0 and non-decreasing (last {self._last_t})")
        if len(states) != self._n or len(pairs) != len(self._pair_names) or len(links) != len(self._links):
            raise ValueError(f"write_step: expected {self._n} states, {len(self._pair_names)} pairs, "
                             f"{len(self._links)} links; got {len(states)}, {len(pairs)}, {len(links)}")
        f = []
        ext = f.extend
        for sig, om, sbr, obr, th, tc, tq, s in states:
            if not (len(sig) == len(om) == len(sbr) == len(obr) == len(tc) == len(tq) == len(s) == 3):
                raise ValueError("write_step: every state vector must have 3 components")
            ext(sig)
            ext(om)
            ext(sbr)
            ext(obr)
            f.append(th)
            ext(tc)
            ext(tq)
            ext(s)
        s_rn, w_rn = reference
        if len(s_rn) != 3 or len(w_rn) != 3:
            raise ValueError("write_step: reference vectors must have 3 components")
        ext(s_rn)
        ext(w_rn)
        ext(pairs)
        f = list(map(float, f))  # ints, numpy scalars -> float: exact, repr-able

        lk = []
        for link in links:
            d, w, active, clamped, *faults = link
            lost, held = faults if faults else (False, False)
            lk += (float(d), float(w), "true" if active else "false", "true" if clamped else "false",
                   "true" if lost else "false", "true" if held else "false")

        sec, nsec = divmod(t, _NS)
        tfa = []
        for b in self._sigma_offsets:  # sigma_BN of each satellite in f, then sigma_RN
            tfa.append(sec)
            tfa.append(nsec)
            tfa += mrp_to_quat_xyzw(f[b], f[b + 1], f[b + 2])

        ex = list(map(float, extras))
        if len(ex) != self._n_extra:
            raise ValueError(f"write_step: expected {self._n_extra} component values, got {len(ex)}")
        args = f + lk + tfa + ex
        total = sum(f) + sum(tfa) + sum(lk[0::6]) + sum(lk[1::6]) + sum(ex)
        if total - total != 0.0:  # some value is nan/inf (or the sum overflowed): nulls
            args = [_NULL if type(x) is float and x - x != 0.0 else x for x in args]
        data = (self._template % tuple(args)).encode()

        if self._error is not None:
            raise self._error
        add, seq = self._add, self._steps & 0xFFFFFFFF
        for cid, msg in zip(self._cids, data.split(b"\n")):
            add(cid, t, msg, t, seq)
        self._steps += 1
        self._last_t = t
        self._pending += len(data) + self._overhead
        if self._pending > self._chunk_size:
            try:
                self._writer.flush()             # one chunk, ending with this step
            except OSError as e:
                self._error = McapWriteError(e, self._path, self._part, "writing", t)
                raise self._error from None
            self._mark()

    def _mark(self):
        """Note the state after a complete chunk (the point a write error cuts back to)."""
        self._pending = 0
        self._good = (self._file.pos, self._steps, self._last_t, _state(self._writer))

    def close(self, status: str = "ok", message: str | None = None) -> Path:
        """Finish the MCAP and move it to its final name; returns that path.

        "ok" -> ``path`` (replacing an older file only now); "failed" / "interrupted" ->
        ``<stem>.<status>.mcap`` next to ``path``. Every closed file carries a metadata record
        ``swarm_fmu_status`` {status, steps, [message]}. Closing twice returns the same path.

        Raises :class:`McapWriteError` if the log could not be written (now or in an earlier
        write_step): the file is then cut back to its last complete chunk and finished as
        ``<stem>.failed.mcap`` where the disk allows it (the error's ``kept`` and ``finalized``).
        """
        if self._closed:
            return self._final
        if status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, not {status!r}")
        self._closed = True
        if self._error is None:
            info = self._status_info(status, message, self._steps, self._last_t)
            try:
                self._writer.add_metadata(STATUS_METADATA_NAME, info)
                self._writer.finish()
                os.fsync(self._file.fileno())
            except OSError as e:
                self._error = McapWriteError(e, self._path, self._part, "finishing", self._last_t)
        if self._error is not None:
            self._salvage(message)               # raises the McapWriteError, saying what is kept
        self._file.close()
        target = self._target(status)
        try:
            os.replace(self._part, target)
        except OSError as e:
            self._error = err = McapWriteError(e, self._path, self._part, "renaming", self._last_t)
            err.finalized, err.steps_kept, err.t_kept_ns = True, self._steps, self._last_t
            err.kept = self._part        # complete: kept (the next recorder recovers it)
            raise err from None
        _fsync_dir(target.parent)
        self._final = target
        return target

    def _target(self, status):
        return self._path if status == "ok" else self._path.with_name(f"{self._path.stem}.{status}.mcap")

    @staticmethod
    def _status_info(status, message, steps, last_t):
        info = {"status": status, "steps": str(steps)}
        if last_t is not None:
            info["t_last_ns"] = str(last_t)
        if message is not None:
            info["message"] = str(message)
        return info

    def _remove_part(self):
        """Remove the .part (the log could not be kept); None, or the .part if that fails too."""
        try:
            os.unlink(self._part)
            return None
        except FileNotFoundError:
            return None
        except OSError:
            return self._part

    def _salvage(self, message):
        """After a write error: cut the .part back to its last complete chunk, finish it there
        with status "failed", rename it to <stem>.failed.mcap; raise the McapWriteError, which
        says what was kept. Where the disk allows less, the cut file is kept unfinished
        (readable by a linear scan), or removed, or (if it cannot be) named."""
        err = self._error
        pos, steps, last_t, state = self._good
        why = f"{err.doing} the log failed" + (f" at t_ns = {err.t_ns}" if err.t_ns is not None else "") \
            + f": {err.reason}"
        also = message if message and message != str(err) else None
        info = self._status_info("failed", f"{also}; {why}" if also else why, steps, last_t)
        err.steps_kept, err.t_kept_ns = steps, last_t
        try:
            self._file.truncate(pos)
            if state is not None:
                w = self._writer
                _restore(w, state)
                w.add_metadata(STATUS_METADATA_NAME, info)
                w.finish()
                os.fsync(self._file.fileno())
                err.finalized = True
        except OSError:
            try:
                self._file.truncate(pos)        # no room for the summary: whole records only
            except OSError:
                pass
        self._file.close()
        target = self._target("failed")
        try:
            os.replace(self._part, target)
            _fsync_dir(target.parent)
            err.kept = self._final = target
        except OSError:
            err.kept = self._part if err.finalized else self._remove_part()
        raise err

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None:
            self.close("ok")
            return False
        status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
        try:
            self.close(status, message=f"{exc_type.__name__}: {exc}")
        except Exception as close_error:  # keep the original exception the one that propagates
            exc.add_note(f"McapRecorder.close({status!r}) also failed: {close_error!r}")
        return False


def _fsync_dir(folder: Path):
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
