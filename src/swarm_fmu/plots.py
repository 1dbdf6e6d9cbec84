"""The paper's figures from MCAP runs (and from Remark 7's closed forms), one function per figure.

Every function returns a `matplotlib.figure.Figure` built on the Agg canvas directly (no
pyplot, so no global state leaks between figures or into a caller's session); `save` writes
it as PNG. Lines carry `gid` = "<run label>|<series>" so tests can find what was plotted.

    fig_theta_e     |theta_ei| per satellite, runs overlaid (the paper's Figs. 3, 5, 7, 9)
    fig_theta_ij    |theta_ij| per pair, runs overlaid (Figs. 4, 6, 8, 10)
    fig_torque      commanded vs applied torque per satellite and axis, one run
    fig_network     every link's delay and weight k_j over time, one run
    fig_remark7     T_l - T_f (Fig. 1) or T_t - T_f (Fig. 2) against x(0) for several mu
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

PAPER_YLIM = (1e-5, 1e5)               #: the paper's log axes, deg
DPI = 100
TOL_STYLE = dict(color="0.45", lw=0.8, ls=(0, (4, 3)))


@dataclass
class Run:
    """One MCAP log, read once."""
    label: str
    path: Path
    topics: dict
    meta: dict

    @property
    def satellites(self) -> list[str]:
        return [k.split("/")[2] for k in self.topics if k.startswith("/sat/") and k.endswith("/state")]

    @property
    def links(self) -> list[tuple[str, str]]:
        return [tuple(k.split("/")[2:4]) for k in self.topics if k.startswith("/link/")]


def load_runs(paths) -> list[Run]:
    """Read each MCAP; label = the run's metadata scenario name (file stem if that repeats)."""
    from .mcaplog import read_mcap, read_metadata
    runs = []
    for p in map(Path, paths):
        meta = read_metadata(p).get("swarm_fmu", {})
        runs.append(Run(meta.get("scenario") or p.stem, p, read_mcap(p), meta))
    names = [r.label for r in runs]
    for r in runs:
        if names.count(r.label) > 1:
            r.label = f"{r.label} ({r.path.stem})"
    return runs


def new_figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _log_axes(ax, tolerances, ylabel):
    ax.set_yscale("log")
    ax.set_ylim(*PAPER_YLIM)
    ax.set_yticks([1e-5, 1e-3, 1e-1, 1e1, 1e3, 1e5])
    for tol in tolerances:
        ax.axhline(tol, **TOL_STYLE)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("time (s)")
    ax.grid(True, which="major", lw=0.3, alpha=0.5)


def _legend(fig, ax, tolerances):
    handles, labels = ax.get_legend_handles_labels()
    if tolerances:
        from matplotlib.lines import Line2D
        handles.append(Line2D([], [], **TOL_STYLE))
        labels.append("tolerances " + ", ".join(f"{t:g}" for t in tolerances) + " deg")
    fig.legend(handles, labels, loc="outside lower center", ncols=min(4, len(labels)), fontsize=8)


def fig_theta_e(runs: list[Run], tolerances=(1, 0.1, 0.01), title="") -> Figure:
    """|theta_ei| (deg) of each satellite, one panel per satellite, every run overlaid."""
    sats = runs[0].satellites
    cols = 2
    rows = -(-len(sats) // cols)
    fig = new_figure(10, 2.6 * rows + 1.0)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for k, (ax, sat) in enumerate(zip(axes, sats)):
        for run in runs:
            df = run.topics.get(f"/sat/{sat}/state")
            if df is not None:
                ax.plot(df.index.to_numpy(), df["theta_err_deg"].to_numpy(), lw=0.9,
                        label=run.label, gid=f"{run.label}|{sat}")
        k1 = sat.removeprefix("sat")
        _log_axes(ax, tolerances, rf"$|\theta_{{e{k1}}}|$ (deg)")
    for ax in axes[len(sats):]:
        ax.set_visible(False)
    fig.suptitle(title or "Relative attitude errors")
    _legend(fig, axes[0], tolerances)
    return fig


def fig_theta_ij(runs: list[Run], tolerances=(1, 0.1, 0.01), title="") -> Figure:
    """|theta_ij| (deg) of each pair (the /pairs topic), one panel per pair, every run overlaid."""
    pairs = list(runs[0].topics["/pairs"].columns)
    cols = 2
    rows = -(-len(pairs) // cols)
    fig = new_figure(10, 2.3 * rows + 1.0)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, pair in zip(axes, pairs):
        for run in runs:
            df = run.topics["/pairs"]
            if pair in df:
                ax.plot(df.index.to_numpy(), df[pair].to_numpy(), lw=0.9,
                        label=run.label, gid=f"{run.label}|{pair}")
        i, j = (p.removeprefix("sat") for p in pair.split("-"))
        _log_axes(ax, tolerances, rf"$|\theta_{{{i}{j}}}|$ (deg)")
    for ax in axes[len(pairs):]:
        ax.set_visible(False)
    fig.suptitle(title or "Attitude maintenance errors")
    _legend(fig, axes[0], [])
    return fig


def fig_torque(run: Run, title="") -> Figure:
    """Commanded (before saturation) and applied torque, per satellite (rows) and body axis."""
    sats = run.satellites
    fig = new_figure(12, 2.0 * len(sats) + 1.0)
    axes = fig.subplots(len(sats), 3, squeeze=False, sharex=True)
    for r, sat in enumerate(sats):
        df = run.topics[f"/sat/{sat}/state"]
        t = df.index.to_numpy()
        cmd = df[[f"torque_cmd_B[{k}]" for k in (1, 2, 3)]].to_numpy()
        app = df[[f"torque_B[{k}]" for k in (1, 2, 3)]].to_numpy()
        clipped = np.any(cmd != app, axis=1).mean() if len(t) else 0.0
        for k in range(3):
            ax = axes[r, k]
            ax.plot(t, cmd[:, k], lw=0.6, color="tab:red", label="commanded", gid=f"{run.label}|{sat}|cmd{k + 1}")
            ax.plot(t, app[:, k], lw=0.9, color="tab:blue", label="applied", gid=f"{run.label}|{sat}|u{k + 1}")
            ax.set_yscale("symlog", linthresh=1.0)
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.set_ylabel(f"{sat} u{k + 1} (N m)")
        axes[r, 2].text(0.98, 0.95, f"clipped in {100 * clipped:.1f} % of logged samples",
                        transform=axes[r, 2].transAxes, ha="right", va="top", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title or f"Torque commanded vs applied: {run.label}")
    _legend(fig, axes[0, 0], [])
    return fig


def fig_network(run: Run, title="") -> Figure:
    """Delay (clamped part marked) and weight k_j of every link over time."""
    links = run.links
    fig = new_figure(11, 8)
    ax_d, ax_w = fig.subplots(2, 1, sharex=True)
    kmax = max([float(run.topics[f"/link/{a}/{b}"]["weight"].max()) for a, b in links] + [1e-12])
    for n, (a, b) in enumerate(links):
        df = run.topics[f"/link/{a}/{b}"]
        t = df.index.to_numpy()
        name = f"{a}->{b}"
        line, = ax_d.plot(t, df["delay_s"].to_numpy(), lw=0.8, label=name, gid=f"{run.label}|{name}|delay")
        cl = df["clamped"].to_numpy(dtype=bool)
        if cl.any():
            ax_d.plot(t[cl], np.full(cl.sum(), -0.03 * (n + 1)), ls="none", marker="|", ms=4,
                      color=line.get_color())
        ax_w.step(t, n + 0.8 * df["weight"].to_numpy() / kmax, where="post", lw=0.8, color=line.get_color(),
                  gid=f"{run.label}|{name}|weight")
    ax_d.set_ylabel("delay in force (s)")
    ax_d.set_title("delays T_ij; ticks below 0, one row per link: the written delay is negative and clamped to 0",
                   fontsize=9)
    ax_d.grid(True, lw=0.3, alpha=0.5)
    ax_d.legend(ncols=1, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax_w.set_yticks(range(len(links)), [f"{a}->{b}" for a, b in links], fontsize=7)
    ax_w.set_title(f"weight k_j per link (step height {kmax:g} = link up; 0 = link down)", fontsize=9)
    ax_w.set_xlabel("time (s)")
    fig.suptitle(title or f"Network: {run.label}")
    return fig


def remark7_data(kind: str, a: float, b: float, alpha: float, mus, x=None):
    """{mu: (x, T_other - T_f)} on x in (mu, 100]: kind 'l' = T_l - T_f (Fig. 1), 't' = T_t - T_f (Fig. 2)."""
    from .core.remark7 import t_fsm, t_lsm, t_tsm
    x = np.linspace(0.05, 100.0, 800) if x is None else np.asarray(x, float)
    out = {}
    for mu in mus:
        xs = x[x > mu]
        tf = np.array([t_fsm(v, mu, a, b, alpha) for v in xs])
        other = np.array([t_lsm(v, mu, a) if kind == "l" else t_tsm(v, mu, b, alpha) for v in xs])
        out[mu] = (xs, other - tf)
    return out


def _frac(x: float) -> str:
    from fractions import Fraction
    f = Fraction(x).limit_denominator(20)
    return f"{f.numerator}/{f.denominator}" if abs(float(f) - x) < 1e-12 and f.denominator > 1 else f"{x:.4g}"


PAPER_REMARK7_TOP = {"l": 20.0, "t": 10.0}   #: top of the paper's y axes in Figs. 1 and 2, s


def fig_remark7(kind: str, a=1.0, b=1.0, alpha=5 / 7, mus=(1e-1, 1e-3, 1e-5, 1e-7)) -> Figure:
    """Fig. 1 (kind 'l') or Fig. 2 (kind 't') of the paper from the closed forms of Remark 7."""
    data = remark7_data(kind, a, b, alpha, mus)
    fig = new_figure(7, 5)
    ax = fig.subplots()
    top = PAPER_REMARK7_TOP[kind]
    for mu, (x, d) in data.items():
        ax.plot(x, d, lw=1.2, label=rf"$\mu = 10^{{{int(round(np.log10(mu)))}}}$", gid=f"mu={mu:g}")
    ymax = max(float(np.max(d)) for _, d in data.values())
    ax.axhline(top, color="0.5", lw=0.8, ls=":", label="top of the paper's axis")
    ax.set_xlim(0, 100)
    ax.set_ylim(0, max(top, 1.05 * ymax))
    ax.set_xlabel("x(0)")
    ax.set_ylabel("$T_l - T_f$ (s)" if kind == "l" else "$T_t - T_f$ (s)")
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8, loc="lower right")
    n = 1 if kind == "l" else 2
    fig.suptitle(f"Fig. {n}: " + ("$T_l - T_f$" if kind == "l" else "$T_t - T_f$")
                 + rf" from Remark 7, a = {a:g}, b = {b:g}, $\alpha$ = {_frac(alpha)}")
    ax.set_title(f"largest value {ymax:.2f} s; the paper's axis spans 0-{top:g} s", fontsize=9)
    return fig
