"""The look the figures share: the figure and its canvas, PNG output, the angle axes, the
tolerance lines and the legend, and the curves' colours and line styles (swarm_fmu.plots draws
the paper's figures with them)."""
from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

THETA_YLIM = (1e-5, 180.0)             #: angle axes, deg: the paper's 1e-5 floor up to 180 deg
PAPER_YLIM = THETA_YLIM                #: kept for callers of the old name
THETA_TICKS = ([1e-5, 1e-3, 1e-1, 1e1, 180.0], ["$10^{-5}$", "$10^{-3}$", "$10^{-1}$", "$10^{1}$", "180"])
DPI = 100
TOL_STYLE = dict(color="0.45", lw=0.8, ls=(0, (4, 3)))
#: 12 colours x 4 line styles: up to 12 curves in one panel stay distinguishable (colour
#: alone for the first 12, with the style as a second cue; the pair (colour, style) is unique
#: up to 48 curves)
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
           "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#000000", "#b8860b")
STYLES = ("-", "--", "-.", ":")


def style(n: int) -> dict:
    """Colour and line style of the n-th curve of a panel (see COLOURS)."""
    return {"color": COLOURS[n % len(COLOURS)], "ls": STYLES[(n + n // len(COLOURS)) % len(STYLES)]}


def new_figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _theta_axes(ax, tolerances, ylabel, xlabel=True):
    ax.set_yscale("log")
    ax.set_ylim(*THETA_YLIM)
    ax.set_yticks(*THETA_TICKS)
    ax.minorticks_off()
    for tol in tolerances:
        ax.axhline(tol, **TOL_STYLE)
    ax.set_ylabel(ylabel)
    if xlabel:
        ax.set_xlabel("time (s)")
    ax.grid(True, which="major", lw=0.3, alpha=0.5)


_log_axes = _theta_axes


def _legend(fig, handles, labels, tolerances, ncols=4):
    from matplotlib.lines import Line2D
    handles, labels = list(handles), list(labels)
    if tolerances:
        handles.append(Line2D([], [], **TOL_STYLE))
        labels.append("tolerances " + ", ".join(f"{t:g}" for t in tolerances) + " deg")
    if labels:
        fig.legend(handles, labels, loc="outside lower center", ncols=min(ncols, len(labels)), fontsize=8)
