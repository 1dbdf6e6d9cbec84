from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.yaml"


@pytest.fixture(scope="session")
def fmu_build_dir(tmp_path_factory):
    """FMUs built once for the runner tests (in a subprocess, cached by source hash)."""
    from swarm_fmu_fmus.build import ensure_built
    out = tmp_path_factory.mktemp("runner_fmus")
    ensure_built(out)
    return out


@pytest.fixture(scope="session")
def paper():
    return PAPER
