"""Every validation rule, one bad field at a time (via --set on paper.yaml), and a
file with several problems reported together at the right lines."""
import textwrap

import pytest

from swarm_fmu.scenario import Problem, ScenarioError, load_scenario

RULES = [
    # override, key path of the problem, fragment of the message / expectation
    ("controller.alpha=1.2", "controller.alpha", "(0.5, 1)"),
    ("controller.alpha=0.5", "controller.alpha", "(0.5, 1)"),
    ("controller.alpha=1", "controller.alpha", "(0.5, 1)"),
    ("controller.a=0", "controller.a", "> 0"),
    ("controller.b=-1", "controller.b", "> 0"),
    ("controller.eps=0", "controller.eps", "> 0"),
    ("controller.u_max=0", "controller.u_max", "null (no limit) or a number > 0"),
    ("controller.u_max=-2", "controller.u_max", "> 0"),
    ("controller.boundary_layer=-0.1", "controller.boundary_layer", ">= 0"),
    ("controller.manifold=xsm", "controller.manifold", "fsm | lsm | tsm"),
    ("controller.manifold=3", "controller.manifold", "got number 3"),
    ("controller.d0=-1", "controller.d0", "auto or a number >= 0"),
    ("controller.d0=automatic", "controller.d0", "unknown name 'automatic'"),
    ("controller.a=t", "controller.a", "must be a constant"),
    ("controller.a=true", "controller.a", "got boolean true"),
    ("controller.a=[1]", "controller.a", "got a list of 1"),
    ("controller.a=.inf", "controller.a", "not finite"),
    ("controller.a=1/0", "controller.a", "not finite"),
    ("controller.aa=1", "controller.aa", "unknown key 'aa' (did you mean 'a'?)"),
    ("simulation.h=0.03", "simulation.h", "does not divide t_end"),
    ("simulation.h=200", "simulation.h", "does not divide t_end"),
    ("simulation.h=0", "simulation.h", "> 0"),
    ("simulation.h=1e-300", "simulation.h", "too many"),
    ("simulation.t_end=-1", "simulation.t_end", "> 0"),
    ("simulation.t_end=0", "simulation.t_end", "> 0"),
    ("simulation.substeps=0", "simulation.substeps", "integer >= 1"),
    ("simulation.substeps=1.5", "simulation.substeps", "not an integer"),
    ("simulation.log_every=0", "simulation.log_every", "integer >= 1"),
    ("simulation.seed=-1", "simulation.seed", "integer >= 0"),
    ("simulation.seed=abc", "simulation.seed", "unknown name 'abc'"),
    ("simulation.tolerances_deg=[]", "simulation.tolerances_deg", "non-empty list"),
    ("simulation.tolerances_deg=[1, -1]", "simulation.tolerances_deg.1", "> 0"),
    ("simulation.tolerances_deg=1", "simulation.tolerances_deg", "non-empty list"),
    ("simulation.t_ned=1", "simulation.t_ned", "did you mean 't_end'?"),
    ("satellites.sat1.J0=[[1,0,0],[0,1,0],[0,0,3]]", "satellites.sat1.J0", "triangle inequality"),
    ("satellites.sat1.J0=[[1,0.5,0],[0,1,0],[0,0,1]]", "satellites.sat1.J0", "not symmetric"),
    ("satellites.sat1.J0=[[1,0,0],[0,-1,0],[0,0,1]]", "satellites.sat1.J0", "not positive definite"),
    ("satellites.sat1.J0=[[1,0,0],[0,1,0]]", "satellites.sat1.J0", "3x3 matrix"),
    ("satellites.sat1.J0=[[1,0,0],[0,1,0],[0,0]]", "satellites.sat1.J0.2", "list of 3 numbers"),
    ("satellites.sat1.dJ={scale: -1}", "satellites.sat1.dJ", "J = J0 + dJ is not positive definite"),
    ("satellites.sat1.dJ=[[0,0,0],[0,0,0],[0,0,50]]", "satellites.sat1.dJ", "J = J0 + dJ's principal"),
    ("satellites.sat1.dJ=[[0,1,0],[0,0,0],[0,0,0]]", "satellites.sat1.dJ", "not symmetric"),
    ("satellites.sat1.dJ={scale: 0.3, scal: 2}", "satellites.sat1.dJ.scal", "did you mean 'scale'"),
    ("satellites.sat1.dJ=0.3", "satellites.sat1.dJ", "3x3 matrix"),
    ("satellites.0.omega0=[0,0]", "satellites.sat1.omega0", "list of 3 numbers"),
    ("satellites.sat1.sigma0=null", "satellites.sat1.sigma0", "list of 3 numbers"),
    ("satellites.sat1.disturbance_scale=x", "satellites.sat1.disturbance_scale", "unknown name 'x'"),
    ("satellites.sat1.name=sat-1.x", "satellites.0.name", "a letter, then letters"),
    ("satellites.sat1.name=7", "satellites.0.name", "got number 7"),
    ("satellites.sat9.omega0=[0,0,0]", "satellites.sat9", "no list item named or numbered 'sat9'"),
    ("satellites.7=null", "satellites.7", "index below 4"),
    ("satellites.sat1.foo=1", "satellites.sat1.foo", "unknown key 'foo'"),
    ("satellites.sat2.controller={a: 0}", "satellites.sat2.controller.a", "> 0"),
    ("satellites.sat2.controller={u_max: 0}", "satellites.sat2.controller.u_max", "> 0"),
    ("satellites=[]", "satellites", "non-empty list"),
    ("satellites={}", "satellites", "not a list"),
    ("reference.omega.period=[0,1,1]", "reference.omega.period.0", "> 0"),
    ("reference.omega.amp=[0,1,1]", "reference.omega.amp", "did you mean 'amplitude'?"),
    ("reference.sigma0=[1, 2]", "reference.sigma0", "list of 3 numbers"),
    ("network.links.0.from=sat9", "network.links.0.from", "unknown satellite 'sat9'"),
    ("network.links.0.to=3", "network.links.0.to", "got number 3"),
    ("network.links.0.from=sat1", "network.links.0", "cannot link to itself"),
    ("network.links.1.from=sat2", "network.links.1", "duplicate link sat2 -> sat1 (first at line"),
    ("network.links.0.delay=-1", "network.links.0.delay", "negative everywhere"),
    ("network.links.0.delay=log(t)", "network.links.0.delay", "not finite (-inf) at t = 0"),
    ("network.links.0.delay='t[0]'", "network.links.0.delay", "subscripts"),
    ("network.links.0.k_i=0", "network.links.0.k_i", "k_i > 0 everywhere"),
    ("network.links.0.k_i=6*(t < 50)", "network.links.0.k_i", "k_i = 0 at t = 50"),
    ("network.links.0.k_i=k_j", "network.links.0.k_i", "`k_j` can only be used in k_s"),
    ("network.links.0.k_s=-1", "network.links.0.k_s", "k_s >= 0 everywhere"),
    ("network.links.0.k_s=0.1", "network.links.0.k_s", "k_s = 0 wherever k_j = 0"),
    ("network.links.0.kj=1", "network.links.0.kj", "did you mean 'k_j'?"),
    ("network.links.0={to: sat1}", "network.links.0", "missing required key 'from'"),
    ("network.link_defaults.delay_=1", "network.link_defaults.delay_", "did you mean 'delay'?"),
    ("network.definitions.k212=foo(t)", "network.definitions.k212", "unknown function 'foo'"),
    ("network.definitions.T12=T12+1", "network.definitions.T12", "cycle: T12 -> T12"),
    ("network.definitions.t=1", "network.definitions.t", "reserved"),
    ("network.topology={kind: ring}", "network.topology", "either `links` or `topology`"),
    ("network.links=3", "network.links", "a list of links"),
    ("network.linkz=[]", "network.linkz", "did you mean 'links'?"),
    ("name=a/b", "name", "is not allowed"),
    ("name=null", "name", "got null"),
    ("description=[1]", "description", "a string"),
    ("output.path=3", "output.path", "a file path"),
    ("output.pth=x", "output.pth", "did you mean 'path'?"),
    ("simulation=3", "simulation", "expected a mapping"),
    ("x.y=1", "x", "unknown key 'x'"),
    ("simulation.t_end.x=1", "simulation.t_end.x", "is a value, not a mapping or list"),
    ("extends=foo.yaml", "extends", "cannot be overridden"),
    ("nonsense", "", "PATH=VALUE"),
    ("simulation.t_end=", "simulation.t_end", "empty value"),
    ("simulation..h=1", "simulation..h", "empty key"),
    ("simulation.h=[1", "", "YAML syntax error"),
    ("simulation.h=!!python/object/apply:os.system [ls]", "simulation.h", "!!python/object/apply:os.system"),
]


IN_FILE = {"network.links.0.from=sat1", "network.links.1.from=sat2"}  # found at the link item


@pytest.mark.parametrize("override, path, fragment", RULES, ids=[r[0][:40] for r in RULES])
def test_one_bad_field(paper_path, only_problem, override, path, fragment):
    p = only_problem(paper_path, [override])
    assert p.key_path == path
    assert fragment in str(p), str(p)
    if override in IN_FILE:
        assert p.file == str(paper_path) and p.line > 80
    else:
        assert p.file == "--set" and p.line == 1


def test_set_problem_positions_point_into_the_argument(paper_path, only_problem):
    p = only_problem(paper_path, ["simulation.h=0.01", "simulation.tolerances_deg=[1, -1]"])
    assert (p.file, p.line, p.column) == ("--set", 2, 31)
    assert str(p) == ("--set:2:31: simulation.tolerances_deg.1: -1 is out of range"
                      " (expected a number > 0)")


def test_problems_in_the_file_cite_file_line_column(paper_path, only_problem):
    p = only_problem(paper_path, ["network.links.0.from=sat1"])
    assert p.file == str(paper_path) and p.line == 83 and p.column == 7  # the link item
    p = only_problem(paper_path, ["network.link_defaults.k_s=k_j/100 + 0.01"])
    assert (p.file, p.line, p.column, p.key_path) == ("--set", 1, 1, "network.link_defaults.k_s")
    assert str(p) == ("--set:1:1: network.link_defaults.k_s: link sat2 -> sat1: k_s = 0.01 at t = 6.01"
                      " in 'k_j/100 + 0.01' (and on 11 more links) (expected k_s = 0 wherever k_j = 0)")


def test_bad_k_j_is_reported_once_per_link_not_again_for_k_s(paper_path, problems_of):
    probs = problems_of(paper_path, ["network.definitions.k212=t - 5"])
    assert len(probs) == 12 and all(p.key_path.endswith(".k_j") for p in probs)


def test_missing_required_keys(write, problems_of):
    probs = problems_of(write("description: nothing else\n"))
    assert {(p.key_path, p.message) for p in probs} == {
        ("", "missing required key 'name'"), ("", "missing required key 'satellites'"),
        ("", "missing required key 'reference'"), ("", "missing required key 'simulation'")}


def test_missing_controller_keys_are_reported_once(paper_text, write, problems_of):
    text = paper_text.replace("  a: 0.6\n", "").replace("  alpha: 5/7\n", "")
    probs = problems_of(write(text))
    assert sorted(p.key_path for p in probs) == ["controller.a", "controller.alpha"]
    assert all(p.message == "missing required key" for p in probs)


MANY = """\
name: many
satellites:
  - name: sat1
    J0: [[1, 0, 0], [0, 1, 0], [0, 0, 3]]
    sigma0: [0, 0, 0]
    omega0: [0, 0]
    colour: red
  - name: sat1
    J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    sigma0: [0, 0, 0]
    omega0: [0, 0, 0]
controller: {a: 0.6, b: 0.8, alpha: 1.5, u_max: null}
reference:
  sigma0: [0, 0, 0]
  omega: {amplitude: [0, 0, 0], period: [1, 1, 0]}
network:
  links:
    - {from: sat1, to: sat9, k_i: 1, k_j: 1}
simulation: {t_end: 10, h: 0.3}
"""


def test_many_problems_reported_together_with_lines(write, problems_of):
    path = write(MANY)
    probs = problems_of(path)
    got = {(p.line, p.key_path) for p in probs}
    assert got == {
        (4, "satellites.sat1.J0"),               # triangle inequality
        (6, "satellites.sat1.omega0"),           # 2 components
        (7, "satellites.sat1.colour"),           # unknown key
        (8, "satellites.sat1.name"),             # duplicate name
        (12, "controller.alpha"),                # out of (0.5, 1)
        (15, "reference.omega.period.2"),        # period 0
        (18, "network.links.0.to"),              # unknown satellite
        (19, "simulation.h"),                    # does not divide t_end
    }, "\n".join(map(str, probs))
    assert all(p.file == str(path) for p in probs)
    by_line = {p.line: p for p in probs}
    assert by_line[8].column == 5 and "first at line 3" in by_line[8].message
    assert by_line[12].column == 30
    text = str(ScenarioError(probs))
    assert text.startswith("scenario has 8 problems:") and f"{path}:19:25: simulation.h:" in text


def test_problem_str_format():
    p = Problem("f.yaml", 3, 5, "controller.a", "0 is out of range", "a number > 0")
    assert str(p) == "f.yaml:3:5: controller.a: 0 is out of range (expected a number > 0)"
    assert str(Problem("f.yaml", 1, 1, "", "bad")) == "f.yaml:1:1: bad"
    err = ScenarioError([p])
    assert isinstance(err, ValueError) and err.problems == [p]
    assert str(err) == f"scenario has 1 problem:\n  {p}"


def test_per_satellite_controller_override_and_u_max_null(paper_path):
    sc = load_scenario(paper_path, ["satellites.sat2.controller.u_max=null",
                                    "satellites.sat3.controller={a: 1.2, d0: 0.5, boundary_layer: 0.01}"])
    s1, s2, s3, _ = sc.satellites
    assert s1.controller.u_max == 1.0 and s2.controller.u_max is None
    assert (s3.controller.a, s3.controller.b, s3.controller.d0, s3.controller.boundary_layer) == (1.2, 0.8, 0.5, 0.01)


def test_satellite_defaults_apply_where_entries_omit(paper_text, write):
    text = paper_text.replace("  disturbance_scale: 1", "  disturbance_scale: 2\n  controller: {manifold: lsm}")
    text = text.replace("    disturbance: [0.09, -0.15, 0.1]\n", "    disturbance: [0.09, -0.15, 0.1]\n"
                        "    disturbance_scale: 3\n    controller: {manifold: tsm}\n")
    sc = load_scenario(write(text))
    assert sc.satellites[0].disturbance == pytest.approx((0.24, -0.32, 0.24))
    assert sc.satellites[3].disturbance == pytest.approx((0.27, -0.45, 0.3))
    assert [s.controller.manifold for s in sc.satellites] == ["lsm", "lsm", "lsm", "tsm"]


def test_defaults_when_optional_keys_are_omitted(write):
    sc = load_scenario(write(textwrap.dedent("""\
        name: minimal
        satellites:
          - {name: a, J0: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], sigma0: [0, 0, 0], omega0: [0, 0, 0]}
        controller: {a: 1, b: 1, alpha: 0.75, d0: 0.1}
        reference: {sigma0: [0, 0, 0], omega: {amplitude: [0, 0, 0], period: [1, 1, 1]}}
        simulation: {t_end: 1, h: 0.5}
        """)))
    s = sc.satellites[0]
    assert s.dJ == ((0, 0, 0),) * 3 and s.disturbance == (0, 0, 0)
    c = s.controller
    assert (c.manifold, c.eps, c.u_max, c.boundary_layer, c.d0) == ("fsm", 1e-4, None, 0.0, 0.1)
    assert sc.reference.phase == (0, 0, 0) and sc.network.links == () and sc.description == ""
    sim = sc.simulation
    assert (sim.substeps, sim.log_every, sim.seed, sim.tolerances_deg, sim.n_steps) == (1, 1, 0, (1, 0.1, 0.01), 2)
    assert sc.warnings == () and sc.output_path == "out/minimal.mcap"


def test_auto_d0_without_the_core_function_is_a_problem(paper_path, monkeypatch, problems_of):
    import sys
    monkeypatch.setitem(sys.modules, "swarm_fmu.core.control", None)  # import now fails
    probs = problems_of(paper_path)
    assert [p.key_path for p in probs] == [f"satellites.sat{k}.controller.d0" for k in range(1, 5)]
    assert "needs swarm_fmu.core.control.default_d0" in probs[0].message
    sc = load_scenario(paper_path, ["controller.d0=0.03"])  # an explicit d0 needs no core
    assert {s.controller.d0 for s in sc.satellites} == {0.03}


def test_a_bug_still_surfaces_as_a_scenario_error(paper_path, monkeypatch):
    from swarm_fmu.scenario import loader

    def boom(*a, **k):
        raise RuntimeError("simulated bug")
    monkeypatch.setattr(loader, "build_scenario", boom)
    with pytest.raises(ScenarioError, match="internal error while loading the scenario: RuntimeError"):
        load_scenario(paper_path)


def test_delay_longer_than_the_run_is_a_warning_not_an_error(paper_path):
    from swarm_fmu.scenario import load_scenario
    sc = load_scenario(paper_path, overrides=["simulation.t_end=1"])
    assert sum("exceeds t_end = 1 everywhere" in w for w in sc.warnings) == 2    # T31 and T34 > 1 s
    assert any("only ever sees s_j(0)" in w for w in sc.warnings)
