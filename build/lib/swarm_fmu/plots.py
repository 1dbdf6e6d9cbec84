"""The paper's figures from MCAP runs (and from Remark 7's closed forms), one function per figure.

Every function returns a `matplotlib.figure.Figure` built on the Agg canvas directly (no
pyplot, so no global state leaks between figures or into a caller's session); `save` writes
it as PNG (the look they share: figure_style.py). Lines carry `gid` = "<run label>|<series>"
so tests can find what was plotted.

    fig_theta_e     |theta_ei| per satellite, runs overlaid (the paper's Figs. 3, 5, 7, 9)
    fig_theta_ij    |theta_ij| per pair, runs overlaid (Figs. 4, 6, 8, 10)
    fig_torque      commanded vs applied torque per satellite and axis, one run
    fig_network     every link's delay and weight k_j over time, one run
    fig_remark7     T_l - T_f (Fig. 1) or T_t - T_f (Fig. 2) against x(0) for several mu

Large swarms: above ENVELOPE_SATS satellites (ENVELOPE_PAIRS pairs, ENVELOPE_LINKS links) a
figure draws envelopes instead of one curve per member: the median, the worst (maximum) and
the 10-90 % band over the members, and the WORST_NAMED worst members by name (the ones that
leave the smallest tolerance last). Angle axes are logarithmic from 1e-5 deg (the paper's
floor axis) to 180 deg, the largest principal angle. Labels name satellites ("sat3",
"sat1 - sat2"); legends name the runs by their label (a case such as "h = 1 ms").
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .figure_style import (COLOURS, DPI, PAPER_YLIM, STYLES, THETA_TICKS, THETA_YLIM, TOL_STYLE,  # noqa: F401
                           _legend, _log_axes, _theta_axes, new_figure, save, style)

ENVELOPE_SATS = 8                      #: more satellites than this: envelopes, not one panel each
ENVELOPE_PAIRS = 28                    #: more pairs than this (8 satellites): envelopes
ENVELOPE_LINKS = 12                    #: more links than this: envelopes of the delays, links up over time
WORST_NAMED = 3                        #: worst members drawn by name in an envelope
BAND = (10, 90)                        #: percentile band of an envelope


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


#: metadata that can tell two runs of one scenario apart, and how a label shows it
_DISTINGUISH = (("h", lambda v: f"h = {_seconds(v)}"), ("substeps", lambda v: f"{v} substeps"),
                ("engine", lambda v: f"{v} engine"), ("overrides", lambda v: f"--set {v}" if v else "no --set"))


def _seconds(v) -> str:
    x = float(v)
    return f"{x * 1e3:g} ms" if x < 1 else f"{x:g} s"


def load_runs(paths, labels=None) -> list[Run]:
    """Read each MCAP; label = `labels[k]` if given, else the run's metadata scenario name.

    Runs that share a name are told apart by the metadata that differ (h, substeps, engine,
    --set overrides: "paper (h = 1 ms)"), and by the file stem only if none does."""
    from .mcaplog import read_mcap, read_metadata
    runs = []
    for p in map(Path, paths):
        meta = read_metadata(p).get("swarm_fmu", {})
        runs.append(Run(meta.get("scenario") or p.stem, p, read_mcap(p), meta))
    if labels:
        if len(labels) != len(runs):
            raise ValueError(f"{len(labels)} labels for {len(runs)} runs")
        for r, lab in zip(runs, labels):
            r.label = lab
        return runs
    groups = {}
    for r in runs:
        groups.setdefault(r.label, []).append(r)
    for name, same in groups.items():
        if len(same) < 2:
            continue
        parts = [[] for _ in same]
        for key, show in _DISTINGUISH:
            vals = [str(r.meta.get(key, "")) for r in same]
            if len(set(vals)) > 1:
                for k, v in enumerate(vals):
                    parts[k].append(show(v))
        tags = [", ".join(pt) for pt in parts]
        if len(set(tags)) < len(tags):
            tags = [r.path.stem for r in same]
        for r, tag in zip(same, tags):
            r.label = f"{name} ({tag})"
    return runs


def _run_handles(runs):
    from matplotlib.lines import Line2D
    return [Line2D([], [], lw=1.2, **style(n)) for n in range(len(runs))], [r.label for r in runs]


def _panels(runs, members, series, tolerances, title, ylabel, height, cols=2):
    """One panel per member (satellite or pair), every run overlaid in its own colour/style."""
    rows = -(-len(members) // cols)
    fig = new_figure(10, height * rows + 1.0)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True).ravel()
    for ax, (key, name) in zip(axes, members):
        for n, run in enumerate(runs):
            got = series(run, key)
            if got is not None:
                ax.plot(got[0], got[1], lw=0.9, label=run.label, gid=f"{run.label}|{key}", **style(n))
        ax.set_title(name, fontsize=9, loc="left")
        _theta_axes(ax, tolerances, ylabel, xlabel=False)
    for ax in axes[len(members):]:
        ax.set_visible(False)
    for ax in axes[max(0, len(members) - cols):len(members)]:
        ax.set_xlabel("time (s)")
        ax.xaxis.set_tick_params(labelbottom=True)
    fig.suptitle(title)
    _legend(fig, *_run_handles(runs), tolerances)
    return fig


def worst_members(t, Y, tolerances, k=WORST_NAMED) -> list[int]:
    """Columns of Y (steps, members) that are worst: the last to leave the smallest tolerance
    for good (the last sample above it), ties broken by the final error; at most k."""
    Y = np.asarray(Y, float)
    if Y.shape[1] == 0:
        return []
    tol = min(tolerances) if tolerances else None
    final = np.nan_to_num(Y[-1], nan=np.inf)
    if tol is None:
        return list(np.argsort(-final, kind="stable")[:k])
    above = Y > tol
    last = np.where(above.any(axis=0), Y.shape[0] - 1 - np.argmax(above[::-1], axis=0), -1)
    return list(np.lexsort((-final, -last))[:k])


def _last_above(t, y, tol) -> str:
    above = np.flatnonzero(y > tol)
    if above.size == 0:
        return f"never above {tol:g} deg"
    if above[-1] == len(y) - 1:
        return f"above {tol:g} deg at the end"
    return f"last above {tol:g} deg at {t[above[-1]]:.2f} s"


def _envelope(ax, t, Y, names, tolerances, label, colour, kind):
    """Median, worst and the BAND percentile band of Y (steps, members), and the worst few by name."""
    med = np.nanmedian(Y, axis=1)
    lo, hi = np.nanpercentile(Y, BAND, axis=1)
    top = np.nanmax(Y, axis=1)
    ax.fill_between(t, np.maximum(lo, THETA_YLIM[0] / 10), hi, color=colour, alpha=0.25, lw=0,
                    label=f"{BAND[0]}-{BAND[1]} % of the {Y.shape[1]} {kind}", gid=f"{label}|band")
    ax.plot(t, med, color=colour, lw=1.5, label="median", gid=f"{label}|median")
    ax.plot(t, top, color=colour, lw=0.9, ls="--", label="worst (max over the " + kind + ")", gid=f"{label}|worst")
    for n, c in enumerate(worst_members(t, Y, tolerances)):
        tag = _last_above(t, Y[:, c], min(tolerances)) if tolerances else f"final {Y[-1, c]:.3g} deg"
        ax.plot(t, Y[:, c], lw=0.8, color=COLOURS[3 + n], ls=STYLES[(n + 1) % 4],
                label=f"{names[c]} ({tag})", gid=f"{label}|{names[c]}")


def _envelopes(runs, data, tolerances, title, ylabel, kind):
    """One panel per run: the envelope of its members. data(run) -> (t, Y, names)."""
    fig = new_figure(10, 3.6 * len(runs) + 0.8)
    axes = fig.subplots(len(runs), 1, squeeze=False).ravel()
    for n, (ax, run) in enumerate(zip(axes, runs)):
        t, Y, names = data(run)
        _envelope(ax, t, Y, names, tolerances, run.label, style(n)["color"], kind)
        ax.set_title(f"{run.label}: {Y.shape[1]} {kind}", fontsize=9, loc="left")
        _theta_axes(ax, tolerances, ylabel)
        h, lab = ax.get_legend_handles_labels()
        if tolerances:
            from matplotlib.lines import Line2D
            h.append(Line2D([], [], **TOL_STYLE))
            lab.append("tolerances " + ", ".join(f"{x:g}" for x in tolerances) + " deg")
        ax.legend(h, lab, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle(title)
    return fig


def _sat_matrix(run):
    sats = run.satellites
    dfs = [run.topics[f"/sat/{s}/state"] for s in sats]
    t = dfs[0].index.to_numpy()
    return t, np.column_stack([d["theta_err_deg"].to_numpy() for d in dfs]), sats


def _pair_name(pair: str) -> str:
    return pair.replace("-", " \u2013 ", 1)


def fig_theta_e(runs: list[Run], tolerances=(1, 0.1, 0.01), title="") -> Figure:
    """|theta_ei| (deg) of each satellite, one panel per satellite, every run overlaid;
    above ENVELOPE_SATS satellites, one envelope panel per run."""
    sats = runs[0].satellites
    title = title or "Relative attitude errors |\u03b8_e| per satellite"
    if len(sats) > ENVELOPE_SATS:
        return _envelopes(runs, _sat_matrix, tolerances, title, "|\u03b8_e| (deg)", "satellites")

    def series(run, sat):
        df = run.topics.get(f"/sat/{sat}/state")
        return None if df is None else (df.index.to_numpy(), df["theta_err_deg"].to_numpy())
    return _panels(runs, [(s, s) for s in sats], series, tolerances, title, "|\u03b8_e| (deg)", 2.6)


def fig_theta_ij(runs: list[Run], tolerances=(1, 0.1, 0.01), title="") -> Figure:
    """|theta_ij| (deg) of each pair (the /pairs topic), one panel per pair, every run overlaid;
    above ENVELOPE_PAIRS pairs, one envelope panel per run."""
    pairs = list(runs[0].topics["/pairs"].columns)
    title = title or "Attitude maintenance errors |\u03b8_ij| per pair"
    if len(pairs) > ENVELOPE_PAIRS:
        def data(run):
            df = run.topics["/pairs"]
            return df.index.to_numpy(), df.to_numpy(dtype=float), [_pair_name(c) for c in df.columns]
        return _envelopes(runs, data, tolerances, title, "|\u03b8_ij| (deg)", "pairs")

    def series(run, pair):
        df = run.topics["/pairs"]
        return (df.index.to_numpy(), df[pair].to_numpy()) if pair in df else None
    return _panels(runs, [(p, _pair_name(p)) for p in pairs], series, tolerances, title, "|\u03b8_ij| (deg)", 2.3)


def fig_torque(run: Run, title="") -> Figure:
    """Commanded (before saturation) and applied torque, per satellite (rows) and body axis;
    above ENVELOPE_SATS satellites, per axis the median and the largest |u| over the swarm."""
    sats = run.satellites
    title = title or f"Torque commanded vs applied: {run.label}"
    if len(sats) > ENVELOPE_SATS:
        return _torque_envelope(run, sats, title)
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
            ax.plot(t, cmd[:, k], lw=0.6, color="tab:red", label="commanded (before the limit)",
                    gid=f"{run.label}|{sat}|cmd{k + 1}")
            ax.plot(t, app[:, k], lw=0.9, color="tab:blue", label="applied", gid=f"{run.label}|{sat}|u{k + 1}")
            ax.set_yscale("symlog", linthresh=1.0)
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.set_ylabel(f"u{k + 1}, body axis {k + 1} (N m)")
        axes[r, 0].set_title(f"{sat}: clipped in {100 * clipped:.1f} % of logged samples", fontsize=9, loc="left")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    _legend(fig, *axes[0, 0].get_legend_handles_labels(), [])
    return fig


def _torque_envelope(run, sats, title):
    dfs = [run.topics[f"/sat/{s}/state"] for s in sats]
    t = dfs[0].index.to_numpy()
    fig = new_figure(12, 6.5)
    axes = fig.subplots(3, 1, sharex=True)
    for k, ax in enumerate(axes, start=1):
        cmd = np.abs(np.column_stack([d[f"torque_cmd_B[{k}]"].to_numpy() for d in dfs]))
        app = np.abs(np.column_stack([d[f"torque_B[{k}]"].to_numpy() for d in dfs]))
        lo, hi = np.percentile(cmd, BAND, axis=1)
        ax.fill_between(t, lo, hi, color="tab:red", alpha=0.2, lw=0,
                        label=f"|commanded|, {BAND[0]}-{BAND[1]} % of the {len(sats)} satellites")
        ax.plot(t, app.max(axis=1), color="tab:blue", lw=2.2, alpha=0.6, label="|applied|, max", gid=f"{run.label}|u{k}|max")
        ax.plot(t, np.median(cmd, axis=1), color="tab:red", lw=1.2, label="|commanded|, median", gid=f"{run.label}|cmd{k}|median")
        ax.plot(t, cmd.max(axis=1), color="tab:red", lw=0.9, ls="--", label="|commanded|, max", gid=f"{run.label}|cmd{k}|max")
        ax.set_yscale("symlog", linthresh=1e-2)
        ax.set_ylabel(f"|u{k}| (N m)")
        ax.grid(True, lw=0.3, alpha=0.5)
        clipped = np.mean(np.any(cmd != app, axis=1))
        ax.text(0.99, 0.95, f"some satellite clipped in {100 * clipped:.1f} % of logged samples",
                transform=ax.transAxes, ha="right", va="top", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    _legend(fig, *axes[0].get_legend_handles_labels(), [])
    return fig


def _arrow(a, b) -> str:
    return f"{a} \u2192 {b}"


def fig_network(run: Run, title="") -> Figure:
    """Delay (clamped part marked) and weight k_j of every link over time; above
    ENVELOPE_LINKS links, the delays' envelope and the number of links up."""
    links = run.links
    title = title or f"Network: {run.label}"
    if len(links) > ENVELOPE_LINKS:
        return _network_envelope(run, links, title)
    fig = new_figure(11, 8)
    ax_d, ax_w = fig.subplots(2, 1, sharex=True)
    kmax = max([float(run.topics[f"/link/{a}/{b}"]["weight"].max()) for a, b in links] + [1e-12])
    for n, (a, b) in enumerate(links):
        df = run.topics[f"/link/{a}/{b}"]
        t = df.index.to_numpy()
        name = f"{a}->{b}"
        st = style(n)
        ax_d.plot(t, df["delay_s"].to_numpy(), lw=1.0, label=_arrow(a, b), gid=f"{run.label}|{name}|delay", **st)
        cl = df["clamped"].to_numpy(dtype=bool)
        if cl.any():
            ax_d.plot(t[cl], np.full(cl.sum(), -0.03 * (n + 1)), ls="none", marker="|", ms=4, color=st["color"])
        ax_w.step(t, n + 0.8 * df["weight"].to_numpy() / kmax, where="post", lw=0.9, color=st["color"],
                  gid=f"{run.label}|{name}|weight")
    ax_d.set_ylabel("delay in force (s)")
    ax_d.set_title("delays T_ij; ticks below 0, one row per link: the written delay is negative and clamped to 0",
                   fontsize=9)
    ax_d.grid(True, lw=0.3, alpha=0.5)
    ax_d.legend(ncols=1, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0), title="sender \u2192 receiver",
                title_fontsize=7, handlelength=3)
    ax_w.set_yticks(range(len(links)), [_arrow(a, b) for a, b in links], fontsize=7)
    for lab, n in zip(ax_w.get_yticklabels(), range(len(links))):
        lab.set_color(style(n)["color"])
    ax_w.set_title(f"weight k_j per link (step height {kmax:g} = link up; 0 = link down)", fontsize=9)
    ax_w.set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def _network_envelope(run, links, title):
    dfs = [run.topics[f"/link/{a}/{b}"] for a, b in links]
    t = dfs[0].index.to_numpy()
    delay = np.column_stack([d["delay_s"].to_numpy() for d in dfs])
    up = np.column_stack([d["weight"].to_numpy() > 0 for d in dfs])
    clamped = np.column_stack([d["clamped"].to_numpy(dtype=bool) for d in dfs])
    fig = new_figure(11, 7)
    ax_d, ax_w = fig.subplots(2, 1, sharex=True)
    lo, hi = np.percentile(delay, BAND, axis=1)
    ax_d.fill_between(t, lo, hi, color="tab:blue", alpha=0.25, lw=0, label=f"{BAND[0]}-{BAND[1]} % of the {len(links)} links")
    ax_d.plot(t, np.median(delay, axis=1), color="tab:blue", lw=1.4, label="median", gid=f"{run.label}|delay|median")
    ax_d.plot(t, delay.max(axis=1), color="tab:blue", lw=0.8, ls="--", label="largest", gid=f"{run.label}|delay|max")
    ax_d.plot(t, delay.min(axis=1), color="tab:blue", lw=0.8, ls=":", label="smallest", gid=f"{run.label}|delay|min")
    ax_d.set_ylabel("delay in force (s)")
    ax_d.grid(True, lw=0.3, alpha=0.5)
    ax_d.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax_d.set_title(f"delays over the {len(links)} links; {100 * clamped.mean():.1f} % of link-samples clamped to 0",
                   fontsize=9)
    ax_w.step(t, up.sum(axis=1), where="post", color="tab:green", lw=1.0, gid=f"{run.label}|links_up")
    ax_w.set_ylim(0, len(links) * 1.05)
    ax_w.set_ylabel("links up (k_j > 0)")
    ax_w.set_xlabel("time (s)")
    ax_w.grid(True, lw=0.3, alpha=0.5)
    ax_w.set_title(f"number of links up, of {len(links)}", fontsize=9)
    fig.suptitle(title)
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
