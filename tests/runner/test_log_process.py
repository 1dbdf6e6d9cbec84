"""Which runs write their MCAP in a process of its own (procs_policy.background_log, used by
assemble.open_recorder), and the fallback to the in-process recorder when no process can be made.
The recorder itself: tests/lib/mcaplog/test_mcap_background.py."""
import errno
import os
import sys
import threading
import time
from pathlib import Path

import pytest

from swarm_fmu.mcaplog import McapRecorder
from swarm_fmu.mcaplog.background import BackgroundRecorder

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork: Linux only")


def test_policy(monkeypatch):
    from swarm_fmu_runner.procs_policy import CORE, IDLE, background_log

    class P:
        processes = 2
    monkeypatch.delenv("SWARM_FMU_LOG_PROCESS", raising=False)
    assert background_log(None, cpus=2, threads=1) == CORE
    assert background_log(None, cpus=1, threads=1) is None       # no core to spare, nothing to wait for
    assert background_log(P(), cpus=2, threads=1) == IDLE        # the plant's processes take both
    assert background_log(None, cpus=2, threads=1, processes=3) == IDLE
    assert background_log(P(), cpus=4, threads=1) == CORE
    assert background_log(None, cpus=8, threads=2) is None       # another thread: never fork
    monkeypatch.setenv("SWARM_FMU_LOG_PROCESS", "0")
    assert background_log(None, cpus=8, threads=1) is None
    assert background_log(P(), cpus=2, threads=1) is None
    monkeypatch.setenv("SWARM_FMU_LOG_PROCESS", "1")
    assert background_log(None, cpus=1, threads=1) == CORE
    assert background_log(P(), cpus=2, threads=1) == IDLE
    assert background_log(None, cpus=8, threads=2) is None       # not even when asked
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:                                                          # counted by default
        assert background_log(None, cpus=8) is None
    finally:
        stop.set()
        t.join()


@pytest.mark.parametrize("idle", [False, True])
def test_the_log_process_at_idle_priority_where_asked(idle, tmp_path):
    rec = BackgroundRecorder.start(idle=idle)
    try:
        assert os.sched_getscheduler(rec._pid) == os.SCHED_OTHER   # its imports and open: normal
        rec.open(tmp_path / "x.mcap", ("a",), ())
        assert _policy_becomes(rec._pid, os.SCHED_IDLE) if idle else os.sched_getscheduler(rec._pid) == os.SCHED_OTHER
        assert rec.close("ok") == tmp_path / "x.mcap"
    finally:
        rec.reap()


def _policy_becomes(pid, policy, timeout=5.0) -> bool:
    for _ in range(int(timeout / 0.01)):
        if os.sched_getscheduler(pid) == policy:
            return True
        time.sleep(0.01)
    return False


def test_an_idle_log_process_that_falls_behind_gets_its_normal_priority_back(tmp_path):
    """Stopped (as busy programs beside the run would all but stop it), the idle child lets the
    pipe fill; before the write that would wait for it, it is given SCHED_OTHER back. So a run
    never waits on an idle-priority log (beside two busy loops that had made a run 6-15 times
    slower)."""
    import signal
    from swarm_fmu.mcaplog import read_mcap
    rec = BackgroundRecorder.start(idle=True)
    rec.open(tmp_path / "x.mcap", ("a",), ())
    assert _policy_becomes(rec._pid, os.SCHED_IDLE)
    os.kill(rec._pid, signal.SIGSTOP)
    resume = threading.Timer(1.0, os.kill, (rec._pid, signal.SIGCONT))
    resume.start()
    def step():
        rec.write_step(len(written) * 10_000_000, [[0.1] * 22], ([0.0] * 3, [0.0] * 3), (), ())
        written.append(1)
    written = []
    try:
        while rec._idle:                                          # until a batch would not fit
            step()
            assert len(written) < 100_000
        assert os.sched_getscheduler(rec._pid) == os.SCHED_OTHER  # given back while still stopped
        assert rec._queued() > rec._pipe_size // 2
    finally:
        resume.join()
    while not rec._idle:                                          # caught up: idle again
        step()
        time.sleep(0.001)
        assert len(written) < 200_000
    assert os.sched_getscheduler(rec._pid) == os.SCHED_IDLE
    steps = len(written)
    path = rec.close("ok")
    rec.reap()
    assert len(read_mcap(path)["/sat/a/state"]) == steps


def test_an_idle_log_process_gets_its_normal_priority_back_to_finish(tmp_path):
    import signal
    rec = BackgroundRecorder.start(idle=True)
    rec.open(tmp_path / "x.mcap", ("a",), ())
    assert _policy_becomes(rec._pid, os.SCHED_IDLE)
    os.kill(rec._pid, signal.SIGSTOP)                             # (so that it cannot exit yet)
    try:
        rec.finish("ok")
        assert os.sched_getscheduler(rec._pid) == os.SCHED_OTHER
    finally:
        os.kill(rec._pid, signal.SIGCONT)
    assert rec.close("ok") == tmp_path / "x.mcap"
    rec.reap()


def test_idle_only_where_the_normal_priority_can_be_given_back(tmp_path, monkeypatch):
    """Where a process may not leave SCHED_IDLE again (no CAP_SYS_NICE, RLIMIT_NICE below 20),
    the log's process stays at its normal priority: an idle one could not be helped."""
    from swarm_fmu.mcaplog import log_process
    real = os.sched_setscheduler

    def no_way_back(pid, policy, param):
        if policy != os.SCHED_IDLE and os.sched_getscheduler(pid) == os.SCHED_IDLE:
            raise PermissionError(1, "Operation not permitted")
        return real(pid, policy, param)
    assert log_process.can_leave_idle()
    monkeypatch.setattr(os, "sched_setscheduler", no_way_back)   # (the forked child has it too)
    assert not log_process.can_leave_idle()
    rec = BackgroundRecorder.start(idle=True)
    rec.open(tmp_path / "x.mcap", ("a",), ())
    try:
        assert not rec._may_idle and not rec._idle
        time.sleep(0.05)
        assert os.sched_getscheduler(rec._pid) == os.SCHED_OTHER
    finally:
        rec.close("ok")
        rec.reap()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER             # the probe's thread, not this one


def test_a_run_over_every_core_logs_from_a_process_at_idle_priority(tmp_path, monkeypatch, fmu_dir):
    """execute(processes=P) with P processes on P cores: the log's process is started idle (its
    bytes are the in-process recorder's: tests/runner/test_plant_procs.py)."""
    from swarm_fmu.mcaplog import read_mcap
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner import assemble, procs_policy
    monkeypatch.delenv("SWARM_FMU_LOG_PROCESS", raising=False)
    monkeypatch.setattr(procs_policy, "usable_cpus", lambda: 2)
    monkeypatch.setattr(procs_policy.threading, "active_count", lambda: 1)   # (pytest-xdist's threads)
    started, start = [], BackgroundRecorder.start.__func__

    def spy(cls, stepc=None, idle=False):
        started.append(idle)
        return start(cls, stepc, idle)
    monkeypatch.setattr(BackgroundRecorder, "start", classmethod(spy))
    ring = Path(__file__).resolve().parents[2] / "scenarios" / "ring-64.yaml"
    sc = load_scenario(ring, ["satellites.generate.count=4", "simulation.t_end=0.2"])
    for processes, want in ((2, [True]), (1, [False])):
        started.clear()
        res = assemble.execute(sc, tmp_path / f"p{processes}.mcap", "fmu", fmu_dir=fmu_dir, processes=processes)
        assert res.status == "ok" and started == want
        assert len(read_mcap(tmp_path / f"p{processes}.mcap")["/sat/sat4/state"]) == 3


def test_no_process_to_be_had_the_log_is_written_in_process(tmp_path, monkeypatch, paper):
    """fork failing (EAGAIN): no descriptor left open, and the run's recorder is the in-process one."""
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import open_recorder
    monkeypatch.delenv("SWARM_FMU_LOG_PROCESS", raising=False)
    monkeypatch.setattr("swarm_fmu_runner.procs_policy.background_log", lambda plant=None: "core")

    def no_fork():
        raise BlockingIOError(errno.EAGAIN, "Resource temporarily unavailable")
    monkeypatch.setattr(os, "fork", no_fork)
    before = set(os.listdir("/proc/self/fd"))
    with pytest.raises(BlockingIOError):
        BackgroundRecorder(tmp_path / "x.mcap", ("a",), ())
    assert set(os.listdir("/proc/self/fd")) <= before
    sc = load_scenario(paper, ["simulation.t_end=0.05"])
    rec = open_recorder(sc, tmp_path / "y.mcap", "direct")
    assert type(rec) is McapRecorder
    rec.close("ok")


def test_started_and_discarded_creates_nothing(tmp_path):
    rec = BackgroundRecorder.start()
    pid = rec._pid
    rec.discard()
    assert not os.path.exists(f"/proc/{pid}")                   # reaped
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError):
        rec.open(tmp_path / "x.mcap", ("a",), ())



def _state(pid):
    """'Z' (exited, not yet waited for), another state letter, or None: gone (reaped)."""
    try:
        stat = open(f"/proc/{pid}/stat").read()
    except OSError:
        return None
    return stat[stat.rindex(")") + 2]


def test_close_answers_when_the_file_is_final_and_the_exit_is_reaped_later(tmp_path):
    """close() does not wait for the child's exit (its ~5 ms of unmapping overlap the caller's
    next work); reap() waits for it, and the next start() reaps one that has exited meanwhile."""
    import time
    from swarm_fmu.mcaplog import background, read_metadata
    rec = BackgroundRecorder(tmp_path / "x.mcap", ("a",), ())
    pid = rec._pid
    assert rec.close("ok") == tmp_path / "x.mcap"
    assert read_metadata(tmp_path / "x.mcap")["swarm_fmu_status"]["status"] == "ok"   # final already
    assert pid in background._EXITING
    rec.reap()
    assert _state(pid) is None and pid not in background._EXITING
    rec.reap()                                                     # twice: nothing to wait for
    other = BackgroundRecorder(tmp_path / "y.mcap", ("a",), ())
    first = other._pid
    other.close("ok")
    deadline = time.monotonic() + 30
    while _state(first) != "Z" and time.monotonic() < deadline:   # exited, a zombie until reaped
        time.sleep(0.01)
    assert _state(first) == "Z"
    BackgroundRecorder.start().discard()                           # reaps it, and its own at once
    assert _state(first) is None and not background._EXITING


def test_execute_leaves_no_log_process_behind(tmp_path, paper, monkeypatch):
    """A run whose log has its own process returns with that process reaped (not a zombie)."""
    from swarm_fmu.mcaplog import background
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import execute
    monkeypatch.setattr("swarm_fmu_runner.procs_policy.background_log", lambda plant=None, processes=1: "core")
    forked = []
    start = BackgroundRecorder.start.__func__

    def spy(cls, stepc=None, idle=False):
        rec = start(cls, stepc, idle)
        forked.append(rec._pid)
        return rec
    monkeypatch.setattr(BackgroundRecorder, "start", classmethod(spy))
    res = execute(load_scenario(paper, ["simulation.t_end=0.2"]), tmp_path / "r.mcap", "direct")
    assert res.status == "ok" and len(forked) == 1
    assert _state(forked[0]) is None and not background._EXITING


def test_finish_lets_the_child_finish_the_file_before_close_waits(tmp_path):
    """finish() sends the close and returns; the child makes the file final on its own; close()
    then answers with it, and a second finish or close changes nothing."""
    rec = BackgroundRecorder(tmp_path / "x.mcap", ("a",), ())
    rec.write_step(0, [[0.0] * 22], ([0.0] * 3, [0.0] * 3), (), ())
    rec.finish("interrupted", "stopped")
    target = tmp_path / "x.interrupted.mcap"
    for _ in range(500):
        if target.exists():
            break
        time.sleep(0.01)
    assert target.exists() and not rec._closed                   # final before close() was called
    rec.finish("ok")
    assert rec.close("ok") == target and rec.close() == target   # finish's status, not close's
    rec.reap()
    from swarm_fmu.mcaplog import read_mcap, read_metadata
    assert read_metadata(target)["swarm_fmu_status"]["status"] == "interrupted"
    assert len(read_mcap(target)["/sat/a/state"]) == 1


def test_finish_to_a_child_that_is_gone_is_said_by_close(tmp_path):
    import signal
    from swarm_fmu.mcaplog.recovery import McapWriteError
    rec = BackgroundRecorder(tmp_path / "x.mcap", ("a",), ())
    os.kill(rec._pid, signal.SIGKILL)
    os.waitpid(rec._pid, 0)
    from swarm_fmu.mcaplog import background
    background._EXITING.discard(rec._pid)
    rec.finish("ok")                                              # no exception here
    with pytest.raises(McapWriteError, match="ended unexpectedly|Broken pipe"):
        rec.close("ok")


def test_execute_closes_the_plant_while_the_log_process_finishes_the_file(tmp_path, paper, monkeypatch):
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner import plant_direct
    from swarm_fmu_runner.assemble import execute
    monkeypatch.setattr("swarm_fmu_runner.procs_policy.background_log", lambda plant=None, processes=1: "core")
    order = []
    for name in ("finish", "close"):
        real = getattr(BackgroundRecorder, name)
        monkeypatch.setattr(BackgroundRecorder, name,
                            lambda self, *a, _real=real, _name=name, **k: order.append(_name) or _real(self, *a, **k))
    closing = plant_direct.DirectPlant.close
    monkeypatch.setattr(plant_direct.DirectPlant, "close", lambda self: order.append("plant") or closing(self))
    res = execute(load_scenario(paper, ["simulation.t_end=0.2"]), tmp_path / "r.mcap", "direct")
    assert res.status == "ok" and res.log == tmp_path / "r.mcap"
    assert order == ["finish", "plant", "close"]


@pytest.mark.parametrize("engine", ["fmu", "direct"])
def test_a_sweeps_runs_write_their_logs_in_process(tmp_path, monkeypatch, fmu_dir, engine):
    """Even where a run alone would fork its log's process (the policy says yes here): forked per
    run from a sweep's process, which holds the FMU pool, it made a serial run ~20 % slower
    (measured, docs/performance.md), so run_one asks execute() for the log in process."""
    from swarm_fmu_runner.cli.swarm_run import main
    monkeypatch.delenv("SWARM_FMU_LOG_PROCESS", raising=False)
    monkeypatch.setattr("swarm_fmu_runner.procs_policy.background_log", lambda plant=None, processes=1: "core")
    forked = []
    start = BackgroundRecorder.start.__func__
    monkeypatch.setattr(BackgroundRecorder, "start", classmethod(lambda cls, stepc=None, idle=False: forked.append(1) or start(cls, stepc, idle)))
    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "montecarlo.yaml"
    assert main([str(scenario), "-q", "--workers", "0", "--engine", engine, "--fmu-dir", str(fmu_dir),
                 "-o", str(tmp_path / "sweep"), "--set", "sweep.runs=2", "--set", "simulation.t_end=0.3"]) == 0
    assert forked == [] and len(list((tmp_path / "sweep").glob("run-*.mcap"))) == 2

PROBE = r"""
import sys, threading
from pathlib import Path
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_runner.assemble import execute
sc = load_scenario(sys.argv[1], ["simulation.t_end=0.5"])
res = execute(sc, Path(sys.argv[2]), "direct")
print(res.status, threading.active_count(), "mcap.writer" in sys.modules, "orjson" in sys.modules)
"""


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="one core: the log is written in process")
def test_a_run_with_its_log_process_never_loads_the_writer_here(tmp_path, paper):
    """The simulating process forks the log's process before the plant is made and imports
    neither mcap's writer nor orjson (about 35 ms of its start-up): the child does."""
    import subprocess
    env = {k: v for k, v in os.environ.items() if k != "SWARM_FMU_LOG_PROCESS"}
    p = subprocess.run([sys.executable, "-c", PROBE, str(paper), str(tmp_path / "r.mcap")], capture_output=True,
                       text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["ok", "1", "False", "False"]
    from swarm_fmu.mcaplog import read_metadata
    assert read_metadata(tmp_path / "r.mcap")["swarm_fmu_status"]["steps"] == 6


def test_a_log_process_that_dies_before_opening_falls_back_to_in_process(tmp_path, paper, monkeypatch):
    """The started process gone before the log is opened (killed, failed to import): open()
    raises a plain OSError and open_recorder writes the log in this process."""
    import signal
    from swarm_fmu.scenario.loader import load_scenario
    from swarm_fmu_runner.assemble import open_recorder
    assert BackgroundRecorder.start().close() is None          # never opened: ended, nothing made
    monkeypatch.setattr("swarm_fmu_runner.procs_policy.background_log", lambda plant=None: "core")
    started = BackgroundRecorder.start()
    os.kill(started._pid, signal.SIGKILL)
    os.waitpid(started._pid, 0)
    started._pid = os.getpid()           # reaped here already: _end must not wait for it again
    monkeypatch.setattr(os, "waitpid", lambda pid, flags: (pid, 0))
    sc = load_scenario(paper, ["simulation.t_end=0.05"])
    rec = open_recorder(sc, tmp_path / "y.mcap", "direct", started=started)
    assert type(rec) is McapRecorder
    assert rec.close("ok") == tmp_path / "y.mcap"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["y.mcap"]


GATHERED = r"""
import os, sys
from pathlib import Path
from swarm_fmu.mcaplog.background import BackgroundRecorder
from swarm_fmu.scenario.loader import load_scenario
from swarm_fmu_runner.assemble import execute
scenario, fmu_dir, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
sent, real = [], BackgroundRecorder.write_raw
BackgroundRecorder.write_raw = lambda self, *a: sent.append(1) or real(self, *a)
sc = load_scenario(scenario, ["simulation.t_end=2"])
logs = {}
for mode in ("0", "1"):
    os.environ["SWARM_FMU_LOG_PROCESS"] = mode
    res = execute(sc, out / f"{mode}.mcap", "fmu", fmu_dir=fmu_dir)
    logs[mode] = (out / f"{mode}.mcap").read_bytes()
print(res.status, len(sent), sc.simulation.n_steps // sc.simulation.log_every + 1, logs["0"] == logs["1"])
"""


@pytest.mark.parametrize("name", ["paper-wheels", "faults-network", "faults-actuator"])
def test_steps_gathered_in_the_log_process_write_the_in_process_bytes(tmp_path, name, fmu_dir):
    """The FMU engine's steps cross as one copy of the plant's values (McapSink -> write_raw,
    the states, reference and extras gathered in the log's process): the same bytes as the
    in-process recorder, with extra components (wheels), lost/held links, a stuck actuator.
    In a fresh process: this one may have threads left by other tests (the log then stays here)."""
    import subprocess
    from pathlib import Path
    scenario = Path(__file__).parents[2] / "scenarios" / f"{name}.yaml"
    p = subprocess.run([sys.executable, "-c", GATHERED, str(scenario), str(fmu_dir), str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    status, sent, logged, same = p.stdout.split()
    assert status == "ok" and sent == logged and same == "True", p.stdout
