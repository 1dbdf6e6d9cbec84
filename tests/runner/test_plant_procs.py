"""The FMU plant over several processes (runner/plant_procs.py, swarm-run --processes P):
bit-identical to one process, the same errors, and nothing left behind (processes, shared
memory) after a normal run, a failure, an interrupt or a killed master."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_runner.assemble import execute, make_plant
from swarm_fmu_runner.plant_procs import ProcessPlant, auto_processes, split, BREAK_EVEN_N

ROOT = Path(__file__).resolve().parents[2]
RING = ROOT / "scenarios" / "ring-64.yaml"
FAULTS = ROOT / "scenarios" / "faults-isolated.yaml"
PAPER = ROOT / "scenarios" / "paper.yaml"
SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]


def _kids(pid, live=False):
    """Child processes of ``pid`` (from /proc: any start method); ``live``: zombies excluded."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2:].split()
            if int(fields[1]) == pid and not (live and fields[0] == "Z"):
                out.append(int(d.name))
    return out


def _children():
    """Live child processes of this one, but multiprocessing's resource tracker (one per
    process, started with the first spawn; it stays)."""
    from multiprocessing import resource_tracker
    tracker = getattr(resource_tracker._resource_tracker, "_pid", None)
    return [k for k in _kids(os.getpid(), live=True) if k != tracker]


def _shm():
    """The named shared-memory blocks (/dev/shm): the plant's would be SharedMemory's psm_* or a
    multiprocessing heap's pym-* (it unlinks its own at once); the named semaphores (sem.*) other
    processes on the machine make come and go, and the plant uses none (its messages go by pipes)."""
    if not os.path.isdir("/dev/shm"):
        return []
    return sorted(f for f in os.listdir("/dev/shm") if not f.startswith("sem."))


@pytest.fixture
def clean():
    """Asserts that the test leaves no child process and no new /dev/shm entry behind (within
    10 s: /dev/shm is the machine's, where a test running beside this one may hold a block)."""
    before_kids, before_shm = set(_children()), set(_shm())
    yield
    deadline = time.monotonic() + 10
    while (set(_children()) - before_kids or set(_shm()) - before_shm) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert set(_children()) - before_kids == set()
    assert set(_shm()) - before_shm == set()


class Trace:
    """A sink keeping everything the master sees at every step, as plain lists."""

    def __init__(self):
        self.rows, self.gathered = [], []

    def __call__(self, k, t, plant, network, s):
        self.rows.append((k, t, [list(x) for x in plant.x], list(plant.ref), [list(o) for o in plant.out],
                          [list(v) for v in s]))
        # the sinks' fast path: the step's values as one array, each satellite's x, out, s by its slots
        v = np.frombuffer(plant.values())
        assert len(v) == plant.n_values
        self.gathered.append(([v[list(sl)].tolist() for sl in plant.state_slots], v[list(plant.ref_slots)].tolist()))


def _run(sc, out, processes, fmu_dir, master_share=None, sinks=(), gathered=False):
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.master import run
    if processes == 1:
        plant = make_plant(sc, "fmu", fmu_dir)
    else:
        from swarm_fmu_fmus.build import ensure_built
        plant = ProcessPlant(sc, ensure_built(fmu_dir), processes, master_share=master_share)
    if out is None:
        trace = Trace()
        try:
            run(sc, plant, make_network(sc), [trace, *sinks])
        finally:
            plant.close()
        return trace.rows if not gathered else trace.gathered
    return execute(sc, out, "fmu", plant=plant)


def test_split_keeps_the_order_and_gives_every_worker_a_share():
    assert split(7, 1) == [(0, 7)]
    assert split(7, 3, 0.0) == [(0, 0), (0, 4), (4, 7)]
    assert split(10, 2, 0.45) == [(0, 4), (4, 10)]
    for n in range(2, 12):
        for p in range(2, min(n, 5) + 1):
            for share in (None, 0.0, 0.3, 0.9):
                s = split(n, p, share)
                assert s[0][0] == 0 and s[-1][1] == n and len(s) == p
                assert all(a[1] == b[0] for a, b in zip(s, s[1:])) and all(b > a for a, b in s[1:])


@pytest.mark.parametrize("processes, share", [(2, None), (3, None), (3, 0.0), (4, 0.25)])
def test_trajectories_are_bit_identical_to_one_process(fmu_dir, clean, processes, share):
    sc = load_scenario(RING, ["satellites.generate.count=7", "simulation.t_end=0.2"])   # 7: not divisible by 3
    one = _run(sc, None, 1, fmu_dir)
    more = _run(sc, None, processes, fmu_dir, share)
    assert len(one) == len(more) == sc.simulation.n_steps + 1
    assert one == more


def test_the_network_computes_its_rows_ahead_while_the_workers_step(fmu_dir, clean):
    # master.run calls network.prefetch(k + 1) before advance: on the ring (every delay > h)
    # every step's rows but those of the first two are computed while the workers step
    from swarm_fmu.network.make import make_network
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.master import run
    sc = load_scenario(RING, ["satellites.generate.count=5", "simulation.t_end=0.2"])
    plant, net = ProcessPlant(sc, ensure_built(fmu_dir), 2), make_network(sc)
    try:
        run(sc, plant, net, [])
    finally:
        plant.close()
    assert net.rows_ahead == sc.simulation.n_steps - 1 == 19


@pytest.mark.parametrize("processes", [1, 2])
def test_the_wall_time_includes_making_the_plant_at_every_processes(fmu_dir, tmp_path, clean, monkeypatch,
                                                                    processes):
    # swarm-run passes --processes to execute(), which makes the plant inside its clock (with
    # P > 1 the plant was made before, and its making left out of the wall time)
    from swarm_fmu_runner import assemble
    made, kinds = assemble.make_plant, []

    def slow(*args, **kw):
        time.sleep(0.5)
        plant = made(*args, **kw)
        kinds.append(type(plant).__name__)
        return plant
    monkeypatch.setattr(assemble, "make_plant", slow)
    sc = load_scenario(RING, ["satellites.generate.count=4", "simulation.t_end=0.05"])
    res = assemble.execute(sc, tmp_path / "r.mcap", "fmu", fmu_dir=fmu_dir, processes=processes)
    assert res.status == "ok" and res.wall_s >= 0.5
    assert kinds == ["FmuPlant" if processes == 1 else "ProcessPlant"]


@pytest.mark.parametrize("processes, share", [(2, None), (3, 0.0)])
def test_the_values_the_sinks_gather_are_bit_identical_to_one_process(fmu_dir, clean, processes, share):
    # values() and state_slots: what SummarySink and a log's own process read each step; the
    # workers run ahead of the sinks, so this holds only if their x, s and out were kept in time
    sc = load_scenario(RING, ["satellites.generate.count=7", "simulation.t_end=0.2"])
    one = _run(sc, None, 1, fmu_dir, gathered=True)
    more = _run(sc, None, processes, fmu_dir, share, gathered=True)
    assert len(one) == len(more) == sc.simulation.n_steps + 1
    assert one == more
    assert one[-1][0][6][:6] != one[0][0][6][:6]                 # sat7's state moved: not a constant


def test_actuator_faults_and_their_applied_torque_are_bit_identical(fmu_dir, clean):
    sc = load_scenario(FAULTS, ["simulation.t_end=0.3", "faults.actuators=[{satellite: sat3, fail_time: 0.1,"
                                " stuck_B: [0.05, 0, 0]}]"])
    one = _run(sc, None, 1, fmu_dir)
    assert one == _run(sc, None, 2, fmu_dir) == _run(sc, None, 4, fmu_dir, 0.25)
    assert one[-1][4][2][3:6] == [0.05, 0.0, 0.0]           # sat3's applied torque: stuck


def test_the_mcap_is_byte_identical_to_one_process(fmu_dir, tmp_path, clean):
    sc = load_scenario(RING, ["satellites.generate.count=7", "simulation.t_end=0.3", "simulation.log_every=2"])
    a = _run(sc, tmp_path / "one.mcap", 1, fmu_dir)
    b = _run(sc, tmp_path / "three.mcap", 3, fmu_dir)
    assert a.status == b.status == "ok"
    assert (tmp_path / "one.mcap").read_bytes() == (tmp_path / "three.mcap").read_bytes()
    assert repr(a.summary.table()) == repr(b.summary.table())


def test_a_worker_fmu_failure_names_the_instance_and_time_and_keeps_a_valid_log(fmu_dir, tmp_path, clean):
    sets = ["simulation.h=0.5", "controller.u_max=null", "simulation.t_end=50", "simulation.log_every=1"]
    sc = load_scenario(PAPER, sets)
    one = _run(sc, tmp_path / "one.mcap", 1, fmu_dir)
    two = _run(sc, tmp_path / "two.mcap", 2, fmu_dir, master_share=0.0)     # every FMU in a worker
    assert one.status == two.status == "failed"
    assert two.message == one.message
    assert "'sat1.dynamics'" in two.message and "t = 1 s" in two.message and "non-finite" in two.message
    failed = tmp_path / "two.failed.mcap"
    assert list(read_mcap(failed)["/sat/sat1/state"].index) == [0.0, 0.5, 1.0]
    assert read_metadata(failed)["swarm_fmu_status"]["status"] == "failed"
    assert failed.read_bytes() == (tmp_path / "one.failed.mcap").read_bytes()


def test_a_worker_that_dies_fails_the_run_with_its_satellites_and_time(fmu_dir, tmp_path, clean):
    sc = load_scenario(RING, ["satellites.generate.count=6", "simulation.t_end=1", "simulation.log_every=1"])
    from swarm_fmu_fmus.build import ensure_built
    plant = ProcessPlant(sc, ensure_built(fmu_dir), 2)

    class Kill:
        def __call__(self, k, t, plant_, network, s):
            if k == 5:
                os.kill(plant._procs[0].pid, signal.SIGKILL)
    from swarm_fmu.network.make import make_network
    from swarm_fmu_runner.master import run
    with pytest.raises(Exception) as e:
        run(sc, plant, make_network(sc), [Kill()])
    plant.close()
    assert "worker process 1" in str(e.value) and "sat4..sat6" in str(e.value)
    assert "signal 9" in str(e.value)
    assert re.search(r"t = 0\.0[56] s", str(e.value))        # the step it was killed in, or the next


def test_keyboard_interrupt_mid_run_keeps_the_log_and_stops_the_workers(fmu_dir, tmp_path, clean):
    sc = load_scenario(RING, ["satellites.generate.count=6", "simulation.t_end=1", "simulation.log_every=1"])
    from swarm_fmu_fmus.build import ensure_built
    plant = ProcessPlant(sc, ensure_built(fmu_dir), 3)
    pids = [p.pid for p in plant._procs]

    class Stop:
        def __call__(self, k, t, plant_, network, s):
            if k == 3:
                raise KeyboardInterrupt

    res = _interrupting_execute(sc, tmp_path / "x.mcap", plant, Stop())
    assert res.status == "interrupted"
    assert list(read_mcap(res.log)["/sat/sat1/state"].index)[-1] == pytest.approx(0.03)
    assert all(not Path(f"/proc/{p}").exists() or "Z" in Path(f"/proc/{p}/stat").read_text().split()[2]
               for p in pids)


def _interrupting_execute(sc, out, plant, sink):
    """execute with ``sink`` after its own (a StopOnSignal stand-in)."""
    return execute(sc, out, "fmu", plant=plant, stop=sink)


def test_auto_chooses_one_process_below_the_break_even(monkeypatch):
    from swarm_fmu_runner import procs_policy
    assert BREAK_EVEN_N == 256                                                    # measured (procs_policy)
    below, at = (load_scenario(RING, [f"satellites.generate.count={n}"]) for n in (255, 256))
    assert auto_processes(below, "fmu", cpus=2) == 1 and auto_processes(at, "fmu", cpus=2) == 2
    assert auto_processes(at, "fmu", cpus=4) == 2 and auto_processes(at, "fmu", cpus=1) == 1
    monkeypatch.setattr(procs_policy, "BREAK_EVEN_N", None)                       # none measured: always 1
    assert auto_processes(load_scenario(RING, ["satellites.generate.count=1000"]), "fmu", cpus=2) == 1
    monkeypatch.setattr(procs_policy, "BREAK_EVEN_N", 128)                        # the rule at another size
    small = load_scenario(RING, ["satellites.generate.count=127"])
    big = load_scenario(RING, ["satellites.generate.count=128"])
    assert auto_processes(small, "fmu", cpus=2) == 1
    assert auto_processes(big, "fmu", cpus=2) == 2
    assert auto_processes(big, "fmu", cpus=1) == 1
    assert auto_processes(big, "direct", cpus=2) == 1


@pytest.mark.parametrize("extra, why", [
    (["--engine", "direct"], "the direct engine runs in one process"),
    (["--set", "satellites.generate.count=2", "--processes", "3"], "more worker processes than satellites"),
    (["--processes", "0"], "a whole number >= 1, or auto"),
    (["--processes", "many"], "a whole number >= 1, or auto"),
])
def test_processes_it_cannot_honour_are_a_usage_error(tmp_path, extra, why):
    args = ["--processes", "2"] + extra if "--processes" not in extra else extra
    p = subprocess.run(SWARM_RUN + [str(RING), "-o", str(tmp_path / "x.mcap"), *args],
                       capture_output=True, text=True)
    assert p.returncode == 2 and why in p.stderr and "Traceback" not in p.stderr
    assert not any(tmp_path.iterdir())


def test_own_fmus_are_refused_with_more_than_one_process(tmp_path):
    wheels = ROOT / "scenarios" / "paper-wheels.yaml"
    p = subprocess.run(SWARM_RUN + [str(wheels), "-o", str(tmp_path / "x.mcap"), "--processes", "2"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "runs the built-in FMUs only" in p.stderr and "Traceback" not in p.stderr
    assert not any(tmp_path.iterdir())


#: simulated seconds of a run that a test stops from outside: long enough to be running still when
#: the signal comes, short enough that its set-up (the network's checks) stays quick
LONG_RUN = 3000


def _ring_cmd(tmp_path, fmu_dir, t_end):
    return SWARM_RUN + [str(RING), "--set", "satellites.generate.count=8", "--set", f"simulation.t_end={t_end}",
                        "--processes", "2", "--fmu-dir", str(fmu_dir), "-q", "-o", str(tmp_path / "r.mcap")]


def _wait_for_workers(p, n=1, timeout=60):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kids = _kids(p.pid)
        if len(kids) >= n:
            time.sleep(1.5)            # the workers build their FMUs; the run starts
            return _kids(p.pid)
        time.sleep(0.05)
    raise AssertionError("no worker started")


def _default_sigint():
    # a child of a non-interactive shell's background job inherits SIGINT ignored, and swarm-run
    # keeps an ignored SIGINT ignored (as Python does): give the run a terminal's disposition
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stepping(folder, p, timeout=120):
    """Wait until the run writes its log (the hidden .part file grew once more): it is stepping,
    past the workers' start."""
    deadline, first = time.monotonic() + timeout, None
    while time.monotonic() < deadline and p.poll() is None:
        parts = list(folder.glob(".*.part"))
        size = parts[0].stat().st_size if parts else 0
        if first is None and size:
            first = size
        elif first is not None and size > first:
            return
        time.sleep(0.05)
    raise AssertionError(f"the run did not start stepping (exit {p.poll()})")


def _gone(pids, timeout=10):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not any(Path(f"/proc/{q}").exists() for q in pids):
            return True
        time.sleep(0.05)
    return False


def test_swarm_run_processes_2_runs_and_leaves_nothing(fmu_dir, tmp_path):
    shm = set(_shm())
    p = subprocess.run(_ring_cmd(tmp_path, fmu_dir, 0.2), capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert set(read_mcap(tmp_path / "r.mcap")) >= {"/sat/sat8/state", "/reference"}
    assert set(_shm()) - shm == set()


def test_ctrl_c_to_the_process_group_stops_the_run_at_a_step_and_the_workers(fmu_dir, tmp_path):
    shm = set(_shm())
    p = subprocess.Popen(_ring_cmd(tmp_path, fmu_dir, LONG_RUN), stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=_default_sigint)
    kids = _wait_for_workers(p)
    _stepping(tmp_path, p)                     # the signal at a step, not during the workers' start
    os.killpg(p.pid, signal.SIGINT)            # as a terminal's Ctrl-C: master and workers
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted by SIGINT" in err and "Traceback" not in err
    frames = read_mcap(tmp_path / "r.interrupted.mcap")
    assert len(frames["/sat/sat8/state"]) > 0
    assert _gone(kids)
    assert set(_shm()) - shm == set()


def _spawned(pid):
    """pid's multiprocessing children (spawn_main in their command line): the workers, not the
    resource tracker."""
    out = []
    for k in _kids(pid, live=True):
        try:
            if b"spawn_main" in Path(f"/proc/{k}/cmdline").read_bytes():
                out.append(k)
        except OSError:
            pass
    return out


def test_ctrl_c_while_the_workers_start_is_an_interrupt_not_a_dead_worker(fmu_dir, tmp_path):
    # the signal reaches the worker while its interpreter starts and imports (before any code of
    # ours runs in it): found with a Ctrl-C 0.6 s after the start, the worker died of a
    # KeyboardInterrupt inside numpy's import and the master hung in multiprocessing's write of
    # the spawn pickle (or ended with exit 1: "could not set up the fmu engine")
    p = subprocess.Popen(_ring_cmd(tmp_path, fmu_dir, LONG_RUN), stderr=subprocess.PIPE, text=True,
                         start_new_session=True, preexec_fn=_default_sigint)
    deadline = time.monotonic() + 60
    while not (kids := _spawned(p.pid)) and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.005)
    assert kids, "no worker started"
    for k in kids:
        os.kill(k, signal.SIGINT)              # into the starting worker, then as a terminal does
    time.sleep(0.3)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted by SIGINT" in err and "Traceback" not in err and "KeyboardInterrupt" not in err
    assert _gone(kids)


def test_a_worker_killed_while_it_starts_fails_the_start_at_once(fmu_dir, clean):
    # a scenario large enough that its payload fills a pipe: multiprocessing wrote the spawn pickle
    # (scenario included) while holding the pipe's read end, so a child killed before reading it
    # left the master blocked for ever in ProcessPlant(...)
    import threading
    from swarm_fmu_fmus.build import ensure_built
    from swarm_fmu_runner.plant_procs import WorkerDied
    sc = load_scenario(RING, ["satellites.generate.count=256", "simulation.t_end=0.1"])
    paths = ensure_built(fmu_dir)
    got, building = [], threading.Event()

    def build():
        building.set()
        try:
            ProcessPlant(sc, paths, 2).close()
        except BaseException as e:             # noqa: BLE001 - the test reads it
            got.append(e)
    t = threading.Thread(target=build, daemon=True)
    t.start()
    building.wait()
    killed, deadline = [], time.monotonic() + 60
    while not killed and t.is_alive() and time.monotonic() < deadline:
        for k in _spawned(os.getpid()):        # the worker, as soon as it exists: its interpreter starts
            os.kill(k, signal.SIGKILL)
            killed.append(k)
        time.sleep(0.001)
    t.join(60)
    assert killed, "no worker was seen"
    assert not t.is_alive(), "ProcessPlant(...) still blocked 60 s after its worker was killed"
    assert len(got) == 1 and isinstance(got[0], WorkerDied), got
    assert "signal 9" in str(got[0])


def test_workers_do_not_outlive_a_killed_master(fmu_dir, tmp_path):
    p = subprocess.Popen(_ring_cmd(tmp_path, fmu_dir, LONG_RUN), stderr=subprocess.DEVNULL, start_new_session=True)
    kids = _wait_for_workers(p)
    assert kids
    os.kill(p.pid, signal.SIGKILL)
    p.wait(timeout=10)
    assert _gone(kids, timeout=15)


def test_worker_errors_come_back_as_json_not_pickle():
    """What a worker reports is JSON: an FmuError and the setup errors the caller handles are
    rebuilt as themselves; anything else is a RuntimeError with its text (never unpickled)."""
    import json
    from swarm_fmu.wiring.check import FmuInterfaceError
    from swarm_fmu_runner.fmu_error import FmuError
    from swarm_fmu_runner.plant_procs_worker import error_payload as _error_payload
    plant = ProcessPlant.__new__(ProcessPlant)
    plant._names = ["sat2..sat3"]

    class Odd(Exception):
        pass
    fmu = plant._error(0, _error_payload("actuate", FmuError("sat2.dynamics", "fmi2DoStep", 3, 1.5, ["[error] x"])))
    assert isinstance(fmu, FmuError) and (fmu.instance, fmu.time, fmu.log) == ("sat2.dynamics", 1.5, ["[error] x"])
    setup = plant._error(0, _error_payload("setup", FmuInterfaceError(["sat2: no variable torque_B"])))
    assert type(setup) is FmuInterfaceError and setup.problems == ["sat2: no variable torque_B"]
    other = plant._error(0, _error_payload("sliding", Odd(object())))
    assert type(other) is RuntimeError and "worker process 1 (sat2..sat3), sliding: Odd(" in str(other)
    json.loads(_error_payload("setup", Odd(lambda: 0)))          # always JSON, whatever it carries


def test_the_payload_builds_scenario_records_only(paper):
    """The worker's unpickler takes the scenario and wiring records (every scenario in
    scenarios/ round-trips equal) and refuses any other global, e.g. os.system."""
    import pickle
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu.wiring import swarm_wiring
    from swarm_fmu_runner.plant_procs_worker import dumps_payload, loads_payload
    for f in sorted(Path(paper).parent.glob("*.yaml")):
        sc = load_scenario(f)
        got_sc, paths, wiring = loads_payload(dumps_payload((sc, {"m": Path("/x.fmu")}, swarm_wiring(sc))))
        assert got_sc == sc and wiring == swarm_wiring(sc) and paths == {"m": Path("/x.fmu")}, f.name

    class Evil:
        def __reduce__(self):
            return (os.system, ("echo owned",))
    with pytest.raises(pickle.UnpicklingError, match="may not name posix.system"):
        loads_payload(pickle.dumps(Evil()))
    with pytest.raises(pickle.UnpicklingError, match="may not name builtins.eval"):
        loads_payload(pickle.dumps((eval, ("1",))))
