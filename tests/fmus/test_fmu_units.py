"""Units: every Real of every FMU (the network FMU included) declares a unit defined in the
modelDescription's UnitDefinitions with the right SI base-unit exponents, angles in rad show in
deg, the descriptions no longer carry units, `fmpy info` shows them, and the README's generated
variables table is what docs/fmu_variables_table.py prints from the built FMUs."""
import importlib.util
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]

# the SI meaning of each unit, written out independently of fmus/swarm_fmu_slave.py
SI = {"1": {}, "s": {"s": 1}, "1/s": {"s": -1}, "1/s2": {"s": -2}, "rad": {"rad": 1},
      "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2}, "deg": {"rad": 1},
      "N.m": {"kg": 1, "m": 2, "s": -2}, "N.m.s": {"kg": 1, "m": 2, "s": -1}, "kg.m2": {"kg": 1, "m": 2}}
FACTOR = {"deg": math.pi / 180}
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# a unit written at the end of a description, as the FMU scripts did before units were declared
UNIT_SUFFIX = re.compile(r", (1|s|1/s|1/s2|rad|rad/s|rad/s2|deg|N\.m|kg\.m2)( \(component \d+\))?$")


@pytest.fixture(scope="module")
def network_fmu(tmp_path_factory):
    """A SwarmNetwork FMU of the paper scenario, built as swarm-fmu export-ssp builds it."""
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu.network import tables
    from swarm_fmu_fmus.build_network import ensure_network_fmu
    d = tmp_path_factory.mktemp("units_net")
    sc = load_scenario(ROOT / "scenarios" / "paper.yaml", overrides=["simulation.t_end=1"])
    tables.write_tables(tables.network_tables(sc), d / tables.FILE_NAME)
    return ensure_network_fmu(d / tables.FILE_NAME, d / "SwarmNetwork.fmu")


@pytest.fixture(scope="module")
def all_fmus(fmu_dir, network_fmu):
    from swarm_fmu_fmus.build import fmu_paths
    return {**fmu_paths(fmu_dir), "SwarmNetwork": network_fmu}


def test_every_real_declares_a_defined_si_unit(all_fmus):
    for name, path in all_fmus.items():
        md = read_model_description(str(path))
        units = {u.name: u for u in md.unitDefinitions}
        assert units, name
        reals = [v for v in md.modelVariables if v.type == "Real"]
        assert reals, name
        for v in reals:
            assert v.unit in units, f"{name}.{v.name}: unit {v.unit!r} not defined"
        for u in units.values():
            exponents = {k: getattr(u.baseUnit, k) for k in BASE if getattr(u.baseUnit, k)}
            assert exponents == SI[u.name], f"{name}: unit {u.name}"
            assert u.baseUnit.factor == pytest.approx(FACTOR.get(u.name, 1.0)), u.name
        assert set(units) == {v.unit for v in reals}, f"{name}: unused unit definitions"


def test_angles_in_rad_display_in_degrees(fmu_dir):
    from swarm_fmu_fmus.build import fmu_paths
    seen = set()
    for name, path in fmu_paths(fmu_dir).items():
        md = read_model_description(str(path))
        units = {u.name: u for u in md.unitDefinitions}
        for v in md.modelVariables:
            if v.type == "Real" and v.unit in ("rad", "rad/s"):
                assert v.displayUnit == {"rad": "deg", "rad/s": "deg/s"}[v.unit], v.name
                shown = {d.name: d for d in units[v.unit].displayUnits}[v.displayUnit]
                assert shown.factor == pytest.approx(180 / math.pi)
                seen.add(v.unit)
    assert seen == {"rad", "rad/s"}                         # phase (rad) and the rates (rad/s)


def test_the_declared_unit_is_the_only_one(all_fmus):
    for name, path in all_fmus.items():
        for v in read_model_description(str(path)).modelVariables:
            assert not UNIT_SUFFIX.search(v.description or ""), f"{name}.{v.name}: {v.description!r}"


def test_substeps_declares_its_bounds(fmu_dir):
    from swarm_fmu_fmus.build import fmu_paths
    for name in ("SatelliteDynamics", "AttitudeReference"):
        md = read_model_description(str(fmu_paths(fmu_dir)[name]))
        v = next(v for v in md.modelVariables if v.name == "substeps")
        assert (v.min, v.max) == ("1", "10000") or (int(v.min), int(v.max)) == (1, 10000)
        assert "1 to 10000" in v.description


def test_fmpy_validate_is_clean_and_info_shows_every_unit(all_fmus):
    for name, path in all_fmus.items():
        assert validate_fmu(str(path)) == [], name
        out = subprocess.run([sys.executable, "-m", "fmpy.cli", "info", str(path)], capture_output=True,
                             text=True, check=True).stdout
        lines = out.splitlines()
        head = next(i for i, line in enumerate(lines) if line.split()[:2] == ["Name", "Causality"])
        at = lines[head].index("Unit")                       # rows: one per input and output, in order
        rows = [line for line in lines[head + 1:] if line.strip()]
        listed = [v for v in read_model_description(str(path)).modelVariables if v.causality in ("input", "output")]
        assert len(rows) == len(listed), name
        for v, row in zip(listed, rows):
            shown = row[at:].split()[0] if v.type == "Real" else None
            assert v.type != "Real" or shown == v.unit, f"{name}.{v.name}: {row!r}"


def test_the_readme_variables_table_is_generated_from_the_fmus(fmu_dir):
    spec = importlib.util.spec_from_file_location("fmu_variables_table", ROOT / "docs" / "fmu_variables_table.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    text = gen.tables(fmu_dir)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- variables: begin[^>]*-->\n(.*?)<!-- variables: end -->", readme, re.S)
    assert found and found.group(1).strip() == text.strip(), \
        "README's variables table is stale: regenerate with `python docs/fmu_variables_table.py DIR`"
    assert "| `J[1..9]` | parameter | Real | kg.m2 |" in text          # the unit column comes from unit=
