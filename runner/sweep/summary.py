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

import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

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

    def frame(self):
        import pandas as pd
        recs = []
        for k in sorted(self.rows):
            p, r = self.plans[k], self.rows[k]
            rec = {"index": k, "seed": p.seed, **{g: _cell(v) for g, v in p.grid.items()}, **p.values,
                   **{c: r[c] for c in r if c not in ("index", "mcap")},
                   "mcap": Path(r["mcap"]).name if r.get("mcap") else "",
                   "overrides": json.dumps(self.overrides[k])}
            recs.append(rec)
        return pd.DataFrame(recs, columns=self.columns)

    def _where(self, name):
        w = self.output.where(name)
        return Path(w) if self.output.url is None else w

    def write(self, final=False) -> list:
        self._written = time.monotonic()
        df = self.frame()
        names = [f"{self.name}.csv"]
        self.output.write_bytes(names[0], df.to_csv(index=False).encode("utf-8"))
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            return [self._where(n) for n in names]
        if final:
            names.append(f"{self.name}.parquet")
            buf = io.BytesIO()
            df.to_parquet(buf, index=False)
            self.output.write_bytes(names[1], buf.getvalue())
        return [self._where(n) for n in names]

    def histogram(self) -> list:
        if not any(r["status"] == "ok" for r in self.rows.values()):
            return []
        from .plots import settling_histogram
        name = "settling-times.png" if self.name == "summary" else f"{self.name}-settling-times.png"
        if self.output.url is None:
            png = settling_histogram(self.frame(), self.output.root / name, self.tolerances, title=self.title)
            return [png]
        with tempfile.TemporaryDirectory(prefix="swarm_fmu_plot_") as tmp:
            png = settling_histogram(self.frame(), Path(tmp) / name, self.tolerances, title=self.title)
            self.output.put_file(png, name)
        return [self._where(name)]

    def print_report(self, wall, files, plots, out=sys.stdout):
        df = self.frame()
        counts = df["status"].value_counts().to_dict()
        print(f"{len(df)} runs in {wall:.1f} s: " + ", ".join(f"{v} {k}" for k, v in counts.items()), file=out)
        ok = df[df["status"] == "ok"]
        for tol in self.tolerances:
            col = ok[f"settle_{tol:g}deg"].astype(float)
            fin = col[col.map(math.isfinite)]
            stats = (f"median {fin.median():.2f} s, 90 % {fin.quantile(0.9):.2f} s, max {fin.max():.2f} s"
                     if len(fin) else "no run settled")
            print(f"  settle {tol:g} deg: {stats}; not settled: {len(col) - len(fin)} of {len(col)}", file=out)
        if len(ok):
            print(f"  final error: median {ok['final_err_deg'].median():.3g} deg, max {ok['final_err_deg'].max():.3g}"
                  f" deg; peak |u| max {ok['peak_torque'].max():.3g} N m", file=out)
        print("table: " + ", ".join(map(str, files)) + (f"; histogram: {plots[0]}" if plots else ""), file=out)
