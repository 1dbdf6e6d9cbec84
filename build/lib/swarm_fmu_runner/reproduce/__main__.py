"""`make reproduce` (`python -m swarm_fmu_runner.reproduce`): every case of the paper, the sweeps, every figure.

1. runs every job of swarm_fmu_runner.reproduce.cases (the paper's cases with an MCAP each in
   out/reproduce/, then the torque-limit, step-size, switching-gain sweeps), N processes in
   parallel, in-process on the direct engine (bit-identical to the FMU engine, ~2x faster;
   one FMU-engine run checks that);
2. writes out/reproduce/results.json (every measure of every run);
3. draws the paper's figures and the sweep figures into docs/figures/;
4. writes the tables of docs/reproduction-tables.md;
and prints the total wall time.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from . import cases as rc

#: defaults, relative to the working folder (make reproduce runs in the repository's root)
SCENARIOS, OUT = Path("scenarios"), Path("out") / "reproduce"
FIGURES, TABLES = Path("docs") / "figures", Path("docs") / "reproduction-tables.md"
REMARK7_CANDIDATES = ((1, 1, 5 / 7), (0.6, 0.8, 5 / 7), (1.2, 1.6, 5 / 7), (1, 1, 0.6), (1, 1, 0.8), (1, 1, 0.9))


def _work(job: rc.Job, out_dir: str) -> dict:
    from ..assemble import run_case
    out = Path(out_dir) / f"{job.key}.mcap" if job.mcap else None
    try:
        r = run_case(job.path, job.overrides, out=out, engine=job.engine, tolerances=rc.TOLERANCES)
    except Exception as e:       # a broken job is reported, the others still run
        r = {"status": f"error: {type(e).__name__}: {e}", "wall_s": 0.0}
    r.update(key=job.key, group=job.group, param=job.param, meta=job.meta, scenario_file=job.scenario)
    return r


def run_jobs(jobs, out_dir: Path, workers: int) -> dict:
    """Run every distinct job once (identical runs of different sweeps share one run)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {}
    unique, aliases = rc.dedupe(jobs)
    print(f"reproduce: {len(jobs)} runs, {len(unique)} distinct, on {workers} processes into {out_dir}/", flush=True)
    order = sorted(unique, key=lambda j: -j.cost())         # longest first: the pool ends together
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futures = {ex.submit(_work, j, str(out_dir)): j for j in order}
        done = 0
        for fut in as_completed(futures):
            r = fut.result()
            results[r["key"]] = r
            done += 1
            print(f"  [{done:3d}/{len(unique)}] {r['key']:<34} {r['wall_s']:6.1f} s  {r['status']}", flush=True)
    for j in jobs:
        if j.key in aliases:
            r = dict(results[aliases[j.key]], key=j.key, group=j.group, param=j.param, meta=j.meta,
                     scenario_file=j.scenario, same_run_as=aliases[j.key], mcap=None)
            results[j.key] = r
    return {j.key: results[j.key] for j in jobs}


def paper_figures(out_dir: Path, fig_dir: Path) -> list[Path]:
    from swarm_fmu import plots
    written = []
    for stem, (n_e, n_p), title, cases in rc.PAPER_FIGURES:
        for limited in (True, False):
            keys = cases if limited else tuple(c.replace("paper", "paper-nolimit", 1) for c in cases)
            labels = [rc.FIGURE_LABELS[stem][c] for c in cases]
            runs = plots.load_runs([out_dir / f"{k}.mcap" for k in keys], labels=labels)
            tag = "limit" if limited else "nolimit"
            what = "|u_k| \u2264 1 N m (as in the paper)" if limited else "no torque limit"
            written.append(plots.save(plots.fig_theta_e(runs, rc.MAIN_TOLS, f"Fig. {n_e} ({title}), {what}: relative attitude errors"),
                                      fig_dir / f"fig{n_e:02d}_theta_e_{tag}.png"))
            written.append(plots.save(plots.fig_theta_ij(runs, rc.MAIN_TOLS, f"Fig. {n_p} ({title}), {what}: attitude maintenance errors"),
                                      fig_dir / f"fig{n_p:02d}_theta_ij_{tag}.png"))
            if stem == "fig03-04":
                run = runs[0]                  # h = 10 ms
                written.append(plots.save(plots.fig_torque(run, f"Scenario 1, {what}, h = 10 ms: torque commanded (before the limit) and applied"),
                                          fig_dir / f"torque_{keys[0]}.png"))
                if limited:
                    written.append(plots.save(plots.fig_network(run, "Scenario 1's network: the delays and the switching weights of its 12 links"),
                                              fig_dir / "network_paper.png"))
    for kind, n in (("l", 1), ("t", 2)):
        for a, b in ((1.0, 1.0), (0.6, 0.8)):
            suffix = "" if a == 1.0 else "_a0.6_b0.8"
            written.append(plots.save(plots.fig_remark7(kind, a, b, 5 / 7), fig_dir / f"fig{n:02d}_remark7{suffix}.png"))
    return written


def sweep_figures(results, fig_dir: Path) -> list[Path]:
    from swarm_fmu import plots
    from . import figures as ps
    return [plots.save(ps.fig_sweep_umax(results), fig_dir / "sweep_umax.png"),
            plots.save(ps.fig_sweep_h(results), fig_dir / "sweep_h.png"),
            plots.save(ps.fig_sweep_d0(results), fig_dir / "sweep_d0.png"),
            plots.save(ps.fig_sweep_ki(results), fig_dir / "sweep_ki.png"),
            plots.save(ps.fig_tolerance(results, tolerance_keys(), rc.TOLERANCES), fig_dir / "tolerance.png")]


def tolerance_keys() -> list[str]:
    return [c.replace("paper", "paper-nolimit", 1) for c in rc.CASES] + ["paper-k0"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_runner.reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=str(SCENARIOS), help="the scenario files (default scenarios/)")
    ap.add_argument("--out", default=str(OUT), help="runs and results.json (default out/reproduce/)")
    ap.add_argument("--figures", default=str(FIGURES), help="figures (default docs/figures/)")
    ap.add_argument("--tables", default=str(TABLES), help="generated tables (default docs/reproduction-tables.md)")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="parallel processes (default 2)")
    ap.add_argument("--figures-only", action="store_true", help="reuse out/reproduce/results.json and MCAPs")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    out, figs = Path(args.out), Path(args.figures)
    info = out / "run-info.json"          # the wall time of the runs, for a later --figures-only
    if args.figures_only:
        results = json.loads((out / "results.json").read_text())
        t_runs = json.loads(info.read_text())["runs_wall_s"] if info.is_file() else float("nan")
    else:
        jobs = rc.all_jobs(args.scenarios)
        results = run_jobs(jobs, out, args.jobs)
        (out / "results.json").write_text(json.dumps(results, indent=1))
        t_runs = time.perf_counter() - t0
        info.write_text(json.dumps({"runs_wall_s": t_runs, "processes": args.jobs, "runs": len(jobs)}))
    t1 = time.perf_counter()
    print(f"reproduce: runs done in {time.perf_counter() - t0:.0f} s; figures into {figs}/", flush=True)
    figs.mkdir(parents=True, exist_ok=True)
    written = paper_figures(out, figs) + sweep_figures(results, figs)
    from .demand import demand_table
    from .tables import write_tables
    from swarm_fmu.scenario.loader import load_scenario
    write_tables(results, args.tables, rc.TOLERANCES, tolerance_keys(), REMARK7_CANDIDATES,
                 demand_table(load_scenario(Path(args.scenarios) / "paper.yaml")), t_runs + time.perf_counter() - t1)
    bad = [k for k, r in results.items() if r["status"] != "ok"]
    print(f"reproduce: {len(written)} figures, tables in {args.tables}" + (f"; FAILED runs: {bad}" if bad else ""))
    print(f"reproduce: total wall time {time.perf_counter() - t0:.1f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
