from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.yaml"


@pytest.fixture(scope="session")
def paper():
    return PAPER
