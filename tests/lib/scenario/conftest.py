"""Shared helpers for the scenario tests."""
from pathlib import Path

import pytest

from swarm_fmu.scenario import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parents[3]
PAPER = REPO / "scenarios" / "paper.yaml"


@pytest.fixture
def paper_path():
    return PAPER


@pytest.fixture
def paper_text():
    return PAPER.read_text()


@pytest.fixture
def write(tmp_path):
    """write(text, name="s.yaml") -> path of a new file in tmp_path."""
    def _write(text, name="s.yaml"):
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
        return p
    return _write


def _problems_of(path, overrides=()):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, overrides)
    assert info.value.problems, "ScenarioError without problems"
    return info.value.problems


@pytest.fixture
def problems_of():
    """problems_of(path, overrides=()) -> the problems load_scenario reports (fails if it loads)."""
    return _problems_of


@pytest.fixture
def only_problem():
    """only_problem(path, overrides=()) -> the single problem reported."""
    def _only(path, overrides=()):
        probs = _problems_of(path, overrides)
        assert len(probs) == 1, "\n".join(map(str, probs))
        return probs[0]
    return _only
