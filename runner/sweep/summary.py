"""The sweep's table: one row per finished run, written atomically as it grows.

Columns: index, seed, status (ok | failed | invalid | crashed), error; the grid
point's values (by --set path); the drawn values (e.g. ``dJ_scale.sat1``,
``disturbance_scale.sat2[3]``, ``sigma0.sat4[1]``); per tolerance ``settle_<tol>deg`` (the
later of the two below), ``settle_err_<tol>deg`` (worst theta_e over the satellites) and
``settle_pair_<tol>deg`` (worst theta_ij over all pairs); ``final_err_deg``,
``final_pair_deg``, ``peak_torque`` (largest commanded |u_k|, N m), ``saturated_share``,
``steps``, ``t_reached``; then ``wall_s``, ``worker``, ``mcap`` (file name in the folder) and
``overrides`` (JSON list: ``swarm-run FILE --set ...`` with them re-makes the run).
Settling times are in s; ``inf`` = not settled at t_end; empty = no measure (run not ok).
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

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
        self.dir = Path(out_dir)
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

    def add(self, row: dict):
        self.rows[row["index"]] = row
        if time.monotonic() - self._written > WRITE_EVERY_S:
            self.write()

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

    def write(self, final=False) -> list[Path]:
        self._written = time.monotonic()
        self.dir.mkdir(parents=True, exist_ok=True)
        df = self.frame()
        paths = [self.dir / f"{self.name}.csv"]
        _atomic(paths[0], lambda tmp: df.to_csv(tmp, index=False))
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            return paths
        if final:
            paths.append(self.dir / f"{self.name}.parquet")
            _atomic(paths[1], lambda tmp: df.to_parquet(tmp, index=False))
        return paths

    def histogram(self) -> list[Path]:
        if not any(r["status"] == "ok" for r in self.rows.values()):
            return []
        from .plots import settling_histogram
        png = self.dir / ("settling-times.png" if self.name == "summary" else f"{self.name}-settling-times.png")
        settling_histogram(self.frame(), png, self.tolerances, title=self.title)
        return [png]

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


def _atomic(path: Path, write):
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
