"""Plots of a sweep's summary table (summary.csv / summary.parquet of `swarm-run SWEEP.yaml`).

:func:`settling_histogram` draws, per tolerance (one panel each), the distribution of the
settling time over the runs that finished ("both errors", the column ``settle_<tol>deg``); runs
that never settled (``inf``) are counted in the panel's heading, failed runs in the title.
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
    """The tolerances of a table's settle_<tol>deg columns (a DataFrame, or a dict of columns)."""
    return [float(m.group(1)) for c in getattr(df, "columns", df) if (m := SETTLE.match(c))]


def is_sweep_summary(df) -> bool:
    """True for a table this module can plot (what `swarm-fmu plot` can test on a CSV)."""
    return {"index", "status"} <= set(df.columns) and bool(tolerances_of(df))


def settling_histogram(summary, png, tolerances=None, title: str = "", bins: int = 20):
    """Write a histogram PNG of the settling times; `summary` is a DataFrame, a dict of columns
    (``status`` and the ``settle_<tol>deg`` ones, as lists) or a file path.

    One panel per tolerance, stacked on one time axis (no overlapping translucent bars), each
    in one opaque colour; its median, range and the count of runs that did not settle are
    written in the panel's heading, so no legend covers a bar."""
    import numpy as np
    from swarm_fmu.analysis import HOLD_S
    from swarm_fmu.plots import COLOURS, new_figure

    df = read_summary(summary) if isinstance(summary, (str, Path)) else summary
    tolerances = list(tolerances or tolerances_of(df))
    ok = np.asarray(df["status"], dtype=object) == "ok"
    n_ok = int(ok.sum())
    n_bad = len(ok) - n_ok
    series = [(tol, np.asarray(df[f"settle_{tol:g}deg"], dtype=float)[ok]) for tol in tolerances]
    finite = np.concatenate([v[np.isfinite(v)] for _, v in series]) if series else np.array([])
    edges = np.histogram_bin_edges(finite, bins=bins) if finite.size else np.linspace(0, 1, bins + 1)
    n = max(len(series), 1)
    height = 1.2 + 1.9 * n
    fig = new_figure(8, height)
    # fixed margins (inches) instead of the constrained layout: the same room for these labels,
    # and half the drawing time (the layout measured every text twice: 0.57 of 1.4 s profiled)
    fig.set_layout_engine(None)
    fig.subplots_adjust(left=0.8 / 8, right=1 - 0.2 / 8, top=1 - 0.62 / height, bottom=0.55 / height,
                        hspace=0.5 / ((height - 1.17) / n - 0.5))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False).ravel()
    top = 0
    for k, (ax, (tol, v)) in enumerate(zip(axes, series)):
        fin = v[np.isfinite(v)]
        counts, _, _ = ax.hist(fin, bins=edges, color=COLOURS[k % len(COLOURS)], edgecolor="white", linewidth=0.6,
                               gid=f"settle_{tol:g}deg")
        top = max(top, float(np.max(counts)) if counts.size else 0.0)
        stats = (f"median {np.median(fin):.2f} s, range {fin.min():.2f}-{fin.max():.2f} s" if fin.size else "no run settled")
        if v.size - fin.size:
            stats += f"; {v.size - fin.size} of {v.size} not settled"
        ax.set_title(f"to {tol:g} deg: {stats}", fontsize=9, loc="left")
        ax.set_ylabel("runs")
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
    for ax in axes:
        ax.set_ylim(0, top * 1.15 + 0.5)
    axes[-1].set_xlabel(f"settling time of \u03b8_e and \u03b8_ij, worst over the swarm (s); settled = inside the "
                        f"tolerance for {HOLD_S:g} s before the end", fontsize=9)
    head = f"{title}: " if title else ""
    extra = f" ({n_bad} failed, not counted)" if n_bad else ""
    fig.suptitle(f"{head}settling times over {n_ok} runs{extra}")
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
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
