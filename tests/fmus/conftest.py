import shutil

import pytest
from fmpy import extract

from swarm_fmu_fmus.build import ensure_built


@pytest.fixture(scope="session")
def fmu_dirs(tmp_path_factory):
    """Build the FMUs into a temporary folder (in a subprocess) and extract each once."""
    out = tmp_path_factory.mktemp("fmus")
    paths = ensure_built(out)
    dirs = {name: extract(str(p), str(out / f"{name}.x")) for name, p in paths.items()}
    yield paths, dirs
    shutil.rmtree(out, ignore_errors=True)
