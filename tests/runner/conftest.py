from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.yaml"


@pytest.fixture(scope="session")
def fmu_build_dir(built_fmus):
    """The FMUs built once per session (tests/conftest.py)."""
    return built_fmus


@pytest.fixture(scope="session")
def paper():
    return PAPER
