"""The SwarmNetwork FMU: stage 1, the slave class called directly; stage 2, the built FMU through
fmpy (validation, equality with swarm_fmu.network.Network, state rollback, model structure)."""
import json
import random
import shutil

import pytest
from fmpy import extract, read_model_description
from fmpy.validation import validate_fmu

from swarm_fmu.network import tables as network_tables
from swarm_fmu_fmus.swarm_fmu_network import SwarmNetwork
from swarm_fmu.network.make import make_network
from swarm_fmu_runner.fmi import Fmu, Instance

H = 0.01
SATS = ("sat1", "sat2", "sat3", "sat4")
S_IN = [f"{s}.s[{c}]" for s in SATS for c in (1, 2, 3)]
COORD_OUT = [f"{s}.{v}" for s in SATS for v in ("coord_K", "coord_S[1]", "coord_S[2]", "coord_S[3]", "coord_Phi")]


@pytest.fixture(scope="module")
def tables_dir(paper20, tmp_path_factory):
    d = tmp_path_factory.mktemp("net_resources")
    network_tables.write_tables(network_tables.network_tables(paper20), d / network_tables.FILE_NAME)
    return d


def random_s(rng):
    return [rng.uniform(-2.0, 2.0) for _ in range(12)]


def rows(network, k, s):
    network.push(k, [s[3 * j:3 * j + 3] for j in range(4)])
    return [x for row in network.coordination_rows(k) for x in row]


# ---- stage 1: the slave class --------------------------------------------------------------
def new_slave(tables_dir, start_time=0.0):
    net = SwarmNetwork(instance_name="net", resources=str(tables_dir))
    net.setup_experiment(start_time, None, None)
    net.enter_initialization_mode()
    net.exit_initialization_mode()
    return net


def slave_io(net):
    names = {v.name: vr for vr, v in net.vars.items()}
    return [names[n] for n in S_IN], [names[n] for n in COORD_OUT]


def test_slave_declares_one_input_block_per_satellite_and_one_output_block_per_receiver(tables_dir):
    net = SwarmNetwork(instance_name="net", resources=str(tables_dir))
    assert [v.name for v in net.vars.values()] == S_IN + COORD_OUT


def test_slave_outputs_equal_the_network_block_whatever_the_master_reads_first(tables_dir, paper20):
    net, ref = new_slave(tables_dir), make_network(paper20)
    vin, vout = slave_io(net)
    rng = random.Random(5)
    for k in range(400):
        s = random_s(rng)
        if k % 3 == 1:                       # a stale read first (a tentative sample k) ...
            net.get_real(vout)
        if k % 5 == 2:                       # ... or other inputs set first: sample k is replaced
            net.set_real(vin, random_s(rng))
            net.get_real(vout)
        net.set_real(vin, s)
        assert net.get_real(vout) == rows(ref, k, s), f"step {k}"
        assert net.do_step(k * H, H)
    assert net.invalid is None


def test_slave_read_after_the_step_sees_the_inputs_of_the_step_before(tables_dir, paper20):
    # what a Jacobi master sees: at t_{k+1}, before new inputs, sample k+1 is the ZOH s(t_k)
    net, ref = new_slave(tables_dir), make_network(paper20)
    vin, vout = slave_io(net)
    rng = random.Random(7)
    s = random_s(rng)
    net.set_real(vin, s)
    assert net.do_step(0.0, H)
    rows(ref, 0, s)
    assert net.get_real(vout) == rows(ref, 1, s)


def test_slave_state_round_trips_through_json(tables_dir):
    net = new_slave(tables_dir)
    vin, vout = slave_io(net)
    rng = random.Random(11)
    for k in range(60):
        net.set_real(vin, random_s(rng))
        net.get_real(vout)
        net.do_step(k * H, H)
    state = json.loads(json.dumps(net._get_fmu_state()))
    inputs = [random_s(rng) for _ in range(30)]

    def replay():
        out = []
        for i, s in enumerate(inputs):
            net.set_real(vin, s)
            out.append(net.get_real(vout))
            assert net.do_step((60 + i) * H, H)
        return out
    first = replay()
    net._set_fmu_state(state)
    assert replay() == first


@pytest.mark.parametrize("t,h", [(0.005, H), (0.0, 2 * H), (H, H)])
def test_slave_refuses_steps_off_its_grid(tables_dir, t, h):
    net = new_slave(tables_dir)
    assert net.do_step(t, h) is False       # refused: the instance is in FMI's Error state
    assert net.do_step(0.0, H) is False     # and stays there (only get, reset, free allowed)
    assert new_slave(tables_dir).do_step(0.0, H) is True


def test_slave_refuses_to_step_past_its_tables(tables_dir, paper20):
    net = new_slave(tables_dir)
    n = paper20.simulation.n_steps
    for k in range(n):
        assert net.do_step(k * H, H)
    assert net.do_step(n * H, H) is False


def test_slave_refuses_a_start_time_other_than_zero(tables_dir):
    net = new_slave(tables_dir, start_time=1.0)
    assert "start time" in net.invalid
    assert net.do_step(1.0, H) is False


# ---- stage 2: the built FMU through fmpy ------------------------------------------------------
@pytest.fixture(scope="module")
def network_fmu(tables_dir, tmp_path_factory):
    from swarm_fmu_fmus.build_network import ensure_network_fmu
    d = tmp_path_factory.mktemp("net_fmu")
    path = ensure_network_fmu(tables_dir / network_tables.FILE_NAME, d / "SwarmNetwork.fmu")
    yield path, Fmu(extract(str(path), str(d / "x")))
    shutil.rmtree(d, ignore_errors=True)


def test_fmpy_validation_of_the_network_fmu_is_clean(network_fmu):
    assert validate_fmu(str(network_fmu[0])) == []


def test_model_structure_declares_the_direct_feedthrough(network_fmu):
    md = read_model_description(str(network_fmu[0]))
    deps = {u.variable.name: sorted(v.name for v in u.dependencies) for u in md.outputs}
    assert deps["sat1.coord_K"] == []
    assert deps["sat1.coord_S[2]"] == deps["sat1.coord_Phi"] == sorted(S_IN[3:])   # senders 2, 3, 4
    assert deps["sat3.coord_Phi"] == sorted(S_IN[:6] + S_IN[9:])                 # senders 1, 2, 4


def test_built_fmu_equals_the_network_block_and_rolls_back(network_fmu, paper20):
    inst = Instance(network_fmu[1], "net")
    try:
        inst.setup(0.0)
        inst.exit_initialization()
        write, read, step = inst.real_writer(S_IN), inst.real_reader(COORD_OUT), inst.stepper()
        ref, rng = make_network(paper20), random.Random(3)
        inputs = [random_s(rng) for _ in range(300)]
        out = []
        for k, s in enumerate(inputs):
            write(s)
            out.append(read())
            assert out[-1] == rows(ref, k, s), f"step {k}"
            if k == 199:
                state = inst.get_state()
            step(k * H, H)
        inst.set_state(state)
        inst.free_state(state)
        step(199 * H, H)
        for k in range(200, 300):
            write(inputs[k])
            assert read() == out[k]
            step(k * H, H)
    finally:
        inst.terminate_and_free()
