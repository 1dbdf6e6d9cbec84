"""The MCAP log's step encoder compiled with Cython (swarm_fmu/mcaplog/stepc.pyx), for the
McapRecorder of swarm-run and of a sweep's runs.

Built once per machine beside the compiled core, with the same compiler flags, into
``<cache>/logstep/<key>/`` (key: the .pyx, this file, the core's flags, Cython's version, the
interpreter's ABI); ``path()`` is its extension module there, or None where it was not built.
The recorder loads it from that path (McapRecorder(stepc=...)); without it the log is written
by gathered.py and chunk.py in Python: the same bytes, slower. $SWARM_FMU_PURE_CORE=1 turns it
off with the compiled core.
"""
import sys
import sysconfig
from pathlib import Path

from . import compiled_core

NAME = "stepc"
_notified = False


def source() -> Path:
    import swarm_fmu.mcaplog
    return Path(swarm_fmu.mcaplog.__file__).resolve().parent / f"{NAME}.pyx"


def key() -> str:
    """What the compiled encoder depends on; 'pure' if it is not to be compiled (or its source is
    not installed)."""
    if compiled_core.pure_requested() or compiled_core._cython_version() is None or not source().is_file():
        return "pure"
    return compiled_core.source_key([source(), Path(__file__)], f" {compiled_core.cflags()}")


def _notice(why: str):
    global _notified
    if not _notified:
        print(f"swarm-fmu: {why}: writing the MCAP log in Python (slower, the same bytes)", file=sys.stderr)
        _notified = True


def _folder(cache, k) -> Path:
    from .build import cache_root
    return Path(cache or cache_root()) / "logstep" / k


def path(cache=None) -> Path | None:
    """The compiled encoder's extension module if it is built (never builds), else None."""
    k = key()
    if k == "pure":
        return None
    f = _folder(cache, k) / f"{NAME}{sysconfig.get_config_var('EXT_SUFFIX')}"
    return f if (f.parent / compiled_core.OK_FILE).is_file() and f.is_file() else None


def is_built(cache=None) -> bool:
    return key() == "pure" or path(cache) is not None


def build(cache=None) -> Path | None:
    """The compiled encoder's extension module, compiled now if it is not in the cache; None
    (with a one-line notice, unless $SWARM_FMU_PURE_CORE asked for it) where it cannot be."""
    k = key()
    if k == "pure":
        if not compiled_core.pure_requested():
            _notice("Cython is not installed")
        return None
    folder = compiled_core.cached_build(_folder(cache, k), k, "the log's encoder", source().parent, (NAME,),
                                        ".pyx", keep_py=False, notice=_notice)
    return None if folder is None else path(cache)
