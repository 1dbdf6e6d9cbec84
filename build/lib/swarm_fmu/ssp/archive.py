"""Export a scenario as an SSP 1.0 archive (.ssp, a zip):

  SystemStructure.ssd           the system: 1 reference, n dynamics, n controllers, 1 network
  resources/<Model>.fmu         AttitudeReference, SatelliteDynamics, AttitudeController, and the
                                scenario's own SwarmNetwork (its delay/weight tables inside)
  resources/<component>.ssv     each component's parameter values (ssv:ParameterSet)
  resources/swarm_network_tables.npz   the same tables, for inspection
  resources/scenario.yaml       the scenario as loaded (overrides merged)
"""
from __future__ import annotations

import hashlib
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

from . import ssd
from ..network import tables as network_tables
from .read import SSD_NAME
from ..wiring import NETWORK, swarm_wiring


class ExportError(RuntimeError):
    """The wiring does not fit the FMUs; carries every problem."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


@dataclass(frozen=True)
class ExportResult:
    path: Path
    components: int
    connections: int
    fmus: dict                 #: model name -> archive path


def export_ssp(scenario, out, fmus: dict, network_fmu) -> ExportResult:
    """Write the scenario's SSP archive to `out`.

    ``fmus``: model name -> .fmu path of the reference, dynamics and controller FMUs;
    ``network_fmu(tables, dest)``: builds the network FMU around the tables file at ``dest``
    (the runner passes ``swarm_fmu_fmus.build_network.ensure_network_fmu``)."""
    out = Path(out)
    wiring = swarm_wiring(scenario)
    fmus = dict(fmus)
    renamed = {}                       # a user's own FMUs go into the archive under a name of their own
    for c in wiring.components:
        if c.fmu is not None and c.model not in renamed:
            key = f"{Path(c.fmu).stem}-{hashlib.sha256(Path(c.fmu).read_bytes()).hexdigest()[:8]}"
            renamed[c.model], fmus[key] = key, Path(c.fmu)
    with tempfile.TemporaryDirectory(prefix="swarm_fmu_ssp_") as tmp:
        tables = network_tables.write_tables(network_tables.network_tables(scenario),
                                             Path(tmp) / network_tables.FILE_NAME)
        fmus[NETWORK] = network_fmu(tables, Path(tmp) / f"{NETWORK}.fmu")
        mds = {model: read_model_description(str(p)) for model, p in fmus.items()}
        wiring = wiring.concrete(renamed, mds)
        problems = ssd.check_against(wiring, mds)
        if problems:
            raise ExportError(problems)
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_name(out.name + ".part")
        with zipfile.ZipFile(part, "w", compression=zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, ssd.build_ssd(wiring, mds))
            for model, p in fmus.items():
                z.write(p, ssd.fmu_path(model), compress_type=zipfile.ZIP_STORED)
            for comp in wiring.components:
                if comp.parameters:
                    z.writestr(ssd.ssv_path(comp.name), ssd.build_ssv(comp, mds[comp.model]))
            z.write(tables, f"resources/{network_tables.FILE_NAME}")
            z.writestr("resources/scenario.yaml", scenario.effective_text or scenario.source_text)
        part.replace(out)
    return ExportResult(out, len(wiring.components), len(wiring.connections),
                        {m: ssd.fmu_path(m) for m in fmus})
