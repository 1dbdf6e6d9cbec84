"""The FMU engine's values' array: every schedule op's values in one contiguous run of slots
(one raw call each), and every set op sends what its connections say, after the copies."""
from pathlib import Path

import pytest

from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu.wiring import DYN_OUT
from swarm_fmu_runner.plant_fmu import Layout, layout

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper.yaml"


def check(lay, phases, feeds):
    """The layout's invariants; returns the slot -> value map after simulated copies."""
    assert [[op[:2] for op in ops] for ops in lay.phases] == [[op[:2] for op in ops] for ops in phases]
    homes = sorted(lay.home.values())
    assert len(homes) == len(set(homes)) and all(0 <= s < lay.size for s in homes)
    vals = {s: key for key, s in lay.home.items()}      # every home holds its own value
    for p, ops in enumerate(lay.phases):
        for i, (kind, e, names, slots) in enumerate(ops):
            orig = phases[p][i][2]
            assert sorted(names) == sorted(orig), (kind, e)
            assert slots == list(range(slots[0], slots[0] + len(slots))), f"{kind} {e}: not contiguous"
            assert len(names) == len(slots)
            for dst, src, n in lay.copies.get((p, i), ()):
                assert kind == "set" and n > 0
                for k in range(n):
                    assert dst + k not in lay.home.values(), "a copy must not overwrite a home"
                    vals[dst + k] = vals[src + k]
            if kind == "get":
                assert [lay.home[(e, o)] for o in names] == slots
            else:
                assert [vals.get(s) for s in slots] == [feeds[(e, n)] for n in names], f"set {e}"
    return vals


def test_a_get_reads_into_the_first_set_that_takes_all_of_it_and_fan_out_is_copied():
    # ref -> c1, c2 (fan-out); d1 -> c1, d2 -> c2; c's torque -> d (a subset of c's outputs)
    phases = [[("get", "ref", ["r1", "r2"]), ("get", "d1", ["x1", "x2"]), ("get", "d2", ["x1", "x2"]),
               ("set", "c1", ["r1", "r2", "x1", "x2"]), ("set", "c2", ["r1", "r2", "x1", "x2"])],
              [("set", "c1", ["coord_K", "coord_Phi"]), ("get", "c1", ["u1", "u2", "v"]),
               ("set", "d1", ["u1", "u2"])]]
    feeds = {("c1", "r1"): ("ref", "r1"), ("c1", "r2"): ("ref", "r2"), ("c2", "r1"): ("ref", "r1"),
             ("c2", "r2"): ("ref", "r2"), ("c1", "x1"): ("d1", "x1"), ("c1", "x2"): ("d1", "x2"),
             ("c2", "x1"): ("d2", "x1"), ("c2", "x2"): ("d2", "x2"),
             ("c1", "coord_K"): ("network", "K1"), ("c1", "coord_Phi"): ("network", "P1"),
             ("d1", "u1"): ("c1", "u1"), ("d1", "u2"): ("c1", "u2")}
    lay = layout(phases, feeds)
    check(lay, phases, feeds)
    assert lay.copies == {(0, 4): [(lay.phases[0][4][3][0], lay.home[("ref", "r1")], 2)]}   # c2's ref only
    c1 = lay.phases[0][3][3]
    assert lay.home[("ref", "r1")] in c1 and lay.home[("d1", "x1")] in c1                   # read in place
    assert lay.phases[1][0][2] == ["coord_K", "coord_Phi"]                                # the row's order
    assert lay.phases[1][2][3] == [lay.home[("c1", "u1")], lay.home[("c1", "u2")]]         # sent in place


def test_the_same_source_twice_in_one_set_and_sources_out_of_order_are_copied():
    phases = [[("get", "a", ["y1", "y2", "y3"]), ("set", "b", ["p", "q", "r"])]]
    feeds = {("b", "p"): ("a", "y3"), ("b", "q"): ("a", "y1"), ("b", "r"): ("a", "y3")}
    lay = layout(phases, feeds)
    check(lay, phases, feeds)
    assert (0, 1) in lay.copies


@pytest.mark.parametrize("name", ["paper", "faults-actuator", "paper-wheels"])
def test_the_scenarios_schedules_are_contiguous_and_send_what_the_wiring_says(fmu_dir, name):
    from swarm_fmu_runner.assemble import make_plant
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml", ["simulation.t_end=0.1"])
    plant = make_plant(sc, "fmu", fmu_dir)
    try:
        feeds = {(k.end_element, k.end_connector): (k.start_element, k.start_connector)
                 for k in plant.wiring.connections}
        phases = [[op[:3] for op in ops] for ops in plant.schedule]
        check(Layout(len(plant._buf), plant.slots, plant.schedule, plant.copies), phases, feeds)
        n = len(sc.satellites)
        if name == "paper":   # one copy per controller after the first: the reference's fan-out
            assert [len(r) for r in plant.copies.values()] == [1] * (n - 1)
            assert all(r[0][2] == 9 for r in plant.copies.values())
        # one raw call per op (+ the copies), one doStep per instance
        n_copies = sum(map(len, plant.copies.values()))
        assert len(plant._phase_a) + len(plant._phase_b) == sum(map(len, plant.schedule)) + n_copies
        assert len(plant._do) == len(plant.instances)
        # the views read the values the schedule moved
        s = plant.sliding(0.0)
        buf, home = plant._buf, plant.slots
        assert [list(v) for v in s] == [[buf[home[(f"{sat.name}_controller", f"s[{k}]")]] for k in (1, 2, 3)]
                                        for sat in sc.satellites]
        assert [list(x) for x in plant.x] == [[buf[home[(f"{sat.name}_dynamics", v)]] for v in DYN_OUT]
                                              for sat in sc.satellites]
        assert len(plant.ref) == 9 and all(len(x) == 6 for x in plant.x)
    finally:
        plant.close()


def test_a_failing_raw_call_names_the_instance_and_the_time(fmu_dir):
    from swarm_fmu_runner.assemble import make_plant
    from swarm_fmu_runner.fmi import FmuError
    sc = load_scenario(PAPER, ["simulation.t_end=0.1"])
    plant = make_plant(sc, "fmu", fmu_dir)
    try:
        op = plant._phase_a[0]
        inst, function = plant._who[op]
        plant._time = 0.25
        with pytest.raises(FmuError) as e:
            plant._failed(op, 3)
        assert e.value.instance == inst.name and e.value.function == function == "fmi2GetReal"
        assert e.value.time == 0.25
        plant._failed(op, 1)                                    # a warning goes on
    finally:
        plant.close()
