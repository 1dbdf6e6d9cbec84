"""The measured numbers of `make reproduce` as Markdown tables (docs/reproduction-tables.md).

Every number here comes from out/reproduce/results.json of the same run; docs/reproduction.md
quotes them. Settling times are `analysis.settling_time` on every step of h; "swarm" = the
latest over all |theta_ei| and |theta_ij|; "—" = not settled by the end of the run.
"""
from __future__ import annotations

import numpy as np

from .cases import CASES, MAIN_TOLS
from .measures import band, band_text, swarm_floor, swarm_settling, worst


def _t(x) -> str:
    return "—" if x is None else f"{x:.2f}"


def _g(x) -> str:
    return f"{x:.3g}"


def _sat(r) -> str:
    return f"{100 * np.mean([m['saturated_share'] for m in r['satellites'].values()]):.0f} %"


def cases_table(results) -> str:
    tols = " / ".join(f"{t:g}" for t in MAIN_TOLS)
    out = [f"| case | h (s) | θ_e settles to {tols} deg (s) | θ_ij settles to {tols} deg (s) "
           "| θ_e floor (deg) | θ_ij floor (deg) | θ_ij IAE, mean over pairs (deg s) | steps saturated |",
           "|---|---|---|---|---|---|---|---|"]
    for name in CASES:
        for key in (name, name.replace("paper", "paper-nolimit", 1)):
            r = results[key]
            e = " / ".join(_t(worst(r, "satellites", "settling", t)) for t in MAIN_TOLS)
            p = " / ".join(_t(worst(r, "pairs", "settling", t)) for t in MAIN_TOLS)
            iae = np.mean([m["iae_deg_s"] for m in r["pairs"].values()])
            out.append(f"| `{key}` | {r['h']:g} | {e} | {p} | {_g(swarm_floor(r))} | {_g(swarm_floor(r, 'pairs'))} "
                       f"| {iae:.0f} | {_sat(r)} |")
    return "\n".join(out) + "\n"


def members_table(result, tol=0.01) -> str:
    """Settling of each satellite and pair of one run."""
    names = list(result["satellites"]) + list(result["pairs"])
    vals = [m["settling"][repr(float(tol))] for m in list(result["satellites"].values()) + list(result["pairs"].values())]
    return ("| " + " | ".join(names) + " |\n|" + "---|" * len(names) + "\n| "
            + " | ".join(_t(v) for v in vals) + " |\n")


def sweep_table(results, group, base, param_name, tols=MAIN_TOLS) -> str:
    rows = sorted((r for r in results.values() if r["group"] == group and r["meta"].get("base") == base),
                  key=lambda r: (r["param"] is None, r["param"] or 0))
    head = f"| {param_name} | t_end (s) | " + " | ".join(f"swarm settles to {t:g} deg (s)" for t in tols)
    out = [head + " | θ_e floor (deg) | steps saturated |", "|---" * (4 + len(tols)) + "|"]
    for r in rows:
        p = "none" if r["param"] is None else f"{r['param']:g}"
        cells = " | ".join(_t(swarm_settling(r, t)) for t in tols)
        fl = _g(swarm_floor(r)) if swarm_settling(r, tols[-1]) is not None else f"({_g(swarm_floor(r))})"
        out.append(f"| {p} | {r['t_end']:g} | {cells} | {fl} | {_sat(r)} |")
    return "\n".join(out) + "\n"


def tolerance_table(results, keys, tolerances) -> str:
    out = ["| case | " + " | ".join(f"{t:g}" for t in tolerances) + " |", "|---" * (1 + len(tolerances)) + "|"]
    for k in keys:
        out.append(f"| `{k}` | " + " | ".join(_t(swarm_settling(results[k], t)) for t in tolerances) + " |")
    return "\n".join(out) + "\n"


def engine_check(results) -> str:
    a, b = results["paper"], results["engine:paper:fmu"]
    if b["status"] != "ok":
        return f"Scenario 1 on the FMU engine could not be checked: {b['status']}\n"
    same = all(a[g][n][k] == b[g][n][k] for g in ("satellites", "pairs") for n in a[g]
               for k in ("settling", "final_deg", "floor_deg", "iae_deg_s"))
    return (f"Scenario 1 on the FMU engine: {'identical' if same else 'DIFFERENT'} measures to the direct engine "
            f"(wall {b['wall_s']:.1f} s FMU vs {a['wall_s']:.1f} s direct, MCAP writing included in the latter).\n")


def remark7_fit_table(candidates, mus=(1e-1, 1e-3, 1e-5, 1e-7)) -> str:
    from swarm_fmu.plots import remark7_data, PAPER_REMARK7_TOP
    out = ["| a | b | α | max T_l − T_f (s), paper's axis 0–20 | max T_t − T_f (s), paper's axis 0–10 | fits both axes |",
           "|---|---|---|---|---|---|"]
    for a, b, al in candidates:
        ml = max(float(np.max(d)) for _, d in remark7_data("l", a, b, al, mus).values())
        mt = max(float(np.max(d)) for _, d in remark7_data("t", a, b, al, mus).values())
        fit = ml <= PAPER_REMARK7_TOP["l"] and mt <= PAPER_REMARK7_TOP["t"] and ml > 10 and mt > 5
        out.append(f"| {a:g} | {b:g} | {al:.4g} | {ml:.2f} | {mt:.2f} | {'yes' if fit else 'no'} |")
    return "\n".join(out) + "\n"


def identity_check(results, a="paper", b="paper-k6-4") -> str:
    same = all(results[a][g][n] == results[b][g][n] for g in ("satellites", "pairs") for n in results[a][g])
    return (f"`{b}` vs `{a}` (both run): {'identical measures, as they must be' if same else 'DIFFERENT (a bug)'}.\n")


def aliases_note(results) -> str:
    same = sorted((k, r["same_run_as"]) for k, r in results.items() if r.get("same_run_as"))
    if not same:
        return ""
    return ("\nSweep points that are the same validated scenario as another job (same satellites, reference, "
            "network on the time grid, h, t_end, engine) are run once and reported under both keys: "
            + "; ".join(f"`{k}` = `{v}`" for k, v in same) + ".\n")


READING_ROWS = (("Scenario 1: both errors settle in 38 s", "reading:paper:1", "38 s"),
                ("disturbances × 2: \"no obvious variety\"", "reading:paper-dist2:1", "≈ 38 s"),
                ("a, b doubled: settling 38 → 50 s", "reading:paper-ab:1", "50 s"),
                ("k^i, k^j halved: tracking \"not influenced\"", "reading:paper:0.5", "≈ 38 s"),
                ("k^i = k^j = 0: settling 55 s", "paper-k0", "55 s"))


def reading_table(results, tols=MAIN_TOLS) -> str:
    """The paper's Scenario-1 family under the weak-coordination reading (k^i = 0.1, |u| <= 1 N m)."""
    out = ["| paper's claim | run | k^i | paper | swarm settles to " + " / ".join(f"{t:g}" for t in tols) + " deg (s) |",
           "|---|---|---|---|---|"]
    for claim, key, paper in READING_ROWS:
        if key not in results:
            continue
        r = results[key]
        ki = 0 if key == "paper-k0" else r["param"]
        out.append(f"| {claim} | `{key}` | {ki:g} | {paper} | "
                   + " / ".join(_t(swarm_settling(r, t)) for t in tols) + " |")
    return "\n".join(out) + "\n"


def band_table(results, keys, members, robust_s, tols=MAIN_TOLS) -> str:
    """Swarm settling of each key at h = 0.01 s and its band over the ensemble (the base run and
    each truncation-level change), per tolerance."""
    head = ("| run | t_end (s) | " + " | ".join(f"{t:g} deg: h = 0.01 s / band over {1 + len(members)} runs / robustness"
                                              for t in tols) + " |")
    out = [head, "|---" * (2 + len(tols)) + "|"]
    for key in keys:
        if key not in results:
            continue
        cells = []
        for t in tols:
            b, vals, _ = band(results, key, t)
            rng, verdict = band_text(vals, robust_s)
            cells.append(f"{_t(b)} / {rng} / {verdict}")
        out.append(f"| `{key}` | {results[key]['t_end']:g} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def band_members_table(results, keys, members, tol=0.01) -> str:
    """Swarm settling to `tol` of every ensemble member of each key: which change moves it."""
    names = ["base"] + [n for n, _ in members]
    out = ["| run | " + " | ".join("h = 0.01 s (base)" if n == "base" else f"`{n}`" for n in names) + " |",
           "|---" * (1 + len(names)) + "|"]
    for key in keys:
        if key not in results:
            continue
        _, _, got = band(results, key, tol)
        out.append(f"| `{key}` | " + " | ".join(_t(got.get(n)) for n in names) + " |")
    return "\n".join(out) + "\n"


def write_tables(results, path, tolerances, tol_keys, remark7_candidates, demand_md: str, wall: float) -> None:
    from swarm_fmu.analysis import settling_rule
    from .cases import BAND_KEYS, ENSEMBLE, ROBUST_S
    from .figures import floor_slope
    parts = ["# Reproduction: measured numbers\n\n",
             "Generated by `make reproduce` (`python -m swarm_fmu_runner.reproduce`); do not edit by hand. "
             "Every run: direct engine, RK4. Settling times are `swarm_fmu.analysis.settling_time`: "
             + settling_rule() + ". \"Swarm\" settling is the latest over every |θ_ei| and |θ_ij|. "
             "Floor = max error over the last 10 s of the run; \"—\" = not settled by the end of the run; "
             "a floor in parentheses belongs to a run that has not settled. "
             "The narrative is docs/reproduction.md.\n\n",
             f"Wall time of the `make reproduce` that wrote these numbers (runs, figures, tables): {wall:.0f} s.\n\n",
             "## The paper's cases (t_end = 100 s)\n\n", cases_table(results),
             "\nPer member, Scenario 1 without the limit, 0.01 deg:\n\n", members_table(results["paper-nolimit"]),
             "\nPer member, no coordination without the limit, 0.01 deg:\n\n", members_table(results["paper-nolimit-k0"]),
             "\nPer member, no coordination with |u| <= 1, 0.01 deg:\n\n", members_table(results["paper-k0"]),
             "\n", engine_check(results), "\n", identity_check(results), "\n",
             identity_check(results, "paper-nolimit", "paper-nolimit-k6-4"), aliases_note(results),
             "\n## Torque-limit sweep (h = 0.01 s)\n\nScenario 1:\n\n", sweep_table(results, "umax", "paper", "u_max (N m)"),
             "\nNo coordination:\n\n", sweep_table(results, "umax", "paper-k0", "u_max (N m)"),
             "\n## Step-size sweep\n\nWith |u| <= 1 N m:\n\n", sweep_table(results, "h", "paper", "h (s)"),
             "\nWithout the limit:\n\n", sweep_table(results, "h", "paper-nolimit", "h (s)"),
             f"\nLeast-squares fit of the floor without the limit: floor ~ h^{floor_slope(results):.2f}. Median "
             "|θ_e| over the last 10 s (max over satellites): "
             + ", ".join(f"h = {r['param']:g}: {max(m['floor_median_deg'] for m in r['satellites'].values()):.2g} deg"
                         for r in sorted((r for r in results.values() if r['group'] == 'h'
                                          and r['meta']['base'] == 'paper-nolimit'), key=lambda r: r['param']))
             + ".\n",
             "\n## Coordination weight (k^i on every link, k^j = 2/3 k^i, h = 0.01 s)\n\nWith |u| <= 1 N m:\n\n",
             sweep_table(results, "ki", "paper", "k^i"),
             "\nWithout the limit:\n\n", sweep_table(results, "ki", "paper-nolimit", "k^i"),
             "\nThe paper's Scenario-1 family read with weak coordination (k^i = 0.1 on every link, k^j = 2/3 k^i, "
             "|u| <= 1 N m, 300 s runs; the halved-weights row uses k^i = 0.05):\n\n", reading_table(results),
             "\n## Switching-gain sweep (d0 × the `d0: auto` default, h = 0.01 s)\n"]
    for base in ("paper-nolimit", "paper-nolimit-k0", "paper", "paper-k0"):
        parts += [f"\n`{base}`:\n\n", sweep_table(results, "d0", base, "d0 scale")]
    parts += ["\n## Disturbances × 2 with Scenario 1's switching gain (d0 not recomputed)\n\n",
              tolerance_table(results, ["dist2-d0:paper-dist2", "dist2-d0:paper-nolimit-dist2"], MAIN_TOLS),
              "\n## How robust each settling time is: a band from a small ensemble\n\n"
              "Each run below was repeated with each of these truncation-level changes, which leave the model as "
              "it is: " + "; ".join(f"`{n}` ({what})" for n, what in ENSEMBLE) + ". The band is min–max of the "
              f"swarm settling time over the {1 + len(ENSEMBLE)} runs; a band at most {ROBUST_S:g} s wide is "
              "called robust (to its width, at least 0.01 s); otherwise ± half its width.\n\n",
              band_table(results, BAND_KEYS, ENSEMBLE, ROBUST_S),
              "\nEvery member, swarm settling to 0.01 deg (s):\n\n", band_members_table(results, BAND_KEYS, ENSEMBLE),
              "\n## Tolerance choice (swarm settling, s)\n\n", tolerance_table(results, tol_keys, tolerances),
              "\n## Remark 7 (Figs. 1-2): which a, b, α fit the paper's axes\n\n", remark7_fit_table(remark7_candidates),
              "\n## What the sliding manifold demands at t = 0 (Scenario 1, |u_k| <= 1 N m)\n\n", demand_md]
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("".join(parts))
