"""The runner's two Cython modules, compiled once per machine beside the compiled core, with the
same compiler flags: the MCAP log's step encoder (swarm_fmu/mcaplog/stepc.pyx, ``LOG``) and the
network's coordination rows (swarm_fmu/network/rowsc.pyx, ``ROWS``).

Each goes into ``<cache>/<folder>/<key>/`` (key: its .pyx, this file, the core's flags, Cython's
version, the interpreter's ABI); ``path()`` is its extension module there, or None where it was
not built. Who uses it loads it from that path (McapRecorder(stepc=...); the runner's
``network.rows.use_compiled``); without it the same work is done in Python by the module the
.pyx names as its oracle: the same bytes and floats, slower. $SWARM_FMU_PURE_CORE=1 turns both
off with the compiled core.
"""
import importlib
import sys
import sysconfig
from pathlib import Path

from . import compiled_core


class Pyx:
    """One .pyx module of a package: ``name`` in ``package``, cached under ``folder``; ``what``
    names it in a notice, ``fallback`` says what runs instead."""

    def __init__(self, name: str, package: str, folder: str, what: str, fallback: str):
        self.name, self.package, self.folder, self.what, self.fallback = name, package, folder, what, fallback
        self.notified = False
        #: the client's build of it, shipped to this Dask worker (runner.sweep.ship), or None
        self.shipped: Path | None = None

    def source(self) -> Path:
        pkg = importlib.import_module(self.package)
        return Path(pkg.__file__).resolve().parent / f"{self.name}.pyx"

    def key(self) -> str:
        """What the compiled module depends on; 'pure' if it is not to be compiled (or its source
        is not installed)."""
        if compiled_core.pure_requested() or compiled_core._cython_version() is None or not self.source().is_file():
            return "pure"
        return compiled_core.source_key([self.source(), Path(__file__)], f" {compiled_core.cflags()}")

    def notice(self, why: str):
        if not self.notified:
            print(f"swarm-fmu: {why}: {self.fallback}", file=sys.stderr)
            self.notified = True

    def _dir(self, cache, k) -> Path:
        from .build import cache_root
        return Path(cache or cache_root()) / self.folder / k

    def fits(self) -> str | None:
        """What a build of this module must have been made for to load here: the interpreter's
        ABI and version, and the .pyx (its sha256); None if its source is not installed."""
        if not self.source().is_file():
            return None
        import hashlib
        return (f"{sysconfig.get_config_var('EXT_SUFFIX')} {sys.version_info[0]}.{sys.version_info[1]} "
                f"{hashlib.sha256(self.source().read_bytes()).hexdigest()[:16]}")

    def path(self, cache=None) -> Path | None:
        """The compiled extension module: the one shipped to this worker, else the build cache's
        if it is built (never builds), else None."""
        if compiled_core.pure_requested():
            return None
        if self.shipped is not None and self.shipped.is_file():
            return self.shipped
        k = self.key()
        if k == "pure":
            return None
        f = self._dir(cache, k) / f"{self.name}{sysconfig.get_config_var('EXT_SUFFIX')}"
        return f if (f.parent / compiled_core.OK_FILE).is_file() and f.is_file() else None

    def is_built(self, cache=None) -> bool:
        return self.key() == "pure" or self.path(cache) is not None

    def build(self, cache=None) -> Path | None:
        """The extension module, compiled now if it is not in the cache; None (with a one-line
        notice, unless $SWARM_FMU_PURE_CORE asked for it) where it cannot be."""
        k = self.key()
        if k == "pure":
            if not compiled_core.pure_requested():
                self.notice("Cython is not installed")
            return None
        folder = compiled_core.cached_build(self._dir(cache, k), k, self.what, self.source().parent, (self.name,),
                                            ".pyx", keep_py=False, notice=self.notice)
        return None if folder is None else self.path(cache)


LOG = Pyx("stepc", "swarm_fmu.mcaplog", "logstep", "the log's encoder",
          "writing the MCAP log in Python (slower, the same bytes)")
ROWS = Pyx("rowsc", "swarm_fmu.network", "rows", "the network's rows",
           "computing the network's rows in Python (slower, the same floats)")
ALL = (LOG, ROWS)
