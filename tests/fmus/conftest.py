import pytest
from fmpy import extract

from swarm_fmu_fmus.build import fmu_paths


@pytest.fixture(scope="session")
def fmu_dirs(fmu_dir, tmp_path_factory):
    """The session's FMUs (tests/conftest.py), each extracted once: (paths, folders)."""
    out = tmp_path_factory.mktemp("fmus_extracted")
    paths = fmu_paths(fmu_dir)
    return paths, {name: extract(str(p), str(out / name)) for name, p in paths.items()}
