"""The `faults` section: records resolved to links and satellites, defaults, every bad value
located (with did-you-mean), warnings, and the grid snapping of the actuator failure time."""
import dataclasses
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarm_fmu.scenario import ScenarioError, load_scenario
from swarm_fmu.scenario.faults import Actuator, Dropout, Faults, Silent, fail_time_parameter

from .conftest import SCENARIOS

PAPER = SCENARIOS / "paper.yaml"
# paper.yaml's links, in order:  0 2->1  1 3->1  2 4->1  3 1->2  4 3->2  5 4->2
#                                6 1->3  7 2->3  8 4->3  9 1->4 10 2->4 11 3->4
EXAMPLE = """\
extends: {paper}
name: f
faults:
  dropouts:
    - {{from: sat2, to: sat1, start: 20, end: 30}}
    - {{to: sat3, start: 50}}
  packet_loss:
    - {{probability: 0.1}}
    - {{from: sat2, to: sat1, probability: 0.5}}
    - {{from: sat4, probability: 0.2}}
  jitter:
    - {{to: sat1, amplitude: 0.05}}
  silent:
    - {{satellite: sat4, start: 40}}
  actuators:
    - {{satellite: sat3, fail_time: 20}}
    - {{satellite: sat2, bias_B: [0.01, 0, 0], fail_time: 5/2, stuck_B: [0, 1, 0]}}
"""


def load(tmp_path, text, overrides=()):
    p = tmp_path / "f.yaml"
    p.write_text(text.format(paper=PAPER))
    return load_scenario(p, overrides)


def problems(tmp_path, text, overrides=()):
    with pytest.raises(ScenarioError) as e:
        load(tmp_path, text, overrides)
    return [str(p) for p in e.value.problems]


def test_the_documented_example_resolves_to_links_and_satellites(tmp_path):
    f = load(tmp_path, EXAMPLE).faults
    assert f.dropouts == (Dropout(0, 20.0, 30.0), Dropout(6, 50.0, math.inf), Dropout(7, 50.0, math.inf),
                          Dropout(8, 50.0, math.inf))
    # every link 0.1, then 2->1 0.5, then every link from sat4 (2, 5, 8) 0.2: the last match wins
    assert f.packet_loss == (0.5, 0.1, 0.2, 0.1, 0.1, 0.2, 0.1, 0.1, 0.2, 0.1, 0.1, 0.1)
    assert f.jitter == (0.05, 0.05, 0.05) + (0.0,) * 9
    assert f.silent == (Silent(3, 40.0, "last"),)
    assert f.actuators == (Actuator(2, 20.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                           Actuator(1, 2.5, (0.0, 1.0, 0.0), (0.01, 0.0, 0.0)))
    assert f.on_links and f.actuator(2).fails and f.actuator(0) is None
    with pytest.raises(dataclasses.FrozenInstanceError):
        f.actuators[0].fail_time = 3.0


def test_absent_null_and_empty_sections(tmp_path):
    assert load_scenario(PAPER).faults is None
    assert load(tmp_path, "extends: {paper}\nname: f\nfaults: null\n").faults is None
    empty = load(tmp_path, "extends: {paper}\nname: f\nfaults: {{dropouts: [], packet_loss: null}}\n").faults
    assert empty == Faults() and not empty.on_links


def test_every_bad_value_is_located_and_reported_at_once(tmp_path):
    text = """\
extends: {paper}
name: f
faults:
  dropout: []
  dropouts:
    - {{from: sat2, to: sat1, start: 20, end: 10}}
    - {{from: sat2, to: sat1}}
  packet_loss:
    - {{probability: 1.5}}
    - {{from: sat9, probability: 0.5}}
    - {{from: sat1, to: sat1, probability: 0.5}}
    - {{prob: 0.5}}
  jitter: {{amplitude: 0.05}}
  silent:
    - {{satellite: sat4, start: -1, hold: maybe}}
    - {{satellite: sat4, start: 3}}
  actuators:
    - {{satellite: sat3, stuck_B: [1, 2]}}
    - {{satellite: sat2}}
    - {{satellite: sat2, fail_time: 3, bias_B: [0, 0, x]}}
"""
    got = problems(tmp_path, text)
    f = str(tmp_path / "f.yaml")
    want = [
        f"{f}:4:3: faults.dropout: unknown key 'dropout' (did you mean 'dropouts'?)",
        f"{f}:6:41: faults.dropouts.0.end: end 10 s is not after start 20 s (expected end > start)",
        f"{f}:7:7: faults.dropouts.1: missing required key 'start'",
        f"{f}:9:8: faults.packet_loss.0.probability: 1.5 is out of range (expected a probability in [0, 1])",
        f"{f}:10:8: faults.packet_loss.1.from: unknown satellite 'sat9' (expected one of sat1, sat2, sat3, sat4)",
        f"{f}:11:7: faults.packet_loss.2: no link of the network matches sat1 -> sat1",
        f"{f}:12:8: faults.packet_loss.3.prob: unknown key 'prob' (did you mean 'probability'?)",
        f"{f}:12:7: faults.packet_loss.3: missing required key 'probability'",
        f"{f}:13:3: faults.jitter: got a mapping (expected a list)",
        f"{f}:15:25: faults.silent.0.start: -1 is out of range (expected a number >= 0)",
        f"{f}:15:36: faults.silent.0.hold: unknown hold 'maybe' (expected last | zero)",
        f"{f}:16:7: faults.silent.1: satellite 'sat4' is already silent (line 15)",
        f"{f}:18:25: faults.actuators.0.stuck_B: got a list of 2 (expected a list of 3 numbers)",
        f"{f}:19:7: faults.actuators.1: an actuator fault needs fail_time or bias_B",
        f"{f}:20:7: faults.actuators.2: satellite 'sat2' already has an actuator fault (line 19)",
        f"{f}:20:54: faults.actuators.2.bias_B.2: unknown name 'x'",
    ]
    for w in want:
        assert any(g.startswith(w) for g in got), f"{w}\n--- got:\n" + "\n".join(got)
    assert any(g.startswith(f"{f}:18:25: faults.actuators.0.stuck_B: stuck_B without fail_time never applies")
               for g in got)
    assert len(got) == len(want) + 1      # and nothing else


def test_overrides_reach_faults_and_cite_the_argument(tmp_path):
    sc = load_scenario(PAPER, ["faults.silent=[{satellite: sat1, start: 1, hold: zero}]"])
    assert sc.faults.silent == (Silent(0, 1.0, "zero"),)
    with pytest.raises(ScenarioError) as e:
        load_scenario(PAPER, ["faults.jitter=[{amplitude: -1}]"])
    (p,) = e.value.problems
    assert (p.file, p.line, p.key_path) == ("--set", 1, "faults.jitter.0.amplitude") and ">= 0 s" in str(p)


def test_warnings_for_faults_that_never_act(tmp_path):
    sc = load(tmp_path, "extends: {paper}\nname: f\nsimulation: {{t_end: 10}}\nfaults:\n"
                        "  actuators: [{{satellite: sat1, fail_time: 20}}]\n"
                        "  dropouts: [{{start: 11}}]\n")
    ws = [w for w in sc.warnings if "faults" in w]
    assert len(ws) == 2 and all("after t_end = 10 s: it never happens in this run" in w for w in ws)
    assert len(sc.faults.dropouts) == 12                 # {start: 11} without from/to: every link


def test_generated_topology_links_are_matched(tmp_path):
    text = ("extends: {paper}\nname: f\nnetwork:\n  links: null\n  topology: {{kind: ring}}\n"
            "  link_defaults: {{k_i: 6, k_j: 4, k_s: 0.04}}\n"
            "faults:\n  dropouts: [{{from: sat4, to: sat1, start: 1, end: 2}}]\n")
    sc = load(tmp_path, text)
    (d,) = sc.faults.dropouts
    link = sc.network.links[d.link]
    assert (link.sender_name, link.receiver_name) == ("sat4", "sat1")
    assert any("no link of the network matches sat1 -> sat4" in p
               for p in problems(tmp_path, text.replace("from: sat4, to: sat1", "from: sat1, to: sat4")))


def test_silent_satellite_without_links_is_a_warning(tmp_path):
    sc = load(tmp_path, "extends: {paper}\nname: f\nnetwork: null\nfaults:\n  silent: [{{satellite: sat2, start: 1}}]\n")
    assert any("sat2 sends on no link: going silent changes nothing" in w for w in sc.warnings)


@pytest.mark.parametrize("fail_time, h, want", [
    (20.0, 0.01, 19.995), (0.0, 0.01, -0.005), (0.015, 0.01, 0.015), (0.3, 0.1, 0.25),
    (0.30000000000000004, 0.1, 0.25), (math.inf, 0.01, 1e300)])
def test_fail_time_is_snapped_between_two_grid_steps(fail_time, h, want):
    act = Actuator(0, fail_time, (0.0,) * 3, (0.0,) * 3)
    got = fail_time_parameter(act, h)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-15)
    if math.isfinite(fail_time):                         # first failing step: the first t_k >= fail_time
        k = math.ceil(fail_time / h - 1e-9)
        assert (k - 1) * h < got < k * h


FAULT_VALUES = st.recursive(
    st.sampled_from([None, True, 0, -1, 0.5, 2, 1e300, "sat1", "sat9", "x", "t", "1/0", "last", "zero", ""]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(
        st.sampled_from(["from", "to", "start", "end", "probability", "amplitude", "satellite", "hold",
                         "fail_time", "stuck_B", "bias_B", "prob", "x"]), inner, max_size=4),
    max_leaves=12)


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(section=st.dictionaries(st.sampled_from(["dropouts", "packet_loss", "jitter", "silent", "actuators",
                                                "dropout"]), FAULT_VALUES, max_size=3))
def test_any_faults_section_loads_or_is_refused_with_located_problems(tmp_path_factory, section):
    import yaml
    p = tmp_path_factory.mktemp("fz") / "f.yaml"
    p.write_text(yaml.safe_dump({"extends": str(PAPER), "name": "f", "simulation": {"t_end": 1},
                                 "faults": section}))
    try:
        sc = load_scenario(p)
    except ScenarioError as e:
        assert e.problems and all(pr.line >= 1 and pr.column >= 1 and "internal error" not in str(pr)
                                  for pr in e.problems)
        return
    assert sc.faults is None or isinstance(sc.faults, Faults)
