"""A small sweep on 2 local Dask workers gives the same summary.csv and logs as the same runs made
serially, with the scenario and the FMUs shipped to the workers and every log sent back."""
import os
import subprocess
import sys

import pandas as pd
import pytest

from swarm_fmu import read_mcap
from swarm_fmu.mcaplog.reader import read_metadata

SWEEP = """\
runs: 2
seed: 11
grid: {controller.a: [0.6, 1.2]}
disperse:
  - inertia: {dJ_scale: [0.7, 1.3]}
  - disturbance: {scale: [0.5, 1.5], per: component}
  - attitude: uniform
"""


@pytest.mark.slow
def test_two_dask_workers_match_serial(sweep_file, fmu_dir, tmp_path, swarm_run, table, monkeypatch):
    # every log comes back from the workers in 4 kB chunks (sweep.ship), not inline
    monkeypatch.setenv("SWARM_FMU_LOG_INLINE_MAX", "1000")
    monkeypatch.setenv("SWARM_FMU_LOG_CHUNK", "4096")
    from swarm_fmu_runner.sweep import dask as sweep_dask
    pulled, receive = [], sweep_dask._receive
    monkeypatch.setattr(sweep_dask, "_receive", lambda c, o, info, chunk: (pulled.append(
        ("held" in info, -(-info["size"] // chunk))), receive(c, o, info, chunk))[1])
    path = sweep_file(SWEEP, t_end=0.5)
    serial, dask = tmp_path / "serial", tmp_path / "dask"
    assert swarm_run(path, "--workers", 0, "-o", serial, "--fmu-dir", fmu_dir, "-q") == 0
    assert swarm_run(path, "--workers", 2, "-o", dask, "--fmu-dir", fmu_dir, "-q") == 0
    assert len(pulled) == 4 and all(held and chunks > 1 for held, chunks in pulled)
    a, b = table(serial / "summary.csv"), table(dask / "summary.csv")
    assert len(a) == 4 and list(a["index"]) == [0, 1, 2, 3] and (a["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert list(a["controller.a"]) == [0.6, 0.6, 1.2, 1.2]                    # grid-major order
    workers = set(pd.read_csv(dask / "summary.csv")["worker"])
    assert len(workers) == 2                                                    # both workers ran
    # one MCAP per run, with the run's identity in its metadata; same trajectories
    for k in range(4):
        name = f"run-{k:04d}.mcap"
        meta = read_metadata(dask / name)["swarm_fmu"]
        assert meta["sweep_index"] == k and meta["sweep_seed"] == a["seed"][k]
        fa, fb = read_mcap(serial / name), read_mcap(dask / name)
        pd.testing.assert_frame_equal(fa["/sat/sat3/state"], fb["/sat/sat3/state"], check_exact=True)
    try:
        import pyarrow  # noqa: F401
    except ImportError:                                      # summary.parquet is optional
        assert not (dask / "summary.parquet").exists()
    else:
        pq = pd.read_parquet(dask / "summary.parquet").drop(columns=["wall_s", "worker"])
        assert list(pq.columns) == list(b.columns) and pq["seed"].tolist() == b["seed"].tolist()
    assert (dask / "settling-times.png").stat().st_size > 1000


@pytest.mark.slow
def test_an_existing_scheduler(sweep_file, fmu_dir, tmp_path, swarm_run, table):
    from dask.distributed import LocalCluster
    path = sweep_file("runs: 3\nseed: 2\ndisperse:\n  - attitude: uniform\n", t_end=0.3)
    assert swarm_run(path, "--workers", 0, "-o", tmp_path / "serial", "--fmu-dir", fmu_dir, "-q") == 0
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        assert swarm_run(path, "--scheduler", cluster.scheduler_address, "-o", tmp_path / "remote",
                         "--fmu-dir", fmu_dir, "-q") == 0
        assert len(cluster.scheduler.workers) == 1                   # the cluster is left running
    pd.testing.assert_frame_equal(table(tmp_path / "serial" / "summary.csv"),
                                  table(tmp_path / "remote" / "summary.csv"), check_exact=True)


def test_local_workers_run_without_the_profiler(tmp_path):
    """The LocalCluster's worker processes get LOCAL_WORKER_CONFIG (no stack sampling every
    10 ms, a 5 s system monitor) and no MALLOC_TRIM_THRESHOLD_ from their nannies (it turns
    glibc's dynamic mmap threshold off: ~8 times the page faults of a run): asked of the
    workers themselves, and of this process, which a nanny's environment would poison too."""
    script = tmp_path / "ask.py"
    script.write_text(
        "import dask, os\n"
        "from swarm_fmu_runner.sweep.dask import start, stop\n"
        "if __name__ == '__main__':\n"
        "    client, cluster, _ = start(None, 1)\n"
        "    try:\n"
        "        print(list(client.run(lambda: (dask.config.get('distributed.worker.profile.enabled'),\n"
        "              dask.config.get('distributed.admin.system-monitor.interval'),\n"
        "              os.environ.get('MALLOC_TRIM_THRESHOLD_'))).values()), os.environ.get('MALLOC_TRIM_THRESHOLD_'))\n"
        "    finally:\n"
        "        stop(client, cluster)\n")
    assert _run_without_trim(script, 120).strip() == "[(False, '5s', None)] None"


def _run_without_trim(script, timeout) -> str:
    """``script``'s stdout, run in a fresh interpreter whose environment has no
    MALLOC_TRIM_THRESHOLD_ (so that what the workers have comes from the cluster alone)."""
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_workers_of_a_cluster_the_user_started_are_told_about_malloc_trim(tmp_path):
    """On a cluster the user started (Session.cluster None), one line above the bar when its
    workers run with MALLOC_TRIM_THRESHOLD_ (a nanny's default), none when they do not; asked of
    the workers themselves, once per sweep."""
    script = tmp_path / "ask.py"
    script.write_text(
        "from dask.distributed import Client, LocalCluster\n"
        "from swarm_fmu_runner.sweep.dask import Session, _Watch, start, stop\n"
        "class Bar:\n"
        "    def write(self, m, info=False): print('LINE', info, m)\n"
        "    def set_workers(self, n): pass\n"
        "def watch(client):\n"
        "    w = _Watch(Session(client, None, 0.0, 'tcp://x'), Bar())\n"
        "    w.poll(force=True); w.poll(force=True)\n"
        "if __name__ == '__main__':\n"
        "    client, cluster, _ = start(None, 1)             # ours: no MALLOC_TRIM_THRESHOLD_\n"
        "    try:\n"
        "        watch(client)\n"
        "    finally:\n"
        "        stop(client, cluster)\n"
        "    print('--')\n"
        "    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, \\\n"
        "            Client(cluster) as client:                # dask's defaults: the nanny sets it\n"
        "        watch(client)\n")
    before, after = _run_without_trim(script, 180).split("--\n")
    assert "LINE" not in before
    lines = [x for x in after.splitlines() if x.startswith("LINE")]
    assert len(lines) == 1, after
    assert lines[0].startswith("LINE True dask: MALLOC_TRIM_THRESHOLD_ is set in 2 worker(s) (65536;")
    assert "PRE_SPAWN_ENVIRON" in lines[0]

def test_a_dashboard_port_held_elsewhere_prints_nothing(tmp_path):
    """Port 8787 taken (a notebook's own Dask cluster, say): the LocalCluster's scheduler serves
    its HTTP routes on a free port and says nothing; dask warned "Port 8787 is already in use"
    into the progress bar before."""
    import socket
    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:
        pass                    # held already by something else: the same condition
    script = tmp_path / "start.py"
    script.write_text(
        "import warnings\n"
        "warnings.simplefilter('always')\n"
        "from swarm_fmu_runner.sweep.dask import start, stop\n"
        "if __name__ == '__main__':\n"
        "    client, cluster, _ = start(None, 1)\n"
        "    try:\n"
        "        print(cluster.scheduler.http_server.port, client.submit(sum, [1, 2]).result())\n"
        "    finally:\n"
        "        stop(client, cluster)\n")
    try:
        out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    finally:
        holder.close()
    assert out.returncode == 0, out.stderr
    port, total = out.stdout.split()
    assert total == "3" and port != "8787"
    assert "already in use" not in out.stderr, out.stderr
