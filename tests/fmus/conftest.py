from pathlib import Path

import pytest
from fmpy import extract

from swarm_fmu_fmus.build import fmu_paths


@pytest.fixture(scope="session")
def fmu_dirs(fmu_dir, tmp_path_factory):
    """The session's FMUs (tests/conftest.py), each extracted once: (paths, folders)."""
    out = tmp_path_factory.mktemp("fmus_extracted")
    paths = fmu_paths(fmu_dir)
    return paths, {name: extract(str(p), str(out / name)) for name, p in paths.items()}


@pytest.fixture(scope="session")
def loader_dirs(fmu_dirs):
    """The extracted FMU folders, for the tests of the native loader (skipped without it)."""
    folders = fmu_dirs[1]
    if not all(any((Path(d) / "binaries" / "linux64").glob("*_pythonfmu.so")) for d in folders.values()):
        pytest.skip("built without the native loader (no C compiler): no fast path")
    return folders
