"""`swarm-fmu plot RUN.mcap [RUN2.mcap ...] -o DIR` and `swarm-fmu plot --remark7 -o DIR`.

From runs (overlaid, labelled by --label, else by their scenario name and what differs
between runs of one scenario, e.g. "paper (h = 1 ms)"): theta_e.png (|theta_ei| per satellite,
the paper's Figs. 3/5/7/9), theta_ij.png (|theta_ij| per pair, Figs. 4/6/8/10), and per run
torque_<label>.png (commanded vs applied) and network_<label>.png (delays and weights).
Above 8 satellites (28 pairs, 12 links) the figures draw envelopes (median, worst, the 10-90 %
band) and the worst three by name instead of one curve per member (swarm_fmu.plots).
With --remark7: fig1_remark7_tl_tf.png and fig2_remark7_tt_tf.png (Figs. 1 and 2).
"""
import re
import sys


def register(sub):
    p = sub.add_parser("plot", help="plot runs (MCAP) like the paper's figures, or Remark 7's Figs. 1-2")
    p.add_argument("runs", nargs="*", metavar="RUN.mcap", help="runs to overlay (a sweep's summary.csv: the settling-time histogram)")
    p.add_argument("-o", "--out", required=True, help="output folder for the PNG files")
    p.add_argument("--prefix", default="", help="prefix of every file name written")
    p.add_argument("--tol", type=float, nargs="+", default=[1.0, 0.1, 0.01], metavar="DEG",
                   help="tolerance lines, deg (default 1 0.1 0.01)")
    p.add_argument("--title", default="", help="title of the error figures")
    p.add_argument("--label", action="append", default=None, metavar="TEXT",
                   help="legend label of a run, once per RUN.mcap in order (default: the scenario name)")
    p.add_argument("--no-per-run", action="store_true", help="only the overlaid error figures")
    p.add_argument("--remark7", action="store_true", help="also Figs. 1 and 2 from Remark 7's closed forms")
    p.add_argument("--a", type=float, default=1.0, help="Remark 7: a (default 1, see docs/reproduction.md)")
    p.add_argument("--b", type=float, default=1.0, help="Remark 7: b (default 1)")
    p.add_argument("--alpha", type=_fraction, default=5 / 7, help="Remark 7: alpha (default 5/7)")
    p.set_defaults(func=run)


def _fraction(text: str) -> float:
    if "/" in text:
        num, den = text.split("/", 1)
        return float(num) / float(den)
    return float(text)


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", label).strip("_") or "run"


def run(args) -> int:
    from pathlib import Path
    from swarm_fmu import plots
    if not args.runs and not args.remark7:
        print("swarm-fmu plot: give one or more RUN.mcap files, or --remark7", file=sys.stderr)
        return 2
    missing = [r for r in args.runs if not Path(r).is_file()]
    if missing:
        print(f"swarm-fmu plot: no such file: {', '.join(missing)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    written = []
    tables = [r for r in args.runs if Path(r).suffix in (".csv", ".parquet")]   # sweep summaries
    args.runs = [r for r in args.runs if r not in tables]
    if tables:
        from swarm_fmu_runner.sweep import plots as sweep_plots
        for t in tables:
            name = f"{args.prefix}settling-times.png" if len(tables) == 1 else f"{args.prefix}{Path(t).parent.name}-settling-times.png"
            written.append(sweep_plots.settling_histogram(t, out / name, title=args.title or ""))
    if args.label and len(args.label) != len(args.runs):
        print(f"swarm-fmu plot: {len(args.label)} --label for {len(args.runs)} runs (give one per RUN.mcap)",
              file=sys.stderr)
        return 2
    if args.runs:
        runs = plots.load_runs(args.runs, labels=args.label)
        pre = args.prefix
        title = args.title
        written.append(plots.save(plots.fig_theta_e(runs, args.tol, title and f"{title}: relative attitude errors"),
                                  out / f"{pre}theta_e.png"))
        written.append(plots.save(plots.fig_theta_ij(runs, args.tol, title and f"{title}: attitude maintenance errors"),
                                  out / f"{pre}theta_ij.png"))
        if not args.no_per_run:
            for r in runs:
                written.append(plots.save(plots.fig_torque(r), out / f"{pre}torque_{_slug(r.label)}.png"))
                if r.links:
                    written.append(plots.save(plots.fig_network(r), out / f"{pre}network_{_slug(r.label)}.png"))
    if args.remark7:
        for kind, name in (("l", "fig1_remark7_tl_tf.png"), ("t", "fig2_remark7_tt_tf.png")):
            fig = plots.fig_remark7(kind, args.a, args.b, args.alpha)
            written.append(plots.save(fig, out / f"{args.prefix}{name}"))
    for p in written:
        print(p)
    return 0
