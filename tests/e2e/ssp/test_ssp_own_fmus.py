"""The SSP export with a user's own FMU in a role: the archive holds it under a name of its own,
its connectors and parameters in the FMU's own names, and our master over the archive gives the
same motion as over the archive of the built-in FMUs."""
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu.ssp.read import read_ssp

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper.yaml"
MAP = "{torque_B: tau, sigma_BN: mrp, omega_BN_B: rate, J: inertia, sigma0: mrp0, omega0: rate0, disturbance_B: dist, substeps: n_sub}"
V3 = lambda n: [f"{n}[{k}]" for k in (1, 2, 3)]


@pytest.fixture(scope="module")
def own_fmu(build_pythonfmu):
    return build_pythonfmu(ROOT / "tests" / "runner" / "data" / "own_rigid_body.py")


def test_an_own_dynamics_fmu_exports_and_runs_like_the_builtin(own_fmu, fmu_dir, tmp_path):
    from swarm_fmu_runner.ssp_export import export_ssp
    from swarm_fmu_runner.ssp_master import SspMaster
    short = ["simulation.t_end=2", "controller.u_max=null"]
    own = load_scenario(PAPER, short + [f"satellites.sat2.fmus={{dynamics: {{fmu: {own_fmu}, map: {MAP}}}}}"])
    base = load_scenario(PAPER, short)
    a = export_ssp(own, tmp_path / "own.ssp", fmu_dir=fmu_dir).path
    b = export_ssp(base, tmp_path / "base.ssp", fmu_dir=fmu_dir).path
    wiring = read_ssp(a)[0]
    models = {c.name: c.model for c in wiring.components}
    assert models["sat2_dynamics"].startswith("MyRigidBody-") and models["sat1_dynamics"] == "SatelliteDynamics"
    assert any(c.end_element == "sat2_dynamics" and c.end_connector == "tau[1]" for c in wiring.connections)
    rec_own = [("sat2_dynamics", v) for v in V3("mrp") + V3("rate")] + [("sat1_dynamics", v) for v in V3("sigma_BN")]
    rec_base = [("sat2_dynamics", v) for v in V3("sigma_BN") + V3("omega_BN_B")] + [("sat1_dynamics", v) for v in V3("sigma_BN")]
    runs = []
    for archive, rec in ((a, rec_own), (b, rec_base)):
        m = SspMaster(archive, "ordered")
        try:
            runs.append(m.run(own.simulation.n_steps, rec))
        finally:
            m.close()
    assert runs[0].shape == (201, 9)
    assert np.max(np.abs(runs[0] - runs[1])) <= 1e-9
    assert np.max(np.abs(runs[0][-1] - runs[0][0])) > 1e-3
