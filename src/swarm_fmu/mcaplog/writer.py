"""McapRecorder: the swarm-fmu MCAP sink (format: docs/mcap-format.md).

Speed: a step's values are turned into JSON text by one orjson.dumps of them all (exact: the
shortest text that reads back as the same float; nan and inf as null), and rendered with one
pre-built %-template covering all of the step's messages (one line each: template.py); the
messages go into the open chunk as a list of pieces, joined and compressed (zstd level 1) once
when the chunk ends (chunk.py). A plant whose values are one array hands a step over as that
array's bytes and the network's link bytes (``gather`` once, then ``write_raw``: gathered.py),
the same bytes in the log. benchmarks/bench_mcap.py measures each choice against its
alternatives.

Atomic output: messages go to a hidden ``.<name>.<random>.part`` file next to ``path``; close()
finishes the MCAP and renames it onto ``path`` (status "ok") or onto ``<stem>.failed.mcap`` /
``<stem>.interrupted.mcap`` (never touching ``path``). Write errors (disk full, I/O error, a
folder made read-only or immutable) and the .part files killed runs leave: recovery.py.
"""
import operator
import os
from pathlib import Path

from orjson import dumps as _dumps
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer

from .. import __version__
from . import chunk, recovery
from .links import STATE_FLOATS, LinkColumns, check_attachments as _check_attachments, check_metadata as _check_metadata, check_names  # noqa: F401 (LinkColumns: the API)
from .recovery import McapWriteError, clean_stale_parts, part_pattern, probe_path  # noqa: F401 (the API)
from ..analysis import pair_angles_deg
from .gathered import StepGather, load_stepc, text_encoder
from .template import pieces, register
from .tf import layout
from .values import step_values

STATUSES = ("ok", "failed", "interrupted")
METADATA_NAME = "swarm_fmu"
STATUS_METADATA_NAME = "swarm_fmu_status"


def _pair_names(sats, want) -> tuple:
    """The names "<i>-<j>" (i < j) of every pair of satellites ``sats`` in pair order, or (``want``
    a set) of those of them that are in ``want``, found from its names (a ring of 256 has 32640
    pairs, of which it logs 512) with the same result as filtering all of them."""
    n = len(sats)
    if want is None:
        return tuple(f"{sats[i]}-{sats[j]}" for i in range(n) for j in range(i + 1, n))
    index = {name: i for i, name in enumerate(sats)}      # (the names are unique: check_names)
    found = set()
    for p in want:
        if type(p) is not str:
            continue
        at = p.find("-")
        while at >= 0:                          # every split of the name into two satellites' names
            i, j = index.get(p[:at], n), index.get(p[at + 1:], -1)   # (unknown: never i < j)
            if i < j:
                found.add((i, j))
            at = p.find("-", at + 1)
    return tuple(f"{sats[i]}-{sats[j]}" for i, j in sorted(found))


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
    :param zstd_level: the chunks' zstd compression level (1: as small as 3 on these messages,
        in half the time; benchmarks/bench_mcap.py).
    :param stepc: the path of the compiled step encoder (stepc.pyx, built by swarm-fmu's build:
        swarm_fmu_fmus.compiled_pyx.LOG), with which write_raw and write_step make a step's records
        in C; None, or where it cannot be loaded (one line on stderr then): in Python. The same
        bytes.
    """

    def __init__(self, path, satellites, links=(), metadata=None, attachments=(),
                 tf_spacing_m: float = 3.0, *, chunk_size: int = 1 << 20, components=(), pairs=None,
                 zstd_level: int = 1, stepc=None):
        sats, lks = check_names(satellites, links)
        #: extra components' outputs: ((topic, ((field, size), ...)), ...), written by write_step(extras=)
        self._components = tuple((str(t), tuple((str(b), int(n)) for b, n in fields)) for t, fields in components)
        self._n_extra = sum(n for _, fields in self._components for _, n in fields)
        meta = _check_metadata(metadata)
        atts = _check_attachments(attachments)
        self._path = Path(path)
        self._satellites = sats
        self._links = lks
        #: the pairs /pairs carries (scenario output.pairs): default all, else a subset in pair order
        want = None if pairs is None else set(pairs)
        self._pair_names = _pair_names(sats, want)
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
        self._pair_index = None  #: measures_pairs' (i, j), or None: write_step is given the pairs
        self._gathered = None    #: gather's StepGather, or None
        self._stepc = load_stepc(stepc)
        self._encoder = None     #: the StepGather's stepc.Encoder, or None: write_raw in Python

        self._error = None       #: the McapWriteError that stopped writing, if any
        #: (part's offset, steps, last t, Writer state) after the last complete chunk
        self._good = None
        self._chunk_size = int(chunk_size)
        self._zstd_level = int(zstd_level)
        self._pending = 0        #: bytes added since the last chunk (approximately, as mcap counts)

        try:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            #: .part files left by killed runs into this path, dealt with: (part, recovered as, size)
            self.stale_parts = clean_stale_parts(self._path)
            self._part, self._file = recovery.create_part(self._path)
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
        self._chunk = chunk.OpenChunk(w, self._cids, self._zstd_level)
        self._append, self._finish_chunk = self._chunk.append, self._chunk.finish
        #: write_step's records made in C from its values' text (None: in Python)
        self._texts = text_encoder(self._stepc, self._template, self._cids) if self._chunk.fast else None

    def _register(self):
        cids, self._template = register(self._writer, self._satellites, self._links, self._pair_names,
                                        self._components, layout(self._n, self._spacing))
        self._overhead = 30 * len(cids)       # a Message record's header (mcap's ChunkBuilder.count)
        self._sigma_offsets = tuple(range(0, STATE_FLOATS * self._n + 1, STATE_FLOATS))  # sigma_BN, then sigma_RN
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
            each vector 3 floats; or those 22 floats flat, in that order.
        :param reference: (sigma_RN, omega_RN_R [rad/s]).
        :param pairs: theta_ij_deg [deg] per pair, aligned with ``pair_names``; None after
            :meth:`measures_pairs`: computed here from the states' sigma_BN.
        :param links: per link (aligned with ``links``): (delay_s [s], weight, active, clamped)
            or (delay_s, weight, active, clamped, lost, held); lost and held default to false.
            Or :class:`LinkColumns`: the six as columns (sequences or numpy arrays) over the links.
        """
        t = self._check_time(t_ns)
        if pairs is None:
            if self._pair_index is None:
                raise ValueError("write_step: pairs=None before measures_pairs")
            pairs = pair_angles_deg([st[0:3] if len(st) == STATE_FLOATS else st[0] for st in states],
                                    self._pair_index)
        values = self._values(t, states, reference, pairs, links, extras)
        # every value as JSON text at once (orjson: the shortest text that reads back as the same
        # float, nan and inf as null), one per %s of the step's template
        text = _dumps(values)
        if self._texts is None:
            self._add(t, self._template % tuple(text[1:-1].split(b",")))
        else:                                        # the records made in C (stepc.text_encoder)
            self._add_records(t, lambda seq, base: self._texts.text_records(t, seq, text, base))

    def measures_pairs(self, pairs):
        """From now on write_step may pass ``pairs=None`` and write_raw measures them: theta_ij
        from the states' sigma_BN (analysis.pair_angles_deg) over ``pairs``, the (i, j) indexes
        of pair_names' pairs in their order (None: every pair)."""
        n, sats = self._n, self._satellites
        want = ([(i, j) for i in range(n) for j in range(i + 1, n)] if pairs is None
                else [tuple(map(operator.index, p)) for p in pairs])
        if [f"{sats[i]}-{sats[j]}" if 0 <= i < j < n else None for i, j in want] != list(self._pair_names):
            raise ValueError(f"measures_pairs: not the (i, j) of the {len(self._pair_names)} pairs /pairs carries")
        self._pair_index = want
        if self._gathered is not None:
            self.gather(*self._gathered.args)

    def gather(self, size: int, states, reference, extras=()):
        """Declare where write_raw's values are: ``size`` doubles; per satellite the indexes of
        its flat state's 22 floats (write_step's flat order), the 6 of sigma_RN and omega_RN_R,
        the extras' (gathered.StepGather). Raises ValueError for indexes that do not fit."""
        self._gathered = g = StepGather(size, states, reference, extras, self._n, len(self._links), self._n_extra,
                                        self._pair_index)
        self._encoder = (g.encoder(self._stepc, pieces(self._template), self._cids)   # (pairs: measures_pairs)
                         if self._stepc is not None and self._chunk.fast and self._pair_index is not None else None)

    def write_raw(self, t_ns, values: bytes, link_floats: bytes, link_flags: bytes):
        """write_step, the step gathered from ``values`` (native doubles, where gather() said),
        the links as Network.link_bytes gives them (delay_s then weight as 2L native doubles;
        active, clamped, lost, held as 4L bytes of 0 or 1), the pairs measured: the same bytes,
        with no Python loop over the satellites or the links (gathered.py)."""
        if type(values) is not bytes or type(link_floats) is not bytes or type(link_flags) is not bytes:
            raise TypeError("write_raw: values and links must be bytes")
        t = self._check_time(t_ns)
        if self._gathered is None or self._pair_index is None:
            raise ValueError("write_raw before " + ("gather" if self._gathered is None else "measures_pairs"))
        if self._encoder is None:
            self._add(t, self._template % self._gathered.texts(t, values, link_floats, link_flags))
            return
        self._gathered.check(values, link_floats, link_flags)
        self._add_records(t, lambda seq, base: self._encoder.records(t, seq, values, link_floats, link_flags, base))

    def _check_time(self, t_ns) -> int:
        if self._closed:
            raise RuntimeError("McapRecorder is closed")
        t = operator.index(t_ns)
        if t < 0 or (self._last_t is not None and t < self._last_t):
            raise ValueError(f"t_ns={t}: must be >= 0 and non-decreasing (last {self._last_t})")
        return t

    def _add(self, t, data):
        """A step's messages (its template rendered: one line each) into the open chunk; the
        chunk ended when it is full."""
        if self._error is not None:
            raise self._error
        self._append(t, data.split(b"\n"), self._steps & 0xFFFFFFFF)
        self._added(t, len(data))

    def _add_records(self, t, records):
        """_add for a step whose records a stepc.Encoder makes: ``records(sequence, base)`` ->
        (records, offsets, the template text's length)."""
        if self._error is not None:
            raise self._error
        ch = self._chunk
        data, offsets, size = records(self._steps & 0xFFFFFFFF, ch.begin())
        ch.add(t, data, offsets)
        self._added(t, size)

    def _added(self, t, size: int):
        """A step of ``size`` bytes of template text is in the open chunk: counted, and the chunk
        ended when it is full."""
        self._steps += 1
        self._last_t = t
        self._pending += size + self._overhead
        if self._pending > self._chunk_size:
            try:
                self._finish_chunk()             # one chunk, ending with this step
            except OSError as e:
                self._error = McapWriteError(e, self._path, self._part, "writing", t)
                raise self._error from None
            self._mark()

    def _values(self, t, states, reference, pairs, links, extras) -> list:
        """write_step's arguments checked, as the step template's values (values.step_values)."""
        return step_values(t, states, reference, pairs, links, extras, self._n, len(self._pair_names),
                           len(self._links), self._sigma_offsets, self._n_extra)

    def _mark(self):
        """Note the state after a complete chunk (the point a write error cuts back to)."""
        self._pending = 0
        self._good = (self._file.pos, self._steps, self._last_t, recovery.snapshot(self._writer))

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
                self._finish_chunk()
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
        recovery.fsync_dir(target.parent)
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

    def _salvage(self, message):
        """After a write error: the .part cut back to its last complete chunk and finished
        there as <stem>.failed.mcap (recovery.salvage); raises the McapWriteError, which says
        what was kept."""
        err = self._error
        _, steps, last_t, _ = self._good
        why = f"{err.doing} the log failed" + (f" at t_ns = {err.t_ns}" if err.t_ns is not None else "") \
            + f": {err.reason}"
        also = message if message and message != str(err) else None
        info = self._status_info("failed", f"{also}; {why}" if also else why, steps, last_t)
        recovery.salvage(err, self._file, self._writer, self._good, self._part, self._target("failed"),
                         info, STATUS_METADATA_NAME)
        if err.kept is not None and err.kept != self._part:
            self._final = err.kept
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


