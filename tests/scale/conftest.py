import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """FMUs built once for the large-swarm tests (in a subprocess, cached by source hash)."""
    from swarm_fmu_fmus.build import ensure_built
    out = tmp_path_factory.mktemp("scale_fmus")
    ensure_built(out)
    return out
