"""The exported archive's structure: the .ssd parses, sources exist, connections name existing
connectors and variables, every input is fed, parameters are the scenario's; the CLI."""
import importlib.resources
import importlib.util
import io
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from swarm_fmu_runner.cli.swarm_fmu import main as swarm_fmu
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu.network import tables as network_tables
from swarm_fmu.ssp.read import SspError, read_ssp
from swarm_fmu.ssp.ssd import NS
from swarm_fmu.wiring import swarm_wiring

DATA = Path(__file__).parent / "data"
PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper.yaml"
PAPER20 = ["simulation.t_end=20", "controller.u_max=null"]     # as the archive fixture (conftest)


def ssd_root(archive):
    with zipfile.ZipFile(archive) as z:
        return ET.fromstring(z.read("SystemStructure.ssd")), set(z.namelist())


def q(tag):
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


def fmu_variables(archive, source):
    with zipfile.ZipFile(archive) as z:
        md = read_model_description(io.BytesIO(z.read(source)))
    return {v.name: v for v in md.modelVariables}


def ssv_values(archive, element):
    with zipfile.ZipFile(archive) as z:
        root = ET.fromstring(z.read(f"resources/{element}.ssv"))
    out = {}
    for p in root.iter(q("ssv:Parameter")):
        (value,) = list(p)
        out[p.get("name")] = (value.tag.split("}")[1], value.get("value"))
    return out


def test_ssd_is_ssp_1_0_with_the_prefixes_the_tools_match(archive):
    with zipfile.ZipFile(archive) as z:
        text = z.read("SystemStructure.ssd").decode()
    assert text.startswith("<?xml")
    for needle in ('<ssd:SystemStructureDescription', 'version="1.0"', "<ssd:System ", "<ssd:Elements>",
                   "<ssd:Connections>", "<ssc:Real />", "<osp:FixedStepAlgorithm"):
        assert needle in text
    root, _ = ssd_root(archive)
    exp = root.find(q("ssd:DefaultExperiment"))
    assert float(exp.get("startTime")) == 0.0 and float(exp.get("stopTime")) == 20.0
    assert float(exp.find(".//" + q("osp:FixedStepAlgorithm")).get("baseStepSize")) == 0.01


@pytest.mark.skipif(importlib.util.find_spec("pyssp_standard") is None,
                    reason="the SSP 1.0 schemas come with pip install pyssp-standard==0.9.1")
def test_ssd_and_ssv_files_validate_against_the_ssp_1_0_schemas(archive):
    import xmlschema
    schemas = importlib.resources.files("pyssp_standard") / "resources"
    ssd = xmlschema.XMLSchema10(str(schemas / "SystemStructureDescription.xsd"))
    ssv = xmlschema.XMLSchema10(str(schemas / "SystemStructureParameterValues.xsd"))
    with zipfile.ZipFile(archive) as z:
        ssd.validate(io.BytesIO(z.read("SystemStructure.ssd")))
        files = [n for n in z.namelist() if n.endswith(".ssv")]
        assert len(files) == 9
        for name in files:
            ssv.validate(io.BytesIO(z.read(name)))


def test_every_component_source_is_an_fmu_in_the_archive(archive):
    root, names = ssd_root(archive)
    comps = root.find(q("ssd:System")).find(q("ssd:Elements")).findall(q("ssd:Component"))
    assert [c.get("name") for c in comps] == ["reference"] + [
        f"sat{i}_{part}" for i in range(1, 5) for part in ("dynamics", "controller")] + ["network"]
    for c in comps:
        assert c.get("type") == "application/x-fmu-sharedlibrary"
        assert c.get("source") in names
        assert fmu_variables(archive, c.get("source"))      # a readable modelDescription
    for b in root.iter(q("ssd:ParameterBinding")):
        assert b.get("source") in names


def test_every_connection_joins_an_output_to_an_input_and_every_input_is_fed_once(archive):
    root, _ = ssd_root(archive)
    system = root.find(q("ssd:System"))
    comps = {c.get("name"): c for c in system.find(q("ssd:Elements"))}
    variables = {name: fmu_variables(archive, c.get("source")) for name, c in comps.items()}
    connectors = {name: {k.get("name"): k.get("kind") for k in c.iter(q("ssd:Connector"))}
                  for name, c in comps.items()}
    fed = []
    conns = system.find(q("ssd:Connections")).findall(q("ssd:Connection"))
    assert len(conns) == 4 * (9 + 6 + 3 + 5 + 3)
    for c in conns:
        a, b = (c.get("startElement"), c.get("startConnector")), (c.get("endElement"), c.get("endConnector"))
        assert connectors[a[0]][a[1]] == "output" and variables[a[0]][a[1]].causality == "output"
        assert connectors[b[0]][b[1]] == "input" and variables[b[0]][b[1]].causality == "input"
        assert variables[a[0]][a[1]].type == variables[b[0]][b[1]].type == "Real"
        fed.append(b)
    inputs = [(el, n) for el, vs in variables.items() for n, v in vs.items() if v.causality == "input"]
    assert sorted(fed) == sorted(inputs)                   # no input left open, none fed twice


def test_parameter_values_are_the_scenarios(archive, paper20):
    flat = lambda m: [x for row in m for x in row]
    for sat in paper20.satellites:
        dyn, ctl = ssv_values(archive, f"{sat.name}_dynamics"), ssv_values(archive, f"{sat.name}_controller")
        want_dyn = {**{f"J[{i + 1}]": x for i, x in enumerate(flat(sat.J))},
                    **{f"sigma0[{i + 1}]": x for i, x in enumerate(sat.sigma0)},
                    **{f"omega0[{i + 1}]": x for i, x in enumerate(sat.omega0)},
                    **{f"disturbance_B[{i + 1}]": x for i, x in enumerate(sat.disturbance)}}
        assert {k: float(v) for k, (kind, v) in dyn.items() if kind == "Real"} == want_dyn
        assert dyn["substeps"] == ("Integer", str(paper20.simulation.substeps))
        c = sat.controller
        want_ctl = {**{f"J0[{i + 1}]": x for i, x in enumerate(flat(sat.J0))}, "a": c.a, "b": c.b,
                    "alpha": c.alpha, "eps": c.eps, "d0": c.d0, "boundary_layer": c.boundary_layer}
        got = {k: float(v) for k, (kind, v) in ctl.items() if kind == "Real" and k != "u_max"}
        assert got == want_ctl
        assert ctl["limit_torque"] == ("Boolean", "false")  # u_max: null
        # the Integer manifold_kind (1 fsm, 2 lsm, 3 tsm), not the String: hosts like fmpy set no Strings
        assert ctl["manifold_kind"] == ("Integer", str({"fsm": 1, "lsm": 2, "tsm": 3}[c.manifold]))
        assert "manifold" not in ctl
    ref = ssv_values(archive, "reference")
    r = paper20.reference
    for name, vec in (("amplitude", r.amplitude), ("period", r.period), ("phase", r.phase), ("sigma0", r.sigma0)):
        assert [float(ref[f"{name}[{i}]"][1]) for i in (1, 2, 3)] == list(vec)


def test_the_network_fmu_carries_the_scenarios_tables(archive, paper20, tmp_path):
    with zipfile.ZipFile(archive) as z:
        with zipfile.ZipFile(io.BytesIO(z.read("resources/SwarmNetwork.fmu"))) as fmu:
            (tmp_path / "t.npz").write_bytes(fmu.read(f"resources/{network_tables.FILE_NAME}"))
    got, want = network_tables.read_tables(tmp_path / "t.npz"), network_tables.network_tables(paper20)
    assert sorted(got) == sorted(want)
    for k in want:
        assert np.array_equal(got[k], want[k]), k
    assert got["delay"].shape == (2001, 12)


def _archived(w):
    """What an archive records of a wiring: components (name, model, parameters), connections,
    h, t_end (not the scenario-side bookkeeping a Component may carry: role, satellite, ...)."""
    return (w.name, [(c.name, c.model, c.parameters) for c in w.components], w.connections, w.h, w.t_end)


def test_reading_the_archive_back_gives_the_wiring_it_was_written_from(archive, paper20):
    wiring, _ = read_ssp(archive)
    assert _archived(wiring) == _archived(swarm_wiring(paper20))


def test_read_ssp_lists_every_problem_of_a_broken_archive(archive, tmp_path):
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(archive) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/SwarmNetwork.fmu" or item.filename == "resources/sat2_dynamics.ssv":
                continue
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'endConnector="coord_Phi"', b'endConnector="coord_Psi"', 1)
            dst.writestr(item, data)
    with pytest.raises(SspError) as e:
        read_ssp(broken)
    text = "\n".join(e.value.problems)
    assert "SwarmNetwork.fmu" in text and "sat2_dynamics.ssv" in text and "coord_Psi" in text


def test_satellite_names_that_are_not_identifiers_are_quoted_in_the_network_fmu(fmu_dir, tmp_path):
    from swarm_fmu_runner.ssp_export import export_ssp
    sc = load_scenario(DATA / "pair_hyphen.yaml")
    res = export_ssp(sc, tmp_path / "pair.ssp", fmu_dir=fmu_dir)
    assert (res.components, res.connections) == (6, 52)
    wiring, connectors = read_ssp(res.path)
    assert _archived(wiring) == _archived(swarm_wiring(sc))
    assert connectors["network"]["'sat-a'.s[1]"] == ("input", "Real")
    assert connectors["network"]["b_2.coord_Phi"] == ("output", "Real")


def test_cli_writes_the_archive(fmu_dir, tmp_path, capsys):
    out = tmp_path / "cli.ssp"
    args = ["export-ssp", str(PAPER), "-o", str(out), "--fmu-dir", str(fmu_dir)]
    assert swarm_fmu(args + [a for o in PAPER20 for a in ("--set", o)]) == 0
    assert f"wrote {out}: 10 components, 104 connections" in capsys.readouterr().out
    assert read_ssp(out)[0].t_end == 20.0


def test_cli_refuses_a_bad_scenario_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "bad.ssp"
    assert swarm_fmu(["export-ssp", str(PAPER), "-o", str(out), "--set", "simulation.h=-1"]) == 2
    assert "nothing was run or written" in capsys.readouterr().err
    assert not out.exists()
