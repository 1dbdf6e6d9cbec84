"""`extends` deep-merge and `--set` overrides."""
import textwrap

import pytest

from swarm_fmu.scenario import ScenarioError, load_scenario
from swarm_fmu.scenario.merge import deep_merge
from swarm_fmu.scenario.yaml_lines import parse_yaml, plain


def y(text, file="f"):
    doc, problems = parse_yaml(textwrap.dedent(text), file)
    assert not problems
    return doc


def test_deep_merge_rules():
    base = y("""\
        a: {x: 1, y: {p: 1, q: 2}}
        lst: [1, 2, 3]
        sats: [{name: s1, v: 1, w: 1}, {name: s2, v: 2}]
        plain: [{v: 1}, {v: 2}]
        """, "base")
    over = y("""\
        a: {y: {q: 20, r: 30}, z: 3}
        lst: [9]
        sats: [{name: s2, v: 20}, {name: s3, v: 3}]
        plain: [{v: 5}]
        new: 1
        """, "over")
    m = deep_merge(base, over)
    assert plain(m) == {
        "a": {"x": 1, "y": {"p": 1, "q": 20, "r": 30}, "z": 3},
        "lst": [9],                                          # lists replaced wholesale
        "sats": [{"name": "s1", "v": 1, "w": 1}, {"name": "s2", "v": 20}, {"name": "s3", "v": 3}],
        "plain": [{"v": 5}],                                 # no `name`: replaced
        "new": 1}
    # positions follow the value's origin
    assert m["a"].key_pos["x"].file == "base" and m["a"]["y"].key_pos["q"].file == "over"
    assert m["a"]["y"].key_pos["p"].file == "base"
    assert m["sats"].item_pos[0].file == "base" and m["sats"].item_pos[1].file == "over"
    assert m["sats"][1].key_pos["v"].file == "over"
    assert plain(base)["sats"][1] == {"name": "s2", "v": 2}  # inputs untouched


DERIVED = """\
extends: {base}
name: derived
satellite_defaults:
  disturbance_scale: 2
satellites:
  - name: sat2
    omega0: [0, 0, 0]
controller:
  a: 1.2
  b: 1.6
simulation:
  t_end: 20
  tolerances_deg: [0.5]
"""


def test_extends_paper(paper_path, write):
    sc = load_scenario(write(DERIVED.format(base=paper_path), "sub/derived.yaml"))
    assert sc.name == "derived" and len(sc.satellites) == 4
    s1, s2 = sc.satellites[:2]
    assert s2.omega0 == (0, 0, 0) and s2.sigma0 == (0.3, 0.2, 0.3)         # merged by name
    assert s1.disturbance == pytest.approx((0.24, -0.32, 0.24))              # scale 2
    assert (s1.controller.a, s1.controller.b, s1.controller.u_max) == (1.2, 1.6, 1.0)
    assert sc.simulation.t_end == 20 and sc.simulation.h == 0.01 and sc.simulation.tolerances_deg == (0.5,)
    assert len(sc.network.links) == 12
    assert "extends" not in sc.effective_text and "name: derived" in sc.effective_text
    assert sc.source_text.startswith("extends:")


def test_extends_is_relative_to_the_file_and_chains(paper_text, write):
    write(paper_text, "a/base.yaml")
    write("extends: base.yaml\nname: mid\nsimulation: {t_end: 10}\n", "a/mid.yaml")
    leaf = write("extends: ../a/mid.yaml\nname: leaf\nsatellites:\n  - {name: sat5, J0: [[1,0,0],[0,1,0],[0,0,1]],"
                 " sigma0: [0,0,0], omega0: [0,0,0]}\n", "b/leaf.yaml")
    sc = load_scenario(leaf)
    assert sc.name == "leaf" and sc.simulation.t_end == 10
    assert [s.name for s in sc.satellites] == ["sat1", "sat2", "sat3", "sat4", "sat5"]  # appended


def test_problems_point_at_the_file_the_value_came_from(paper_text, write, problems_of):
    base = write(paper_text.replace("  a: 0.6", "  a: -0.6"), "base.yaml")
    derived = write("extends: base.yaml\nname: d\nsimulation:\n  h: 0.03\n", "d.yaml")
    probs = problems_of(derived)
    by_path = {p.key_path: p for p in probs}
    assert set(by_path) == {"controller.a", "simulation.h"}
    assert by_path["controller.a"].file.endswith("base.yaml") and by_path["controller.a"].line == 45
    assert by_path["simulation.h"].file.endswith("d.yaml") and by_path["simulation.h"].line == 4
    assert str(base) != str(derived)


def test_replacing_links_by_topology_in_a_derived_file(paper_path, write):
    sc = load_scenario(write(f"extends: {paper_path}\nname: ring\nnetwork:\n  links: null\n"
                             "  topology: {kind: ring}\n  link_defaults: {k_j: 2, delay: T12}\n"))
    assert all(lk.k_j.source == "2" and lk.k_s.source == "k_j/100" for lk in sc.network.links)
    assert [(lk.sender_name, lk.receiver_name) for lk in sc.network.links] == [
        ("sat1", "sat2"), ("sat2", "sat3"), ("sat3", "sat4"), ("sat4", "sat1")]


def test_extends_cycle(write, problems_of):
    write("extends: b.yaml\nname: a\n", "a.yaml")
    b = write("extends: a.yaml\nname: b\n", "b.yaml")
    probs = problems_of(b)
    assert len(probs) == 1 and "extends cycle: b.yaml -> a.yaml -> b.yaml" in probs[0].message
    assert probs[0].file.endswith("a.yaml") and probs[0].line == 1 and probs[0].key_path == "extends"
    selfref = write("extends: self.yaml\nname: s\n", "self.yaml")
    assert "extends cycle" in problems_of(selfref)[0].message


@pytest.mark.parametrize("value, fragment", [("missing.yaml", "cannot read"), ("[a]", "expected a file name"),
                                             ("''", "expected a file name")])
def test_bad_extends(write, only_problem, value, fragment):
    p = only_problem(write(f"name: x\nextends: {value}\n"))
    assert fragment in p.message and p.line == 2 and p.key_path == "extends"


def test_problems_in_the_base_file_are_reported(write, problems_of):
    # a base that is not even YAML is reported at the `extends` line, naming where in the base
    write("name: [unclosed\n", "base.yaml")
    p = problems_of(write("extends: base.yaml\nname: x\n"))[0]
    assert p.file.endswith("s.yaml") and (p.line, p.key_path) == (1, "extends")
    assert "base.yaml:2:1: YAML syntax error" in p.message
    # a base that is a scenario with mistakes is reported in the base
    write("name: x\nsimulation: {t_end: -1}\n", "base.yaml")
    probs = problems_of(write("extends: base.yaml\nname: x\n"))
    assert any(q.file.endswith("base.yaml") and q.key_path == "simulation.t_end" for q in probs)


# --- --set ------------------------------------------------------------------------------

def test_overrides_basic(paper_path):
    sc = load_scenario(paper_path, ["simulation.t_end=20", "controller.a=1.2",
                                    "satellites.sat2.controller.u_max=null", "satellites.0.omega0=[0,0,0]",
                                    "network.links.0.delay=0.5", "output.path=out/x.mcap",
                                    "satellites.sat4.dJ={scale: 0}", "controller.alpha=3/4"])
    assert sc.simulation.t_end == 20 and sc.simulation.n_steps == 2000
    assert all(s.controller.a == 1.2 for s in sc.satellites) and sc.satellites[0].controller.alpha == 0.75
    assert sc.satellites[1].controller.u_max is None and sc.satellites[2].controller.u_max == 1.0
    assert sc.satellites[0].omega0 == (0, 0, 0)
    assert sc.network.links[0].delay.source == "0.5" and sc.output_path == "out/x.mcap"
    assert sc.satellites[3].dJ == ((0, 0, 0),) * 3
    assert sc.overrides[0] == "simulation.t_end=20" and "t_end: 20" in sc.effective_text


def test_overrides_apply_in_order_and_after_extends(paper_path, write):
    derived = write(f"extends: {paper_path}\nname: d\nsimulation: {{t_end: 50}}\n")
    sc = load_scenario(derived, ["simulation.t_end=10", "simulation.t_end=30"])
    assert sc.simulation.t_end == 30


def test_override_can_create_missing_sections(write):
    text = textwrap.dedent("""\
        name: m
        satellites:
          - {name: a, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], sigma0: [0, 0, 0], omega0: [0, 0, 0]}
        reference: {sigma0: [0, 0, 0], omega: {amplitude: [0, 0, 0], period: [1, 1, 1]}}
        simulation: {t_end: 1, h: 0.5}
        """)
    sc = load_scenario(write(text), ["controller.a=1", "controller.b=1", "controller.alpha=0.6",
                                     "controller.d0=0", "satellites.a.controller.eps=0.01"])
    assert sc.satellites[0].controller.eps == 0.01 and sc.satellites[0].controller.d0 == 0.0


def test_a_single_string_override_is_one_override(paper_path):
    assert load_scenario(paper_path, "simulation.t_end=10").simulation.t_end == 10


def test_several_bad_overrides_all_reported(paper_path, problems_of):
    probs = problems_of(paper_path, ["simulation.t_end=0", "controller.zz=1", "satellites.sat8.name=x"])
    assert sorted((p.file, p.line, p.key_path) for p in probs) == [
        ("--set", 1, "simulation.t_end"), ("--set", 2, "controller.zz"), ("--set", 3, "satellites.sat8")]


def test_override_value_is_parsed_safely(paper_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(paper_path, ["name=!!python/object/apply:os.system ['echo x']"])
    assert "is not allowed" in str(info.value)
