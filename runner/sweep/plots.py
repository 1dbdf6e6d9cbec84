"""Plots of a sweep's summary table (summary.csv / summary.parquet of `swarm-run SWEEP.yaml`).

:func:`settling_histogram` draws, per tolerance, the distribution of the settling time over
the runs that finished ("both errors", the column ``settle_<tol>deg``); runs that never settled
(``inf``) are counted in the legend, failed runs in the title.
"""
from __future__ import annotations

import re
from pathlib import Path

SETTLE = re.compile(r"^settle_([0-9.e+-]+)deg$")


def read_summary(path):
    """summary.csv or summary.parquet as a DataFrame."""
    import pandas as pd
    path = Path(path)
    return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)


def tolerances_of(df) -> list[float]:
    return [float(m.group(1)) for c in df.columns if (m := SETTLE.match(c))]


def is_sweep_summary(df) -> bool:
    """True for a table this module can plot (what `swarm-fmu plot` can test on a CSV)."""
    return {"index", "status"} <= set(df.columns) and bool(tolerances_of(df))


def settling_histogram(summary, png, tolerances=None, title: str = "", bins: int = 20):
    """Write a histogram PNG of the settling times; `summary` is a DataFrame or a file path."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    df = read_summary(summary) if isinstance(summary, (str, Path)) else summary
    tolerances = list(tolerances or tolerances_of(df))
    ok = df[df["status"] == "ok"]
    n_bad = len(df) - len(ok)
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    series = [(tol, ok[f"settle_{tol:g}deg"].astype(float).to_numpy()) for tol in tolerances]
    finite = np.concatenate([v[np.isfinite(v)] for _, v in series]) if series else np.array([])
    edges = np.histogram_bin_edges(finite, bins=bins) if finite.size else np.linspace(0, 1, bins + 1)
    for tol, v in series:
        fin = v[np.isfinite(v)]
        label = f"{tol:g} deg (median {np.median(fin):.2f} s" if fin.size else f"{tol:g} deg ("
        label += f", {v.size - fin.size} not settled)" if v.size - fin.size else ")"
        ax.hist(fin, bins=edges, histtype="stepfilled", alpha=0.45, label=label)
    ax.set_xlabel("settling time of theta_e and theta_ij, s (worst over the swarm)")
    ax.set_ylabel("runs")
    head = f"{title}: " if title else ""
    extra = f", {n_bad} not ok" if n_bad else ""
    ax.set_title(f"{head}settling times over {len(ok)} runs{extra}")
    ax.legend(title="tolerance")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    plt.close(fig)
    return Path(png)


def main(argv=None) -> int:
    """``python -m swarm_fmu_runner.sweep.plots summary.csv [-o out.png]``."""
    import argparse
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_runner.sweep.plots")
    ap.add_argument("summary")
    ap.add_argument("-o", "--output")
    args = ap.parse_args(argv)
    out = args.output or str(Path(args.summary).with_name("settling-times.png"))
    print(settling_histogram(args.summary, out, title=Path(args.summary).parent.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
