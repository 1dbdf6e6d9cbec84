"""Shared fixtures for the sweep tests: FMUs built once, small sweep files."""
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


@pytest.fixture
def sweep_file(tmp_path):
    """sweep_file(sweep_yaml, t_end=0.5, extends="paper-nolimit.yaml", extra="") -> path."""
    def make(sweep: str, t_end=0.5, extends="paper-nolimit.yaml", extra="", name="sw"):
        text = (f"extends: {SCENARIOS / extends}\nname: {name}\n"
                f"simulation: {{t_end: {t_end}, log_every: 10}}\n{textwrap.dedent(extra)}"
                f"sweep:\n{textwrap.indent(textwrap.dedent(sweep), '  ')}")
        p = tmp_path / f"{name}.yaml"
        p.write_text(text)
        return p
    return make


@pytest.fixture
def swarm_run():
    """swarm_run(*argv) -> exit code of `swarm-run argv` in this process."""
    from swarm_fmu_runner.cli.swarm_run import main
    return lambda *argv: main([str(a) for a in argv])


@pytest.fixture
def table():
    """table(csv) -> summary.csv as a DataFrame without the columns that legitimately differ
    between two makings of the same run (wall time, worker)."""
    import pandas as pd
    return lambda path: pd.read_csv(path).drop(columns=["wall_s", "worker"])


@pytest.fixture(autouse=True)
def _no_shipped_modules_left():
    """A worker running in this process (a LocalCluster of threads) installs the client's
    compiled modules here (compiled_pyx.Pyx.shipped): undone after each test, so that no later
    test in this process loads them from the worker's folder."""
    yield
    from swarm_fmu_fmus.compiled_pyx import ALL
    for ext in ALL:
        ext.shipped = None
