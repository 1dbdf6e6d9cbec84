"""swarm-run's end-of-run table: settling, final error, commanded and applied torque peaks."""
from __future__ import annotations


def _fmt_time(x):
    return "not settled" if x is None else f"{x:.2f} s"


SATURATED_NOTE = 0.95      #: a satellite saturated in this share of the steps or more gets the note


def _num(x, fmt):
    return "" if x is None or x != x else format(x, fmt)


def print_summary(rows, tolerances, wall, sim_time, out, build_s=0.0, built=""):
    """The end-of-run table (``build_s``: the time ``built``, what the run needed first built, took
    to build before the run: said on a line of its own, not in the wall time). Torques: `peak cmd` is the largest |u| component the law commands
    (before the limit), `peak applied` the largest the dynamics gets (after the limit and any
    actuator fault); `saturated`: share of the steps in which the command exceeds u_max."""
    head = ["", *[f"settle {tol:g} deg" for tol in tolerances], "final deg",
            "peak cmd |u| N.m", "peak applied |u| N.m", "saturated"]
    body = []
    for r in rows:
        sat = r["saturated_share"]
        body.append([r["name"], *[_fmt_time(x) for x in r["settling"]], f"{r['final_deg']:.3g}",
                     _num(r["peak_torque"], ".3g"), _num(r.get("peak_applied_torque"), ".3g"),
                     "" if sat != sat else f"{100 * sat:.1f} %"])
    widths = [max(len(str(row[i])) for row in [head] + body) for i in range(len(head))]
    for row in [head] + body:
        print("  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(row, widths))))
    mostly = [r["name"] for r in rows if r["saturated_share"] == r["saturated_share"]
              and r["saturated_share"] >= SATURATED_NOTE]
    if mostly:
        print(f"note: the torque limit clips the command in >= {100 * SATURATED_NOTE:.0f} % of the steps"
              f" ({', '.join(mostly)}): the run shows the actuator limit more than the law; without the"
              " limit: scenarios/paper-nolimit.yaml (the paper), --set controller.u_max=null (any scenario)")
    from swarm_fmu.analysis import settling_rule
    print(f"settle: {settling_rule()}")
    print(f"wall time {wall:.2f} s for {sim_time:g} s simulated (real-time factor {sim_time / wall:.1f}x); log: {out}")
    if build_s:
        print(f"before the run: built {built} in {build_s:.1f} s (not in the wall time; kept in the build"
              " cache, so later runs skip it)")
