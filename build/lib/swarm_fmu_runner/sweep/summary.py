"""The sweep's table: one row per finished run, written atomically as it grows.

Columns: index, seed, status (ok | failed | invalid | crashed | lost), error; the grid
point's values (by --set path); the drawn values (e.g. ``dJ_scale.sat1``,
``disturbance_scale.sat2[3]``, ``sigma0.sat4[1]``); per tolerance ``settle_<tol>deg`` (the
later of the two below), ``settle_err_<tol>deg`` (worst theta_e over the satellites) and
``settle_pair_<tol>deg`` (worst theta_ij over all pairs); ``final_err_deg``,
``final_pair_deg``, ``peak_torque`` (largest commanded |u_k|, N m), ``saturated_share``,
``steps``, ``t_reached``; then ``wall_s``, ``worker``, ``mcap`` (file name in the folder) and
``overrides`` (JSON list: ``swarm-run FILE --set ...`` with them re-makes the run).
Settling times are in s; ``inf`` = not settled at t_end; empty = no measure (run not ok).

The table lists only logs that are there: :meth:`Summary.verify`, run before the final write,
makes every row whose file is missing (or not the size that was written) ``lost``.
"""
from __future__ import annotations

import json
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from . import table
from .output import FsspecOutput, LocalOutput

HEAD = ("index", "seed", "status", "error")
TAIL = ("steps", "t_reached", "wall_s", "worker", "mcap", "overrides")
WRITE_EVERY_S = 2.0


def metric_columns(tolerances) -> list[str]:
    cols = [f"settle_{t:g}deg" for t in tolerances] + [f"settle_err_{t:g}deg" for t in tolerances]
    cols += [f"settle_pair_{t:g}deg" for t in tolerances]
    return cols + ["final_err_deg", "final_pair_deg", "peak_torque", "saturated_share"]


def _cell(v):
    return json.dumps(v) if isinstance(v, (list, dict, tuple)) or v is None else v


class Summary:
    def __init__(self, out_dir, plans, overrides: dict, tolerances, name="summary", title=""):
        """``out_dir``: a folder, or a sweep.output Output (local folder or fsspec URL)."""
        self.output = out_dir if isinstance(out_dir, (LocalOutput, FsspecOutput)) else LocalOutput(out_dir)
        self.plans = {p.index: p for p in plans}
        self.overrides = overrides
        self.tolerances = tuple(tolerances)
        self.name, self.title = name, title
        self.rows: dict = {}
        self._written = 0.0
        grid, values = {}, {}
        for p in plans:
            grid.update(dict.fromkeys(p.grid))
            values.update(dict.fromkeys(p.values))
        self.columns = [*HEAD, *grid, *values, *metric_columns(self.tolerances), *TAIL]

        self.sizes: dict = {}           #: index -> bytes of its log as written (when known)
        self._png = None                #: the histogram the report process made (write(final, report))

    @property
    def dir(self):
        return getattr(self.output, "root", None) if self.output.url is None else self.output.url

    def add(self, row: dict, size=None):
        self.rows[row["index"]] = row
        if size is not None:
            self.sizes[row["index"]] = size
        if time.monotonic() - self._written > WRITE_EVERY_S:
            self.write()

    def verify(self) -> list[int]:
        """Make each row whose log is not in the output (or not of the size written) ``lost``;
        the indices of those rows."""
        lost = []
        for k, r in sorted(self.rows.items()):
            if not r.get("mcap"):
                continue
            name = Path(str(r["mcap"])).name
            size = self.output.size(name)
            want = self.sizes.get(k)
            if size is None or (want is not None and size != want):
                why = "is not there" if size is None else f"has {size} bytes, {want} were written"
                r.update(status="lost", error=f"its log {self.output.where(name)} {why}"
                         + (f" (the run was {r['status']})" if r.get("status") not in ("ok", "lost") else ""),
                         mcap="")
                lost.append(k)
        return lost

    def records(self) -> list[dict]:
        """The table's rows, in index order, as dicts over (some of) ``columns``."""
        recs = []
        for k in sorted(self.rows):
            p, r = self.plans[k], self.rows[k]
            rec = {"index": k, "seed": p.seed, **{g: _cell(v) for g, v in p.grid.items()}, **p.values,
                   **{c: r[c] for c in r if c not in ("index", "mcap")},
                   "mcap": Path(r["mcap"]).name if r.get("mcap") else "",
                   "overrides": json.dumps(self.overrides[k])}
            recs.append(rec)
        return recs

    def frame(self):
        """The table as a pandas DataFrame (what summary.csv and summary.parquet read back as)."""
        import pandas as pd
        return pd.DataFrame(self.records(), columns=self.columns)

    def column(self, name, recs=None) -> list:
        """One column's values, in index order (None where a row has none)."""
        return [r.get(name) for r in (self.records() if recs is None else recs)]

    def _where(self, name):
        w = self.output.where(name)
        return Path(w) if self.output.url is None else w

    def write(self, final=False, report=None) -> list:
        """summary.csv (and, when final and pyarrow is there, summary.parquet), atomically; the
        bytes pandas would write (sweep.table), without pandas. ``report``: a started
        sweep.report.ReportProcess makes the Parquet file and the histogram (histogram() then
        only puts it in place); without one, or if it fails, they are made here."""
        self._written = time.monotonic()
        recs = self.records()
        names = [f"{self.name}.csv"]
        self.output.write_bytes(names[0], table.to_csv(recs, self.columns))
        if not final:
            return [self._where(n) for n in names]
        made = None
        if report is not None and report.started:
            made = report.make(recs, self.columns, self._histogram_args(recs))
        if made is not None:
            self._png = made.get("png")
            if "parquet" in made:
                names.append(f"{self.name}.parquet")
                self.output.put_file(made["parquet"], names[1])
            return [self._where(n) for n in names]
        try:
            data = table.to_parquet(recs, self.columns)
        except ImportError:
            return [self._where(n) for n in names]
        names.append(f"{self.name}.parquet")
        self.output.write_bytes(names[1], data)
        return [self._where(n) for n in names]

    def _png_name(self) -> str:
        return "settling-times.png" if self.name == "summary" else f"{self.name}-settling-times.png"

    def _histogram_args(self, recs) -> dict | None:
        """settling_histogram's arguments for the rows ``recs`` (None: no run is ok, no histogram)."""
        if not any(r["status"] == "ok" for r in recs):
            return None
        cols = {c: self.column(c, recs) for c in ("status", *(f"settle_{t:g}deg" for t in self.tolerances))}
        return {"columns": cols, "name": self._png_name(), "tolerances": list(self.tolerances), "title": self.title}

    def histogram(self) -> list:
        if not any(r["status"] == "ok" for r in self.rows.values()):
            return []
        name = self._png_name()
        if self._png:                              # made by the report process
            self.output.put_file(self._png, name)
            return [self._where(name)]
        from .plots import settling_histogram
        cols = self._histogram_args(self.records())["columns"]
        if self.output.url is None:
            png = settling_histogram(cols, self.output.root / name, self.tolerances, title=self.title)
            return [png]
        with tempfile.TemporaryDirectory(prefix="swarm_fmu_plot_") as tmp:
            png = settling_histogram(cols, Path(tmp) / name, self.tolerances, title=self.title)
            self.output.put_file(png, name)
        return [self._where(name)]

    def print_report(self, wall, files, plots, out=sys.stdout):
        import numpy as np
        recs = self.records()
        counts = Counter(r["status"] for r in recs)      # in order of first appearance, as pandas'
        counts = dict(sorted(counts.items(), key=lambda kv: -kv[1]))   # value_counts (stable sort)
        print(f"{len(recs)} runs in {wall:.1f} s: " + ", ".join(f"{v} {k}" for k, v in counts.items()), file=out)
        ok = [r for r in recs if r["status"] == "ok"]

        def values(name):             # a value a row lacks is NaN, as in the table
            return np.array([np.nan if r.get(name) is None else float(r[name]) for r in ok], dtype=float)
        for tol in self.tolerances:
            col = values(f"settle_{tol:g}deg")
            fin = col[np.isfinite(col)]
            stats = (f"median {np.median(fin):.2f} s, 90 % {np.quantile(fin, 0.9):.2f} s, max {fin.max():.2f} s"
                     if len(fin) else "no run settled")
            print(f"  settle {tol:g} deg: {stats}; not settled: {len(col) - len(fin)} of {len(col)}", file=out)
        if ok:
            err, peak = values("final_err_deg"), values("peak_torque")
            print(f"  final error: median {np.nanmedian(err):.3g} deg, max {np.nanmax(err):.3g}"
                  f" deg; peak |u| max {np.nanmax(peak):.3g} N m", file=out)
        print("table: " + ", ".join(map(str, files)) + (f"; histogram: {plots[0]}" if plots else ""), file=out)
