"""What `make reproduce` runs: the paper's cases (logged to MCAP) and the sweeps that explain them.

A Job is one scenario file plus `--set` overrides. Cases are the scenario files in
scenarios/ (each with an MCAP in out/reproduce/); sweeps vary one thing of Scenario 1
(and of its no-coordination variant) and keep only the measures. Every run uses the
direct engine (bit-identical to the FMU engine and ~2x faster; one FMU-engine run of
Scenario 1 checks that here too).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path


#: every settling time is computed at these (deg); the paper's tolerance is not stated,
#: the scenario files use 1, 0.1, 0.01 and the tolerance figure uses the whole list
TOLERANCES = (1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.003)
MAIN_TOLS = (1.0, 0.1, 0.01)

CASES = ("paper", "paper-dist2", "paper-ab", "paper-k0", "paper-k3-2", "paper-k6-3", "paper-k6-4", "paper-h1ms")
U_MAX = (1, 2, 3, 4, 5, 10, 20, 50, None)          #: N m; None = no limit
STEPS = (0.02, 0.01, 0.005, 0.002, 0.001)           #: s
D0_SCALE = (0.5, 1, 2, 4)
K_I = (0, 0.01, 0.03, 0.1, 0.3, 1, 3, 6)   #: k^i with k^j = (2/3) k^i (the paper's 6/4 and 3/2); 0 = no links (paper-k0)
READING_KI = 0.1    #: the k^i whose limited Scenario 1 settles in the paper's 38 s (the k^i sweep)
#: (scenario, scale of READING_KI): the paper's variants under that reading; 0.5 = the paper's
#: halving of both weights (k^i 6 -> 3, k^j 4 -> 2)
READING_CASES = (("paper", 1.0), ("paper-dist2", 1.0), ("paper-ab", 1.0), ("paper", 0.5))
LONG_T = 300.0      #: coordinated saturated sweeps run to 300 s: at |u| <= 1 they do not settle within 100 s


@dataclass(frozen=True)
class Job:
    key: str                       #: unique id; for cases also the MCAP stem
    group: str                     #: case | umax | h | d0 | ki | reading | dist2-d0 | engine | band
    scenario: str                  #: scenario file name in scenarios/
    overrides: tuple = ()
    param: object = None           #: the swept value (None = not a sweep / no limit)
    mcap: bool = False
    engine: str = "direct"
    meta: dict = field(default_factory=dict, hash=False, compare=False)
    folder: Path = Path("scenarios")   #: where the scenario files are (passed in, never guessed)

    @property
    def path(self) -> Path:
        return Path(self.folder) / self.scenario

    def cost(self) -> float:
        """Relative cost (simulated steps, FMU engine 2x) to schedule the longest jobs first."""
        h, t_end, sub = 0.01, 100.0, 1
        for ov in self.overrides:
            k, v = ov.split("=", 1)
            if k == "simulation.h":
                h = float(v)
            elif k == "simulation.t_end":
                t_end = float(v)
            elif k == "simulation.substeps":
                sub = int(v)
        if "h1ms" in self.scenario:
            h = 0.001
        return t_end / h * (2.0 if self.engine == "fmu" else 1.0) * (1.3 if self.mcap else 1.0) * (0.5 + 0.5 * sub)


def d0_overrides(folder, scenario_file: str, scale: float, base_file: str | None = None) -> tuple:
    """--set strings giving every satellite scale x its `auto` d0 (of `base_file` if given)."""
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(Path(folder) / (base_file or scenario_file))
    return tuple(f"satellites.{s.name}.controller.d0={s.controller.d0 * scale!r}" for s in sc.satellites)


def _limit(u) -> str:
    return "controller.u_max=null" if u is None else f"controller.u_max={float(u)!r}"


def case_jobs(folder) -> list[Job]:
    jobs = []
    for name in CASES:
        for nolimit in (False, True):
            stem = name.replace("paper", "paper-nolimit", 1) if nolimit else name
            jobs.append(Job(stem, "case", f"{stem}.yaml", mcap=True, meta={"base": name, "limited": not nolimit}))
    return jobs


def sweep_jobs(folder) -> list[Job]:
    jobs = []
    long = f"simulation.t_end={LONG_T!r}"
    for base in ("paper", "paper-k0"):       # without coordination everything settles within 100 s
        for u in U_MAX:
            ov = (_limit(u),) + ((long,) if base == "paper" else ())
            jobs.append(Job(f"umax:{base}:{u}", "umax", f"{base}.yaml", ov, u, meta={"base": base}))
    for limited in (True, False):            # the paper's 100 s: does anything settle at any h?
        base = "paper" if limited else "paper-nolimit"
        for h in STEPS:
            jobs.append(Job(f"h:{base}:{h}", "h", f"{base}.yaml", (f"simulation.h={h!r}",), h,
                            meta={"base": base, "limited": limited}))
    for base in ("paper", "paper-k0", "paper-nolimit", "paper-nolimit-k0"):
        limited = "nolimit" not in base
        for sc in D0_SCALE:
            ov = d0_overrides(folder, f"{base}.yaml", sc) + ((long,) if limited else ())
            jobs.append(Job(f"d0:{base}:{sc}", "d0", f"{base}.yaml", ov, sc, meta={"base": base, "limited": limited}))
    for limited in (True, False):           # coordination strength with and without the limit
        base = "paper" if limited else "paper-nolimit"
        for ki in K_I:
            if ki == 0:
                jobs.append(Job(f"ki:{base}:0", "ki", f"{base}-k0.yaml", (long,) if limited else (), 0.0,
                                meta={"base": base}))
                continue
            ov = (f"network.link_defaults.k_i={float(ki)!r}",
                  f"network.definitions.k212={2 * ki / 3:.6g}*(mod(t, 7) <= 6)") + ((long,) if limited else ())
            jobs.append(Job(f"ki:{base}:{ki}", "ki", f"{base}.yaml", ov, float(ki), meta={"base": base}))
    # the weak-coordination reading of the paper's 38 s (k^i = READING_KI under the limit) applied
    # to the paper's other variants: does it give their numbers too?
    for base, scale in READING_CASES:
        ki = READING_KI * scale
        ov = (f"network.link_defaults.k_i={ki!r}", f"network.definitions.k212={2 * ki / 3:.6g}*(mod(t, 7) <= 6)", long)
        jobs.append(Job(f"reading:{base}:{scale:g}", "reading", f"{base}.yaml", ov, ki, meta={"base": base, "scale": scale}))
    # the doubled disturbances met by Scenario 1's unchanged switching gain (no retuning)
    for base in ("paper-dist2", "paper-nolimit-dist2"):
        jobs.append(Job(f"dist2-d0:{base}", "dist2-d0", f"{base}.yaml", d0_overrides(folder, f"{base}.yaml", 1.0, "paper.yaml"),
                        meta={"base": base}))
    jobs.append(Job("engine:paper:fmu", "engine", "paper.yaml", engine="fmu"))
    return jobs


#: the settling times that get a band: each is run again with every ENSEMBLE change
BAND_KEYS = ("paper", "paper-k0", "paper-nolimit", "paper-nolimit-k0", "paper-nolimit-ab", "paper-nolimit-dist2",
             "paper-nolimit-k3-2", "paper-nolimit-k6-3", "ki:paper-nolimit:0.3", "ki:paper-nolimit:1",
             "umax:paper:1", "umax:paper:2", "umax:paper:3", "umax:paper:4", "umax:paper:5",
             "ki:paper:0.01", "ki:paper:0.03", "ki:paper:0.1", "ki:paper:0.3", "ki:paper:1", "ki:paper:3")
#: truncation-level changes that leave the model as it is: (name, what it changes)
ENSEMBLE = (("h=0.02", "control period and RK4 step h = 0.02 s instead of 0.01 s"),
            ("substeps=2", "2 RK4 substeps per control period instead of 1"),
            ("sat1.omega0+1e-12", "sat1's omega(0)[0] + 1e-12 rad/s"),
            ("sat2.sigma0-1e-12", "sat2's sigma(0)[1] - 1e-12"),
            ("sat3.omega0-1e-12", "sat3's omega(0)[2] - 1e-12 rad/s"),
            ("sat4.sigma0+1e-12", "sat4's sigma(0)[0] + 1e-12"))
#: the perturbations: change -> (satellite, initial state, component, delta)
PERTURB = {"sat1.omega0+1e-12": ("sat1", "omega0", 0, 1e-12), "sat2.sigma0-1e-12": ("sat2", "sigma0", 1, -1e-12),
           "sat3.omega0-1e-12": ("sat3", "omega0", 2, -1e-12), "sat4.sigma0+1e-12": ("sat4", "sigma0", 0, 1e-12)}
#: a number whose band (max - min over the ensemble) is at most this is called robust
ROBUST_S = 0.05


def _ensemble_override(folder, job: Job, change: str) -> tuple:
    from swarm_fmu.scenario.loader import load_scenario
    if change == "h=0.02":
        return ("simulation.h=0.02",)
    if change == "substeps=2":
        return ("simulation.substeps=2",)
    sc = load_scenario(job.path, list(job.overrides))
    names = [x.name for x in sc.satellites]
    sat, field, k, delta = PERTURB[change]
    v = [float(x) for x in getattr(sc.satellites[names.index(sat)], field)]
    v[k] += delta
    return (f"satellites.{names.index(sat)}.{field}=[{', '.join(repr(x) for x in v)}]",)


def band_jobs(folder, jobs) -> list[Job]:
    """Every BAND_KEYS job again under each ENSEMBLE change (group "band", param = the change)."""
    by_key = {j.key: j for j in jobs}
    out = []
    for key in BAND_KEYS:
        j = dataclasses.replace(by_key[key], folder=Path(folder))
        for change, _ in ENSEMBLE:
            out.append(Job(f"band:{key}:{change}", "band", j.scenario, j.overrides + _ensemble_override(folder, j, change),
                           change, meta={"base": key}, folder=Path(folder)))
    return out


def all_jobs(folder) -> list[Job]:
    """Every run of the reproduction, its scenario files in ``folder`` (the repository's scenarios/)."""
    jobs = [dataclasses.replace(j, folder=Path(folder)) for j in case_jobs(folder) + sweep_jobs(folder)]
    return jobs + band_jobs(folder, jobs)


#: the network's tables on a grid, digested, by what they are computed from (_network_digest)
_TABLES: dict = {}


def _network_digest(network, sim) -> bytes:
    """sha256 of the network's tables on the simulation grid, computed once per definition and
    grid: most jobs change the controller, the limit or an initial state, not the network (209
    jobs, 37 distinct networks on their grids). It is still a digest of the tables, so two
    definitions that give the same tables (a --set against a file) give the same digest."""
    import hashlib
    import numpy as np
    key = (tuple((x.sender, x.receiver, x.delay.source, x.k_i.source, x.k_j.source, x.k_s.source)
                 for x in network.links), tuple(sorted(network.definitions.items())), sim.n_steps, sim.h)
    if key not in _TABLES:
        h = hashlib.sha256()
        ev = network.evaluate(sim.times())
        for k in sorted(ev):
            h.update(k.encode() + np.ascontiguousarray(ev[k]).tobytes())
        _TABLES[key] = h.digest()
    return _TABLES[key]


def signature(job: Job) -> str:
    """What determines a run's measures: the validated scenario without its name, description,
    output and log decimation, the network evaluated on the time grid, and the engine."""
    import hashlib
    from swarm_fmu.scenario.loader import load_scenario
    sc = load_scenario(job.path, job.overrides)
    sim = sc.simulation
    h = hashlib.sha256(repr((sc.satellites, sc.reference, sim.t_end, sim.h, sim.substeps, sim.seed,
                             getattr(sc, "faults", None), job.engine)).encode())
    h.update(_network_digest(sc.network, sim))
    return h.hexdigest()


def dedupe(jobs):
    """(jobs to run, {key of a duplicate: key of the job whose run it is}).

    Jobs that write an MCAP always run (their log carries their own scenario name); the others
    reuse an identical run, preferably one of those."""
    first, aliases, order = {}, {}, sorted(jobs, key=lambda j: not j.mcap)
    for j in order:
        sig = signature(j)
        if sig in first and not j.mcap:
            aliases[j.key] = first[sig].key
        else:
            first.setdefault(sig, j)
    return [j for j in jobs if j.key not in aliases], aliases


#: the paper's figures: (file stem, (its two figure numbers), title, cases overlaid)
PAPER_FIGURES = (
    ("fig03-04", (3, 4), "Scenario 1", ("paper", "paper-h1ms")),
    ("fig05-06", (5, 6), "Scenario 1 vs disturbances \u00d7 2", ("paper", "paper-dist2")),
    ("fig07-08", (7, 8), "a = 0.6, b = 0.8 vs a = 1.2, b = 1.6", ("paper", "paper-ab")),
    ("fig09-10", (9, 10), "weights $k^i$, $k^j$", ("paper-k0", "paper-k3-2", "paper-k6-3", "paper-k6-4")),
)

#: what a case is, for legends (the scenario's file name says it only to who knows the files)
CASE_LABELS = {
    "paper": "Scenario 1 (h = 10 ms)", "paper-h1ms": "Scenario 1, h = 1 ms",
    "paper-dist2": "disturbances \u00d7 2", "paper-ab": "a = 1.2, b = 1.6",
    "paper-k0": "$k^i$ = $k^j$ = 0 (no coordination)", "paper-k3-2": "$k^i$ = 3, $k^j$ = 2",
    "paper-k6-3": "$k^i$ = 6, $k^j$ = 3", "paper-k6-4": "$k^i$ = 6, $k^j$ = 4 (Scenario 1)",
}
#: the same cases overlaid in one paper figure: the legend names what differs between them
FIGURE_LABELS = {
    "fig03-04": {"paper": "h = 10 ms", "paper-h1ms": "h = 1 ms"},
    "fig05-06": {"paper": "disturbances \u00d7 1 (Scenario 1)", "paper-dist2": "disturbances \u00d7 2"},
    "fig07-08": {"paper": "a = 0.6, b = 0.8 (Scenario 1)", "paper-ab": "a = 1.2, b = 1.6"},
    "fig09-10": {k: v for k, v in CASE_LABELS.items() if k.startswith("paper-k")},
}


def case_label(key: str) -> str:
    """A legend label for a case key, with or without the torque limit ("no limit: ...")."""
    if key.startswith("paper-nolimit"):
        return "no limit: " + CASE_LABELS[key.replace("paper-nolimit", "paper", 1)]
    return ("|u| \u2264 1 N m: " + CASE_LABELS[key]) if key in CASE_LABELS else key
