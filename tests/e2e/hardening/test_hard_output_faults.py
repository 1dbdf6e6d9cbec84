"""Output faults of a real `swarm-run` process (issue 13, class 6).

Before the run: an output that is an input (the scenario file, an `extends` base), a folder,
a place that holds no files (/proc): exit 2, one line, nothing created, nothing replaced.
During the run, on real file systems in a private mount namespace (`unshare -m`, root): a
full disk (a 200 KiB and a 1 MiB tmpfs), the folder made immutable mid-run (`chattr +i`),
and a run killed with SIGKILL. Without mount rights these are skipped; the same faults are
injected in tests/lib/mcaplog/test_mcap_write_errors.py.
"""
import json
import os
import shutil
import tempfile
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
SWARM_RUN = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run"]
FAST = ["-q", "--engine", "direct"]


def said(err):
    """stderr without the scenario's own warnings."""
    return [ln for ln in err.splitlines() if not ln.startswith("warning:")]


def listing(folder):
    return sorted((p.name, p.stat().st_size) for p in Path(folder).iterdir())


@pytest.fixture
def scenarios(tmp_path, paper):
    """paper.yaml and a file that extends it, copied into a folder of their own."""
    d = tmp_path / "sc"
    d.mkdir()
    shutil.copy(paper, d / "paper.yaml")
    (d / "child.yaml").write_text("extends: paper.yaml\nname: child\nsimulation: {t_end: 0.2}\n")
    return d


@pytest.mark.parametrize("target, why", [
    ("child.yaml", "is the scenario file, which a run would replace"),
    ("paper.yaml", "is a file the scenario extends, which a run would replace"),
    ("paper.failed.mcap", None),             # fine: not an input (checked below it runs)
    ("folder", "it is a folder, not a file"),
    ("/proc/x.mcap", "cannot create a file in /proc"),
    ("/proc/sys/none/x.mcap", "cannot create a file in /proc/sys"),
    ("child.yaml/x.mcap", "a part of it is a file, not a folder"),
])
def test_output_checked_before_the_run(scenarios, target, why):
    (scenarios / "folder").mkdir(exist_ok=True)
    out = target if target.startswith("/") else str(scenarios / target)
    before = listing(scenarios)
    texts = {p.name: p.read_bytes() for p in scenarios.iterdir() if p.is_file()}
    p = subprocess.run(SWARM_RUN + [str(scenarios / "child.yaml"), "-o", out, *FAST],
                       capture_output=True, text=True, timeout=120)
    if why is None:
        assert p.returncode == 0, p.stderr
        return
    assert p.returncode == 2, p.stderr
    [line] = said(p.stderr)
    assert line.startswith(f"swarm-run: cannot write the log to {out}: ") and why in line, line
    assert line.endswith("nothing was run or written.") and "Traceback" not in p.stderr
    assert listing(scenarios) == before                       # nothing created (no probe, no .part)
    assert {n: (scenarios / n).read_bytes() for n in texts} == texts


def test_a_failed_name_that_is_an_input_is_refused_too(scenarios):
    (scenarios / "x.failed.mcap").write_bytes((scenarios / "paper.yaml").read_bytes())
    (scenarios / "child.yaml").write_text("extends: x.failed.mcap\nname: child\nsimulation: {t_end: 0.2}\n")
    p = subprocess.run(SWARM_RUN + [str(scenarios / "child.yaml"), "-o", str(scenarios / "x.mcap"), *FAST],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "a failed or interrupted run writes x.failed.mcap" in p.stderr


def test_remake_into_its_own_log_is_refused(scenarios, tmp_path):
    log = tmp_path / "r.mcap"
    assert subprocess.run(SWARM_RUN + [str(scenarios / "child.yaml"), "-o", str(log), *FAST],
                          capture_output=True, timeout=120).returncode == 0
    data = log.read_bytes()
    p = subprocess.run(SWARM_RUN + ["--from", str(log), "-o", str(log), "-q"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "is the log being re-made" in p.stderr and log.read_bytes() == data


# ---- real file systems, in a private mount namespace ----------------------------------------

def _can_mount():
    if shutil.which("unshare") is None:
        return False
    probe = tempfile.mkdtemp(prefix="swarm_fmu_mount_probe_")
    try:                               # a private mount namespace: nothing outside sees the tmpfs
        p = subprocess.run(["unshare", "-m", "mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", probe],
                           capture_output=True, timeout=30)
    finally:
        os.rmdir(probe)
    return p.returncode == 0


needs_mount = pytest.mark.skipif(not _can_mount(), reason="needs root: unshare -m and mount -t tmpfs")

#: runs inside `unshare -m`: mounts a tmpfs on M, does the case, reports JSON on stdout
DRIVER = textwrap.dedent(r"""
    import json, os, signal, subprocess, sys, time
    from pathlib import Path
    case, m, size, scenario = sys.argv[1], Path(sys.argv[2]), sys.argv[3], sys.argv[4]
    run = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", scenario, "-q", "--engine", "direct"]
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(m)], check=True)
    report = {}

    def look(name):
        from swarm_fmu import read_mcap
        from swarm_fmu.mcaplog.reader import read_metadata
        f = m / name
        return {"status": read_metadata(f)["swarm_fmu_status"],
                "steps": len(read_mcap(f)["/sat/sat1/state"])}

    def wait_part(proc, timeout=60):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            parts = [p for p in m.iterdir() if p.name.endswith(".part") and p.stat().st_size > 100_000]
            if parts or proc.poll() is not None:
                return
            time.sleep(0.05)

    try:
        if case == "full":
            p = subprocess.run(run + ["-o", str(m / "r.mcap"), "--set", "simulation.t_end=2000"],
                               capture_output=True, text=True, timeout=300)
            report.update(code=p.returncode, err=p.stderr, files=sorted(os.listdir(m)))
            if (m / "r.failed.mcap").exists():
                report["failed"] = look("r.failed.mcap")
        elif case == "immutable":
            proc = subprocess.Popen(run + ["-o", str(m / "r.mcap"), "--set", "simulation.t_end=400"],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            wait_part(proc)
            subprocess.run(["chattr", "+i", str(m)], check=True)
            try:
                _, err = proc.communicate(timeout=300)
            finally:
                subprocess.run(["chattr", "-i", str(m)], check=True)
            report.update(code=proc.returncode, err=err, files=sorted(os.listdir(m)))
            p = subprocess.run(run + ["-o", str(m / "r.mcap"), "--set", "simulation.t_end=0.2"],
                               capture_output=True, text=True, timeout=300)
            report.update(next_code=p.returncode, next_err=p.stderr, next_files=sorted(os.listdir(m)))
            if (m / "r.recovered.mcap").exists():
                report["recovered"] = look("r.recovered.mcap")
        elif case in ("killed", "killed-all"):
            # "killed": the simulating process only (its log's process finishes the log);
            # "killed-all": its whole process group, the log's process too (a .part is left)
            proc = subprocess.Popen(run + ["-o", str(m / "r.mcap"), "--set", "simulation.t_end=400"],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
            wait_part(proc)
            if case == "killed":
                proc.kill()
            else:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
            t0 = time.monotonic()            # the log's process, if alive, ends within moments
            # (after killpg none is: SIGKILL reached the whole group at once, and its .part stays)
            while (case == "killed" and any(p.name.endswith(".part") for p in m.iterdir())
                   and time.monotonic() - t0 < 30):
                time.sleep(0.05)
            report.update(code=proc.returncode, files=sorted(os.listdir(m)))
            if (m / "r.failed.mcap").exists():
                report["failed"] = look("r.failed.mcap")
            p = subprocess.run(run + ["-o", str(m / "r.mcap"), "--set", "simulation.t_end=0.2"],
                               capture_output=True, text=True, timeout=300)
            report.update(next_code=p.returncode, next_err=p.stderr, next_files=sorted(os.listdir(m)))
    finally:
        subprocess.run(["umount", "-l", str(m)])
    print(json.dumps(report))
""")


def in_namespace(tmp_path, case, size, scenario):
    m = tmp_path / "mnt"
    m.mkdir()
    p = subprocess.run(["unshare", "-m", "--propagation", "private", sys.executable, "-c", DRIVER, case, str(m),
                        size, str(scenario)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


@needs_mount
def test_full_disk_200k_ends_cleanly_with_a_valid_failed_log(tmp_path, paper):
    r = in_namespace(tmp_path, "full", "200k", paper)
    assert r["code"] == 1, r["err"]
    [line] = said(r["err"])
    assert "Traceback" not in r["err"]
    assert line.startswith(f"swarm-run: cannot write the log {tmp_path / 'mnt' / 'r.mcap'}: writing .r.mcap.")
    assert "No space left on device (ENOSPC)" in line and " at t = " in line
    assert r["files"] == ["r.failed.mcap"]                       # no .part, no r.mcap
    assert r["failed"]["status"]["status"] == "failed"           # finalized: summary, indexes, CRCs


@needs_mount
def test_full_disk_1m_keeps_every_complete_chunk(tmp_path, paper):
    r = in_namespace(tmp_path, "full", "1m", paper)
    assert r["code"] == 1, r["err"]
    [line] = said(r["err"])
    assert "No space left on device" in line and "partial log kept, up to t = " in line
    assert r["files"] == ["r.failed.mcap"]
    st = r["failed"]["status"]
    assert st["status"] == "failed" and st["steps"] == r["failed"]["steps"] > 100
    assert f"up to t = {st['t_last_ns'] / 1e9:g} s ({st['steps']} logged steps)" in line


@needs_mount
def test_folder_made_immutable_mid_run(tmp_path, paper):
    r = in_namespace(tmp_path, "immutable", "64m", paper)
    assert r["code"] == 1, r["err"]
    [line] = said(r["err"])
    assert "renaming .r.mcap." in line and "Operation not permitted (EPERM)" in line and "t = 400 s" in line
    [part] = r["files"]                                           # nothing can be renamed or removed there
    assert part.startswith(".r.mcap.") and part.endswith(".part") and f"stays in {tmp_path / 'mnt' / part}" in line
    assert r["next_code"] == 0, r["next_err"]                     # the next run recovers it
    assert said(r["next_err"]) == [f"swarm-run: recovered the complete log of an earlier run into r.mcap that"
                                   f" could not rename it: {tmp_path / 'mnt' / 'r.recovered.mcap'}"]
    assert r["next_files"] == ["r.mcap", "r.recovered.mcap"]
    assert r["recovered"]["status"]["status"] == "ok" and r["recovered"]["steps"] == 4001


@needs_mount
def test_sigkill_of_the_run_leaves_a_valid_failed_log(tmp_path, paper):
    """The simulating process killed: its log's own process (mcaplog.background) sees the pipe
    end and finishes the log as failed, with every step it was sent."""
    r = in_namespace(tmp_path, "killed", "64m", paper)
    assert r["code"] == -9
    assert r["files"] == ["r.failed.mcap"]
    st = r["failed"]["status"]
    assert st["status"] == "failed" and "ended without closing the log" in st["message"]
    assert r["failed"]["steps"] == st["steps"] > 100
    assert r["next_code"] == 0, r["next_err"]
    assert said(r["next_err"]) == []
    assert r["next_files"] == ["r.failed.mcap", "r.mcap"]


@needs_mount
def test_sigkill_of_the_group_leaves_a_part_that_the_next_run_removes(tmp_path, paper):
    r = in_namespace(tmp_path, "killed-all", "64m", paper)
    assert r["code"] == -9
    [part] = r["files"]
    assert part.startswith(".r.mcap.") and part.endswith(".part")
    assert r["next_code"] == 0, r["next_err"]
    [line] = said(r["next_err"])
    assert line.startswith(f"swarm-run: removed {tmp_path / 'mnt' / part} (") and "that was killed" in line
    assert r["next_files"] == ["r.mcap"]


@pytest.mark.parametrize("target, why", [("montecarlo.yaml", "it is the scenario file, not a folder"),
                                         ("paper.yaml", "it is a file the scenario extends, not a folder"),
                                         ("/proc/sweep", "cannot create a file in /proc")])
def test_sweep_folder_checked_before_the_sweep(tmp_path, target, why):
    d = tmp_path / "sc"
    d.mkdir()
    for f in ("montecarlo.yaml", "paper.yaml"):
        shutil.copy(ROOT / "scenarios" / f, d / f)
    out = target if target.startswith("/") else str(d / target)
    before = listing(d)
    p = subprocess.run(SWARM_RUN + [str(d / "montecarlo.yaml"), "-o", out, "-q", "--workers", "0"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    [line] = said(p.stderr)
    assert line == f"swarm-run: cannot write the sweep to {out}: {why}" + (
        ": No such file or directory" if target.startswith("/proc") else "") + "; nothing was run or written."
    assert listing(d) == before
