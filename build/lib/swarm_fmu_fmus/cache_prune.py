"""The build cache stays small: of the FMU sets (``fmus/<source hash>``), compiled cores
(``core/<key>``) and compiled log encoders (``logstep/<key>``), only the KEEP of each kind used
most recently are kept.

Every edit of the FMUs' or the core's sources is a new folder (its hash); without pruning the
cache grew by one FMU set (~1 MB) and one core (~2 MB) per edit: 30 folders after a day's work.
A build's marker file (BUILD-HASH, COMPILED-OK) is touched whenever the build is used, and after
a new build is written the least recently used ones beyond KEEP are removed. Only folders that
hold the marker are considered: anything else in the cache is left alone. A process still using
a removed build keeps what it has loaded (an extracted FMU, an imported extension module).
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

KEEP = 5                               #: builds of each kind kept in the cache


def touch(build: Path, marker: str) -> None:
    """Mark ``build`` as used now (a read-only cache is left as it is)."""
    try:
        os.utime(Path(build) / marker)
    except OSError:
        pass


def prune(parent: Path, marker: str, keep: int = KEEP, current: Path | None = None) -> list[Path]:
    """Remove all but the ``keep`` most recently used builds in ``parent`` (its folders that hold
    ``marker``), never ``current``; returns the folders removed."""
    builds = []
    try:
        for d in Path(parent).iterdir():
            try:
                if not d.name.startswith(".") and d.is_dir() and not d.is_symlink():
                    builds.append(((d / marker).stat().st_mtime, d))
            except OSError:            # no marker: not a build of ours (or one being written)
                continue
    except OSError:
        return []
    builds.sort(key=lambda b: b[0], reverse=True)
    removed = []
    for _, d in builds[keep:]:
        if current is not None and d == Path(current):
            continue
        shutil.rmtree(d, ignore_errors=True)
        removed.append(d)
    return removed
