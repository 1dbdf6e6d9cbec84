"""Measure what a Jacobi master's coupling does to the exported swarm (the table of ssp-export.md).

    python docs/ssp_export_measure.py [U_MAX ...]      (default: null 1.0; paper scenario, 20 s)

For each torque limit: exports the paper scenario (t_end = 20 s), runs swarm-run's master on the
direct engine (the reference), and compares with it: our fmpy master over the archive coupled
in dependency order, the network alone one step late (swarm-run's loop), our Jacobi emulation
(with and without a consistent t = 0), and libcosim / Ecos loading the archive, if installed.
"""
import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_runner.ssp_export import export_ssp
from swarm_fmu.ssp.compare import attitude_gap_deg, rate_gap, state_record, tracking_error_deg
from swarm_fmu_runner.ssp_master import SspMaster
from swarm_fmu.network.make import make_network
from swarm_fmu_runner.assemble import make_plant
from swarm_fmu_runner.master import run

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper.yaml"
T_END, SPLIT = 20.0, 10.0


class LinkLag:
    """The network receiving every s one step late (sample k of the history is s(t_{k-1}))."""

    def __init__(self, network):
        self.network, self.previous = network, None

    def push(self, k, s):
        self.network.push(k, s if self.previous is None else self.previous)
        self.previous = [tuple(v) for v in s]

    def coordination_rows(self, k):
        return self.network.coordination_rows(k)


def swarm_run(sc, lag=False):
    rows = []
    plant, network = make_plant(sc, "direct"), make_network(sc)
    try:
        run(sc, plant, LinkLag(network) if lag else network,
            [lambda k, t, p, n, s: rows.append([v for x in p.x for v in x] + list(p.ref[:3]))])
    finally:
        plant.close()
    return np.array(rows)


def master(archive, coupling, n):
    m = SspMaster(archive, coupling)
    try:
        return m.run(n, state_record(m.wiring))
    finally:
        m.close()


def tool(name, archive, n, tmp):
    out = Path(tmp) / f"{name}.npz"
    subprocess.run([sys.executable, "-m", "swarm_fmu_runner.ssp_tools", name, str(archive), str(n), str(out)],
                   check=True, capture_output=True)
    with np.load(out) as z:
        return np.vstack([np.full((1, z["x"].shape[1]), np.nan), z["x"]])   # no row at t_0


def main(limits):
    for u_max in limits:
        sc = load_scenario(PAPER, overrides=[f"simulation.t_end={T_END}", f"controller.u_max={u_max}"])
        n, split = sc.simulation.n_steps, int(round(SPLIT / sc.simulation.h))
        with tempfile.TemporaryDirectory() as tmp:
            archive = export_ssp(sc, Path(tmp) / "paper.ssp").path
            ref = swarm_run(sc)
            runs = {"our master over the archive, dependency order": master(archive, "ordered", n),
                    "swarm-run, network one step late (link lag only)": swarm_run(sc, lag=True),
                    "our Jacobi emulation": master(archive, "jacobi", n),
                    "our Jacobi emulation, no initial exchange": master(archive, "jacobi-zero-start", n)}
            for name, module in (("libcosim", "libcosimpy"), ("ecos", "ecospy")):
                if importlib.util.find_spec(module):
                    runs[f"{name} (from_ssp_file)" if name == "libcosim" else "Ecos (ssp_path)"] = tool(name, archive, n, tmp)
        jac = runs["our Jacobi emulation"]
        print(f"\npaper scenario, 0-{T_END:g} s, u_max = {u_max}; swarm-run's theta_e at {T_END:g} s: "
              + ", ".join(f"{x:.3g}" for x in tracking_error_deg(ref)) + " deg\n")
        print(f"| run | vs swarm-run, t < {SPLIT:g} s (deg) | t >= {SPLIT:g} s (deg) | t >= {SPLIT:g} s "
              f"(rad/s) | max theta_e at {T_END:g} s (deg) | vs Jacobi emulation |")
        print("|---|---|---|---|---|---|")
        for name, x in runs.items():
            a = slice(1, split)
            gap = np.nanmax(np.abs(x[1:] - jac[1:]))
            print(f"| {name} | {attitude_gap_deg(x, ref, a):.3g} | {attitude_gap_deg(x, ref, slice(split, None)):.3g}"
                  f" | {rate_gap(x, ref, slice(split, None)):.3g} | {max(tracking_error_deg(x)):.3g} | {gap:.2g} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["null", "1.0"])
