"""Figures of the reproduction's sweeps (docs/reproduction.md), one function per figure.

Input is `results`: {job key: run_case result + "group", "param", "meta"} as written by
swarm_fmu_runner.reproduce into out/reproduce/results.json. Settling is the whole swarm's (the latest
over every |theta_ei| and |theta_ij|, runs.swarm_settling); a run that has not settled is drawn
as an open marker at the end of its run (its t_end).
"""
from __future__ import annotations

import numpy as np

from swarm_fmu.plots import new_figure
from .measures import band, swarm_floor, swarm_settling

PAPER_CLAIMS = ((38.0, "paper: Scenario 1, 38 s"), (50.0, "paper: a, b doubled, 50 s"),
                (55.0, "paper: no coordination, 55 s"))


def _group(results, group, base):
    rows = [r for r in results.values() if r["group"] == group and r["meta"].get("base") == base]
    return sorted(rows, key=lambda r: (r["param"] is None, r["param"] if r["param"] is not None else 0))


def _claims(ax, which=(0, 2)):
    for k in which:
        y, text = PAPER_CLAIMS[k]
        ax.axhline(y, color="0.35", lw=0.8, ls=":")
        ax.text(1.0, y, " " + text, transform=ax.get_yaxis_transform(), fontsize=7, va="center", color="0.3")


def _settle_line(ax, xs, rows, tol, label, style, results=None):
    """Plot settling vs x; a run that has not settled as an open marker at its t_end. With
    `results`, a point that has an ensemble (cases.BAND_KEYS) gets its band as a bar."""
    ys = [swarm_settling(r, tol) for r in rows]
    ok = [(x, y) for x, y in zip(xs, ys) if y is not None]
    bad = [(x, r["t_end"]) for x, y, r in zip(xs, ys, rows) if y is None]
    line, = ax.plot([p[0] for p in ok], [p[1] for p in ok], style, label=label, gid=label)
    if bad:
        ax.plot([b[0] for b in bad], [b[1] for b in bad], ls="none", marker=style[-1] if style[-1] in "os^vD" else "o",
                mfc="none", color=line.get_color(), ms=9)
    if results is not None:
        for x, r in zip(xs, rows):
            key = r.get("same_run_as") or r.get("key")
            members = [k for k in (r.get("key"), key) if k in results and
                       any(v.get("group") == "band" and v["meta"].get("base") == k for v in results.values())]
            if not members:
                continue
            _, vals, _ = band(results, members[0], tol)
            done = [v for v in vals if v is not None]
            if done:
                ax.errorbar([x], [(min(done) + max(done)) / 2], yerr=[[(max(done) - min(done)) / 2]], fmt="none",
                            ecolor=line.get_color(), elinewidth=1.2, capsize=4, gid=f"{label}|band|{x}")
            if len(done) < len(vals):
                ax.plot([x], [r["t_end"]], ls="none", marker="x", color=line.get_color(), ms=7)
    return ys


def fig_sweep_umax(results, tol=0.01) -> "Figure":
    """Settling time (and the share of steps saturated) against the torque limit u_max."""
    fig = new_figure(10, 7)
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    top = 300.0
    for base, style, label in (("paper", "-o", "Scenario 1 (coordinated)"), ("paper-k0", "--s", "no coordination")):
        rows = _group(results, "umax", base)
        vals = [r["param"] for r in rows]
        finite = [v for v in vals if v is not None]
        none_x = max(finite) * 3 if finite else 1.0
        xs = [v if v is not None else none_x for v in vals]
        _settle_line(ax, xs, rows, tol, f"{label}, settling to {tol:g} deg", style, results)
        share = [np.mean([m["saturated_share"] for m in r["satellites"].values()]) * 100 for r in rows]
        ax2.plot(xs, share, style, label=label)
    ax.set_xscale("log")
    ax.set_ylim(0, top * 1.05)
    ax.axhline(100, color="tab:red", lw=0.8, ls="--")
    ax.text(0.01, 100, " end of the paper's 100 s runs", transform=ax.get_yaxis_transform(), fontsize=7,
            va="bottom", color="tab:red")
    _claims(ax)
    ax.set_ylabel("settling time (s)")
    ax.set_title("h = 0.01 s; coordinated: 300 s runs, no coordination: 100 s runs; open marker: not settled\n"
                 f"bars: min-max over the ensemble ({ENSEMBLE_TEXT})", fontsize=8)
    ax.legend(fontsize=8, loc="upper right")
    ax2.set_ylabel("steps with |u_cmd,k| > u_max (%)")
    ax2.set_xlabel("torque limit u_max (N m per axis); rightmost point: no limit")
    ticks = sorted({r["param"] for r in results.values() if r["group"] == "umax" and r["param"] is not None})
    ax2.set_xticks(ticks + [max(ticks) * 3], [f"{t:g}" for t in ticks] + ["none"])
    ax2.grid(True, lw=0.3, alpha=0.5)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.suptitle("Torque-limit sweep: the paper's |u_k| \u2264 1 N m is the cause of the non-settling")
    return fig


def floor_slope(results, base="paper-nolimit") -> float:
    """Exponent p of the least-squares fit floor ~ h^p over the step-size sweep."""
    rows = _group(results, "h", base)
    hs = np.array([r["param"] for r in rows], float)
    fl = np.array([swarm_floor(r) for r in rows], float)
    return float(np.polyfit(np.log(hs), np.log(fl), 1)[0])


def fig_sweep_h(results, tol=0.01) -> "Figure":
    """Error floor (unlimited) and settling time (both) against the control period h."""
    fig = new_figure(11, 4.8)
    ax_f, ax_s = fig.subplots(1, 2)
    rows = _group(results, "h", "paper-nolimit")
    hs = np.array([r["param"] for r in rows], float)
    ax_f.loglog(hs, [swarm_floor(r) for r in rows], "--s", color="tab:orange", label="max |theta_e| over the last 10 s")
    ax_f.loglog(hs, [max(m["floor_median_deg"] for m in r["satellites"].values()) for r in rows], ":s",
                color="tab:orange", mfc="none", label="median |theta_e| over the last 10 s")
    p = floor_slope(results)
    c = np.exp(np.mean(np.log([swarm_floor(r) for r in rows]) - p * np.log(hs)))
    ax_f.loglog(hs, c * hs ** p, color="0.6", lw=0.8, label=f"fit: floor ~ h^{p:.2f}")
    ax_f.axhline(1e-5, color="0.35", ls=":", lw=0.8)
    ax_f.text(0.01, 1e-5, " paper's figures: ~1e-5 deg", transform=ax_f.get_yaxis_transform(), fontsize=7,
              va="bottom")
    ax_f.set_xlabel("control period h (s)")
    ax_f.set_ylabel("final error floor (deg), no torque limit")
    ax_f.set_title("|u| \u2264 1 N m: never settles within 100 s, so it has no floor", fontsize=9)
    ax_f.legend(fontsize=7)
    ax_f.grid(True, which="both", lw=0.3, alpha=0.5)
    for base, style, label in (("paper", "-o", "|u| \u2264 1 N m"), ("paper-nolimit", "--s", "no limit")):
        _settle_line(ax_s, [r["param"] for r in _group(results, "h", base)], _group(results, "h", base),
                     tol, label, style)
    ax_s.set_xscale("log")
    ax_s.set_xlabel("control period h (s)")
    ax_s.set_ylabel(f"settling time to {tol:g} deg (s)")
    ax_s.set_ylim(0, 110)
    _claims(ax_s, (0,))
    ax_s.legend(fontsize=7, loc="center left")
    ax_s.grid(True, which="both", lw=0.3, alpha=0.5)
    ax_s.set_title("100 s runs; open marker at 100 s: not settled", fontsize=9)
    fig.suptitle("Step-size sweep: the floor is the sgn chattering (shrinks with h); |u| \u2264 1 N m settles at no h in 100 s")
    return fig


ENSEMBLE_TEXT = "h = 0.02 s, 2 substeps, four 1e-12 changes of an initial state"
KI_ZERO_X = 0.004       #: where k^i = 0 (no links) sits on the log axis of the k^i sweep


def fig_sweep_ki(results, tol=0.01) -> "Figure":
    """Settling time against the coordination weight k^i (k^j = 2/3 k^i), with and without the
    limit; bars: the band over the ensemble of truncation-level changes (cases.ENSEMBLE)."""
    fig = new_figure(10, 5.5)
    ax = fig.subplots()
    for base, style, label in (("paper", "-o", "|u| \u2264 1 N m (300 s runs)"),
                               ("paper-nolimit", "--s", "no limit (100 s runs)")):
        rows = _group(results, "ki", base)
        xs = [r["param"] or KI_ZERO_X for r in rows]
        ys = _settle_line(ax, xs, rows, tol, label, style, results)
        for x, y in zip(xs, ys):
            if y is not None:
                ax.annotate(f"{y:.1f}", (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7)
    ax.set_xscale("log")
    ticks = sorted({r["param"] for r in results.values() if r["group"] == "ki"})
    ax.set_xticks([t or KI_ZERO_X for t in ticks], ["0\n(no links)" if t == 0 else f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlim(KI_ZERO_X / 1.6, max(ticks) * 1.6)
    ax.set_xlabel("$k^i$ on every link ($k^j$ = 2/3 $k^i$ while the link is up; 0 = no coordination: no links)")
    ax.set_ylabel(f"swarm settling time to {tol:g} deg (s)")
    ax.set_ylim(0, 320)
    _claims(ax)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"bars: min-max over the ensemble ({ENSEMBLE_TEXT}); open marker at t_end: not settled", fontsize=8)
    lim = [(swarm_settling(r, tol), r["param"]) for r in _group(results, "ki", "paper")]
    done = [(y, k) for y, k in lim if y is not None]
    best = f"$k^i$ = {min(done)[1]:g}: {min(done)[0]:.1f} s; " if done else ""
    fig.suptitle(f"Coordination weight $k^i$: with the 1 N m limit weak coordination is fastest "
                 f"({best}the paper says 38 s), strong coordination slow")
    return fig


def fig_sweep_d0(results, tol=0.01) -> "Figure":
    """Settling time and error floor against the switching gain d0 (x the `d0: auto` default, docs/model.md)."""
    fig = new_figure(11, 4.8)
    ax_s, ax_f = fig.subplots(1, 2)
    spec = (("paper-nolimit", "-o", "coordinated, no limit"), ("paper-nolimit-k0", "--s", "no coordination, no limit"),
            ("paper", "-^", "coordinated, |u| \u2264 1 N m (300 s)"), ("paper-k0", "--v", "no coordination, |u| \u2264 1 N m (300 s)"))
    for base, style, label in spec:
        rows = _group(results, "d0", base)
        xs = [r["param"] for r in rows]
        ys = _settle_line(ax_s, xs, rows, tol, label, style)
        fl = [swarm_floor(r) if y is not None else np.nan for r, y in zip(rows, ys)]
        ax_f.loglog(xs, fl, style, label=label)
    for ax in (ax_s, ax_f):
        ax.set_xscale("log", base=2)
        ax.set_xticks(sorted({r["param"] for r in results.values() if r["group"] == "d0"}))
        ax.get_xaxis().set_major_formatter("{x:g}")
        ax.set_xlabel("d0 / d0(auto)")
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax_s.set_ylim(0, 320)
    ax_s.set_ylabel(f"settling time to {tol:g} deg (s)")
    _claims(ax_s)
    ax_s.legend(fontsize=7, loc="upper right")
    ax_f.set_ylabel("final error floor (deg)")
    ax_f.legend(fontsize=7)
    fig.suptitle("Switching-gain sweep (h = 0.01 s): d0 sets the uncoordinated reaching time and the floor")
    return fig


def fig_tolerance(results, keys, tolerances) -> "Figure":
    """Settling time against the tolerance for the given cases (the tolerance choice)."""
    from swarm_fmu.plots import style
    from .cases import case_label
    fig = new_figure(10, 6)
    ax = fig.subplots()
    for n, key in enumerate(keys):
        r = results[key]
        ys = [swarm_settling(r, t) for t in tolerances]
        ax.plot(tolerances, [np.nan if y is None else y for y in ys], marker="o", ms=4, label=case_label(key), gid=key,
                **style(n))
    ax.set_xscale("log")
    ax.invert_xaxis()
    ax.set_yscale("log")
    ax.set_ylim(2, 150)
    _claims(ax, (0, 1, 2))
    ax.set_xlabel("tolerance (deg)")
    ax.set_ylabel("settling time, whole swarm (s)")
    ax.grid(True, which="both", lw=0.3, alpha=0.5)
    ax.legend(fontsize=7, ncols=2)
    ax.set_title("a missing point: not settled within the 100 s run at that tolerance (held for 1 s before the end)", fontsize=9)
    fig.suptitle("Tolerance choice: no tolerance turns the measured times into the paper's")
    return fig
