"""Fixtures shared by every test folder."""
import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's three FMUs, built once per test session into a temporary folder (in a
    subprocess, as swarm-run builds them); the folder."""
    from swarm_fmu_fmus.build import ensure_built
    out = tmp_path_factory.mktemp("fmus_built")
    ensure_built(out)
    return out
