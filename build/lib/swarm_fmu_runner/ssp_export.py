"""The SSP export with this project's FMUs: built (or taken from the cache), then archived by
``swarm_fmu.ssp.archive.export_ssp`` with the scenario's network as an FMU of its own."""
from swarm_fmu.ssp.archive import ExportError, ExportResult
from swarm_fmu.ssp.archive import export_ssp as _export

__all__ = ["ExportError", "ExportResult", "export_ssp"]


def export_ssp(scenario, out, fmu_dir=None) -> ExportResult:
    """Write the scenario's SSP archive to `out` (FMUs from `fmu_dir`, default the build cache)."""
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_fmus.build_network import ensure_network_fmu
    return _export(scenario, out, ensure_built(fmu_dir), ensure_network_fmu)
