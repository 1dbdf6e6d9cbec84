"""The sweep's closing work, summary.parquet and the histogram PNG, in a process of its own that
is started while the last runs still go.

That work is mostly imports: pyarrow and matplotlib, about 1.0 s on this project's 2-core
machine (1.45 s while pyarrow also imported pandas: _NoPandas), after which the Parquet table
and the PNG take some 0.5 s. Made in the sweep's own process, all of it came after the last run. The report
process does the imports when a core is free (once fewer runs are left than there are workers,
or with the last serial run), and waits for the final table: then only the writing is left.

The same functions write the same bytes either way (sweep.table.to_parquet, plots.settling_histogram
in the child; they are also the fallback here): a report process that cannot be started, dies,
or does not answer in time only makes the sweep do the work itself, as before. The child reads
one JSON request on stdin, writes its files into a scratch folder of the parent's, answers one
JSON line and exits; it ignores SIGINT (the sweep handles Ctrl-C) and ends at EOF on stdin (the
sweep gone).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

WAIT_S = 120.0        #: how long the sweep waits for the report process's answer


class ReportProcess:
    """Started once with start(); make() hands it the final table and returns the files it
    wrote ({"parquet": path, "png": path}; a key missing where that file was not made), or None
    (no process, or it failed: do the work here)."""

    def __init__(self):
        self.proc = None
        self.scratch = None

    def start(self):
        if self.proc is not None:
            return
        try:
            self.scratch = Path(tempfile.mkdtemp(prefix="swarm_fmu_report_"))
            self.proc = subprocess.Popen([sys.executable, "-m", "swarm_fmu_runner.sweep.report"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        except OSError:
            self.proc = None

    @property
    def started(self) -> bool:
        return self.proc is not None

    def make(self, records, columns, histogram: dict | None) -> dict | None:
        """``histogram``: settling_histogram's arguments (columns, name, tolerances, title), or None."""
        if self.proc is None:
            return None
        request = {"records": records, "columns": list(columns), "dir": str(self.scratch), "histogram": histogram}
        try:
            out, _ = self.proc.communicate(json.dumps(request).encode(), timeout=WAIT_S)
            got = json.loads(out.decode().strip().splitlines()[-1]) if out.strip() else {}
        except (OSError, ValueError, subprocess.TimeoutExpired):
            got = {}
        finally:
            self._end()
        return got.get("files") if got.get("ok") else None

    def _end(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
        if self.proc is not None:
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                pass
        self.proc = None

    def close(self):
        """End the process unused (an interrupted sweep) and remove its scratch folder."""
        self._end()
        if self.scratch is not None:
            import shutil
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None


def due(remaining: int, workers: int, remote: bool) -> bool:
    """Start the report process now? When a core of this machine is free for it: serially
    (``workers`` 0: the runs take one core, their logs a part of another), when the workers are
    elsewhere (``remote``), or once a local worker has no run left to make (fewer runs remain
    than there are workers; started while every worker still ran, it slowed the last two runs
    of a 2-worker sweep by 0.5 s each, measured)."""
    return workers == 0 or remote or remaining < workers


class _NoPandas:
    """A finder that says pandas is not installed. pyarrow imports pandas on its first array
    (0.3-0.4 s here) only to ask whether the values are pandas objects; the table's are lists,
    and the Parquet file carries no pandas metadata (sweep.table): the same bytes without it
    (tests/runner/sweep/test_sweep_table.py). Installed in the report process only."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (not needed here)", name=name)
        return None


def _warm():
    """The imports that cost: pyarrow (without pandas: _NoPandas), matplotlib's figure and Agg canvas."""
    sys.meta_path.insert(0, _NoPandas())
    try:
        import pyarrow as pa
        import pyarrow.parquet  # noqa: F401
        pa.array([0.0])                     # the first array, where pyarrow looks for pandas
    except ImportError:
        pass
    from swarm_fmu import plots  # noqa: F401
    from . import plots as sweep_plots  # noqa: F401


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _warm()
    raw = sys.stdin.buffer.read()
    if not raw:                             # the sweep ended without asking
        return 0
    req = json.loads(raw)
    folder, files = Path(req["dir"]), {}
    from . import table
    try:
        data = table.to_parquet(req["records"], req["columns"])
        (folder / "table.parquet").write_bytes(data)
        files["parquet"] = str(folder / "table.parquet")
    except ImportError:
        pass
    h = req.get("histogram")
    if h is not None:
        from .plots import settling_histogram
        files["png"] = str(settling_histogram(h["columns"], folder / h["name"], h["tolerances"], title=h["title"]))
    sys.stdout.write(json.dumps({"ok": True, "files": files}) + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    raise SystemExit(main())
