"""SIGINT and SIGTERM sent to a real, stepping `swarm-run` process: the MCAP is finalized with
every step up to the interruption as <stem>.interrupted.mcap, exit 130 / 143, no traceback, and
an existing good <stem>.mcap is untouched."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata

SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]


def _default_sigint():
    # A child of a non-interactive shell's background job inherits SIGINT ignored (and swarm-run
    # keeps an ignored SIGINT ignored, as Python does); give the run a terminal's disposition.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_until_stepping(folder, proc, timeout=120.0):
    """Wait for the hidden .part file to appear and grow twice (chunks being flushed)."""
    sizes, t0 = [], time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()[1]
        parts = list(folder.glob(".*.part"))
        if parts:
            size = parts[0].stat().st_size
            if not sizes or size > sizes[-1]:
                sizes.append(size)
            if len(sizes) >= 3:
                return sizes[-1]
        time.sleep(0.05)
    raise AssertionError(f"the run did not start writing within {timeout} s")


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, message", [(signal.SIGINT, 130, "interrupted by SIGINT"),
                                                (signal.SIGTERM, 143, "terminated by SIGTERM")])
def test_signal_finalizes_the_log_and_keeps_the_good_one(paper, fmu_dir, tmp_path, sig, code, message):
    out = tmp_path / "run.mcap"
    args = [str(paper), "--fmu-dir", str(fmu_dir), "-q", "-o", str(out)]
    good = subprocess.run(SWARM_RUN + args + ["--set", "simulation.t_end=0.5"], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    good_bytes = out.read_bytes()

    proc = subprocess.Popen(SWARM_RUN + args + ["--set", "simulation.t_end=1000", "--set", "simulation.log_every=1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)
    try:
        part_size = wait_until_stepping(tmp_path, proc)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err
    assert "Traceback" not in err and f"swarm-run: {message}" in err
    assert out.read_bytes() == good_bytes
    interrupted = tmp_path / "run.interrupted.mcap"
    assert interrupted.stat().st_size > part_size
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.interrupted.mcap", "run.mcap"]   # no .part left

    frames = read_mcap(interrupted)                     # finalized: read through its summary and indexes
    status = read_metadata(interrupted)["swarm_fmu_status"]
    assert status["status"] == "interrupted" and status["message"] == message
    n = int(status["steps"])
    t = frames["/sat/sat1/state"].index.to_numpy()
    assert 100 < n < 100_000 and len(t) == n
    np.testing.assert_allclose(t, np.arange(n) * 0.01, rtol=0, atol=1e-9)   # every step, none missing
    assert int(status["t_last_ns"]) == round(t[-1] * 1e9)
    for topic, df in frames.items():                    # every topic up to the same step
        assert len(df) == (5 * n if topic == "/tf" else n), topic
    assert f"run interrupted after t = {t[-1]:g} s; partial log kept: {interrupted}" in err


def test_a_signal_only_sets_a_flag_until_the_next_step_boundary():
    import os
    from swarm_fmu_runner.signals import Interrupted, StopOnSignal
    before = signal.getsignal(signal.SIGTERM)
    with StopOnSignal() as stop:
        os.kill(os.getpid(), signal.SIGTERM)            # delivered here, raises nothing here
        time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)             # the first signal is the one reported
        assert stop.signum == signal.SIGTERM
        with pytest.raises(Interrupted) as e:
            stop(0, 0.0, None, None, None)              # as the master's last sink
        assert e.value.signum == signal.SIGTERM and str(e.value) == "terminated by SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is before


def test_an_ignored_sigint_stays_ignored():
    from swarm_fmu_runner.signals import StopOnSignal
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with StopOnSignal():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


# ---- start-up: a signal at any moment after main's first line (issue 13, class 7) ----------

def _catches_sigterm(pid) -> bool:
    """Whether the process has a handler for SIGTERM (/proc/PID/status SigCgt): main's first act."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    except OSError:
        pass
    return False


def _start_and_wait_for_main(args, timeout=60.0):
    """Start swarm-run; return (process, seconds until main installed its SIGTERM handler)."""
    t0 = time.monotonic()
    proc = subprocess.Popen(SWARM_RUN + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)
    while not _catches_sigterm(proc.pid):
        if proc.poll() is not None or time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError(f"main never installed its handler: {proc.communicate()}")
        time.sleep(0.0005)
    return proc, time.monotonic() - t0


linux_proc = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads /proc/PID/status")


@linux_proc
@pytest.mark.parametrize("delay", [0.0, 0.005, 0.02, 0.05, 0.1, 0.2, 0.3])
@pytest.mark.parametrize("sig, code, what", [(signal.SIGINT, 130, "interrupted by SIGINT"),
                                             (signal.SIGTERM, 143, "terminated by SIGTERM")])
def test_a_signal_while_starting_is_its_exit_code_and_one_line(paper, tmp_path, sig, code, what, delay):
    """Importing, loading, checking the output, setting up, running: always the code and one line."""
    out = tmp_path / "x.mcap"
    proc, _ = _start_and_wait_for_main([str(paper), "-q", "--engine", "direct", "-o", str(out),
                                        "--set", "simulation.t_end=60"])
    try:
        time.sleep(delay)
        assert proc.poll() is None
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]   # the scenario's own
    assert proc.returncode == code, err
    assert "Traceback" not in err and len(lines) == 1 and lines[0].startswith(f"swarm-run: {what}"), err
    files = sorted(p.name for p in tmp_path.iterdir())
    if "while starting" in lines[0]:
        assert lines[0] == f"swarm-run: {what} while starting; nothing was run or written" and files == []
    else:                                       # the run had begun: its log, finalized, no .part
        assert files == ["x.interrupted.mcap"] and "partial log kept" in lines[0]


@linux_proc
def test_the_window_before_main_is_the_interpreters_start(paper, tmp_path):
    """What no handler of ours can cover: from exec to main's first line (the interpreter,
    site and its .pth files, this package's __init__s, swarm_run.py itself). Measured, bounded."""
    times = []
    for _ in range(5):
        proc, t = _start_and_wait_for_main([str(paper), "--check"])
        proc.communicate(timeout=60)
        times.append(t)
    print(f"exec -> main's SIGTERM handler: min {min(times) * 1e3:.0f} ms, max {max(times) * 1e3:.0f} ms")
    assert min(times) < 1.0
