"""A sweep on a real Dask cluster: `dask scheduler` and `dask worker` started as their own
processes on 127.0.0.1, the worker in its own mount namespace with a private tmpfs over the
temporary folder (where the client's work folder, output and FMUs live) and over the build cache, so that it
shares no file with the client (where root allows it; otherwise a separate root folder, cwd
and temporary folder). The client is `swarm-run ... --scheduler ADDRESS` in a subprocess.

Every process is started in its own session and killed (the whole group) at the end; every
wait is bounded."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from swarm_fmu.mcaplog.reader import read_metadata

ROOT = Path(__file__).resolve().parents[3]
MC = ROOT / "scenarios" / "montecarlo.yaml"
DASK = Path(sys.executable).with_name("dask")
TMP = tempfile.gettempdir()          #: the tests' folders live here; the worker gets its own
ENV = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "5s", "PYTHONUNBUFFERED": "1"}
pytestmark = pytest.mark.slow


def _can_isolate() -> bool:
    if os.geteuid() != 0 or not shutil.which("unshare"):
        return False
    try:
        return subprocess.run(["unshare", "-m", "sh", "-c", f"mount -t tmpfs swarm-probe {TMP}"],
                              capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


ISOLATED = _can_isolate()


def _kill(p: subprocess.Popen):
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        p.wait(timeout=10)


class Lines:
    """A process's stderr, read in a thread, so that a test can wait for a line."""

    def __init__(self, stream):
        self.lines, self._stream = [], stream
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self):
        for line in self._stream:
            self.lines.append(line)

    def wait_for(self, text, timeout=60):
        t0 = time.time()
        while not any(text in ln for ln in self.lines):
            if time.time() - t0 > timeout:
                raise TimeoutError(f"{text!r} not seen; got:\n{''.join(self.lines)[-3000:]}")
            time.sleep(0.05)

    def text(self):
        self._t.join(timeout=10)
        return "".join(self.lines)


def _session_base(folder: Path) -> Path:
    """pytest's base folder of this session (.../pytest-of-USER/pytest-N), above ``folder``."""
    folder = Path(folder).resolve()
    for p in (folder, *folder.parents):
        if p.name.startswith("pytest-") and p.parent.name.startswith("pytest-of-"):
            return p
    return folder.parent


class Cluster:
    """One scheduler; workers started on demand, isolated from the client's files."""

    def __init__(self, base: Path):
        self.base = base
        self.procs = []
        sched_dir = base / "scheduler"
        sched_dir.mkdir()
        info = sched_dir / "scheduler.json"
        p = self._start([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                         "--scheduler-file", str(info)], cwd=sched_dir)
        t0 = time.time()
        while not (info.exists() and info.stat().st_size):
            if p.poll() is not None or time.time() - t0 > 60:
                raise RuntimeError("dask scheduler did not start")
            time.sleep(0.1)
        time.sleep(0.1)
        self.address = json.loads(info.read_text())["address"]
        self.worker = None

    def _start(self, cmd, cwd, env=ENV):
        p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
        self.procs.append(p)
        return p

    def start_worker(self, name="w1"):
        dask_worker = [str(DASK), "worker", self.address, "--nworkers", "1", "--nthreads", "1",
                       "--no-dashboard", "--host", "127.0.0.1", "--name", name]
        if ISOLATED:
            # hide the session's test folders (the client's work folder, outputs and FMUs all live
            # under pytest's base folder) and the client's build cache; not the whole temporary
            # folder, which may hold the checkout and its venv (a clone in the temporary folder, as CI may make)
            hidden = [_session_base(self.base)]
            for cache in (Path.home() / ".cache" / "swarm-fmu", Path(os.environ.get("SWARM_FMU_CACHE") or "/nonexistent")):
                if cache.is_dir() and not any(str(cache).startswith(str(h)) for h in hidden):
                    hidden.append(cache)
            mounts = " && ".join(f"mount -t tmpfs swarm-worker-hide{i} {h}" for i, h in enumerate(hidden))
            own = f"{hidden[0]}/{name}"
            script = f"{mounts} && mkdir -p {own} && cd {own}" + ' && exec "$0" "$@"'
            cmd = ["unshare", "-m", "sh", "-c", script, *dask_worker, "--local-directory", f"{own}/dask"]
            env = {**ENV, "TMPDIR": own, "SWARM_FMU_CACHE": f"{own}/cache"}
            cwd = "/"
        else:                         # a root folder, cwd and temporary folder of its own
            root = self.base / f"worker-{name}"
            (root / "tmp").mkdir(parents=True)
            cmd = [*dask_worker, "--local-directory", str(root / "dask")]
            env = {**ENV, "TMPDIR": str(root / "tmp"), "SWARM_FMU_CACHE": str(root / "cache")}
            cwd = root
        self.worker = self._start(cmd, cwd=cwd, env=env)
        return self.worker

    def client(self):
        from distributed import Client
        return Client(self.address, timeout=30, set_as_default=False)

    def wait_workers(self, n, timeout=60):
        with self.client() as c:
            c.wait_for_workers(n, timeout=timeout)

    def close(self):
        for p in reversed(self.procs):
            _kill(p)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"))
    try:
        yield c
    finally:
        c.close()


@pytest.fixture
def work(tmp_path, fmu_dir):
    """The client's work folder: its FMU build (a copy of the session's), its cwd."""
    w = tmp_path / "client"
    shutil.copytree(fmu_dir, w / "fmus")
    return w


def swarm_run(work, *args, env=None, **kw):
    cmd = [sys.executable, "-m", "swarm_fmu_runner.cli.swarm_run", str(MC), "--fmu-dir", "fmus", *map(str, args)]
    return subprocess.Popen(cmd, cwd=work, env={**ENV, **(env or {})}, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def finish(p, timeout=120, err: "Lines | None" = None):
    """(exit code, stdout, stderr) of ``p``; stderr from ``err`` if a Lines reads it already."""
    try:
        if err is None:
            out, text = p.communicate(timeout=timeout)
        else:
            out = Lines(p.stdout)
            p.wait(timeout=timeout)
            out, text = out.text(), err.text()
    finally:
        _kill(p)
    return p.returncode, out, text


def strictly_valid(path: Path) -> int:
    """Messages in the MCAP, read with every CRC checked (summary, chunks, data section)."""
    with open(path, "rb") as fh:
        n = sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages())
    with open(path, "rb") as fh:
        list(StreamReader(fh, validate_crcs=True).records)
    return n


def check_sweep(out: Path, runs: int):
    df = pd.read_csv(out / "summary.csv", keep_default_na=False)
    assert sorted(df["index"]) == list(range(runs))              # every run exactly once
    assert (df["status"] == "ok").all(), df[["index", "status", "error"]]
    assert sorted(x.name for x in out.glob("run-*.mcap")) == sorted(df["mcap"])
    for _, r in df.iterrows():
        assert strictly_valid(out / r["mcap"]) > 0
        assert read_metadata(out / r["mcap"])["swarm_fmu"]["sweep_index"] == int(r["index"])
    assert not list(out.glob(".*"))                               # no part file left
    return df


def test_a_worker_that_shares_no_file_and_joins_late(cluster, work):
    # small chunks: the ~110 kB logs are pulled from the worker in pieces
    p = swarm_run(work, "--scheduler", cluster.address, "--set", "sweep.runs=6", "--set", "simulation.t_end=5",
                  env={"SWARM_FMU_LOG_INLINE_MAX": "20000", "SWARM_FMU_LOG_CHUNK": "32768"})
    err = Lines(p.stderr)
    try:
        err.wait_for("no worker connected")                      # the client is waiting: a late worker
        cluster.start_worker()
        rc, out, text = finish(p, err=err)
    finally:
        _kill(p)
    assert rc == 0, text
    assert "Traceback" not in text and "joined" in text
    # a plain `dask worker`: its nanny set MALLOC_TRIM_THRESHOLD_, and the client said so once
    assert text.count("MALLOC_TRIM_THRESHOLD_ is set in 1 worker(s) (65536;") == 1, text
    df = check_sweep(work / "out" / "montecarlo", 6)
    assert "6 runs in" in out and "6 ok" in out
    with cluster.client() as c:                                   # the worker sees none of it
        seen = c.run(lambda paths: [os.path.exists(x) for x in paths], [str(work), str(work / "fmus")])
        assert all(v == [not ISOLATED] * 2 for v in seen.values()), seen
        left = c.run(lambda: [str(x) for x in Path.cwd().rglob("*.mcap")])
        assert all(v == [] for v in left.values()), left         # nothing written where it runs
        # with an empty build cache of its own, its runs loaded the client's compiled modules
        loaded = c.run(lambda: sorted(Path(p).name.split(".")[0] for p, m in
                                      __import__("swarm_fmu.extension", fromlist=["x"])._LOADED.items() if m))
        from swarm_fmu_fmus.compiled_pyx import ALL
        assert all(v == sorted(e.name for e in ALL if e.path()) for v in loaded.values()), loaded
    assert df["worker"].nunique() == 1


def test_a_worker_killed_mid_sweep(cluster, work):
    if cluster.worker is None:
        cluster.start_worker()
    cluster.wait_workers(1)
    out_dir = work / "out" / "montecarlo"

    def _executing(dask_worker):              # nested: shipped by value, not by module name
        import os
        keys = [ts.key for ts in dask_worker.state.executing]
        return (os.getpid(), keys) if keys else None
    p = swarm_run(work, "--scheduler", cluster.address, "--set", "sweep.runs=8", "--set", "simulation.t_end=5")
    err = Lines(p.stderr)
    try:
        t0 = time.time()
        while len(list(out_dir.glob("run-*.mcap"))) < 2:
            assert time.time() - t0 < 90 and p.poll() is None, err.text()
            time.sleep(0.05)
        with cluster.client() as c:
            while True:                                           # a run is being made right now
                (busy,) = c.run(_executing).values()
                if busy:
                    break
                assert time.time() - t0 < 90
                time.sleep(0.02)
        killed, (key,) = busy[0], busy[1]
        os.kill(killed, signal.SIGKILL)                           # the nanny starts a new worker
        cut = int(str(key).rsplit("-", 1)[1])                     # the run it was making
        rc, _, text = finish(p, err=err)
    finally:
        _kill(p)
    assert rc == 0, text
    assert "left" in text and "Traceback" not in text
    df = check_sweep(out_dir, 8)
    pids_seen = {int(w.rsplit(":", 1)[1]) for w in df["worker"]}
    assert len(pids_seen) == 2 and killed in pids_seen            # runs before and after the kill
    row = df[df["index"] == cut].iloc[0]
    assert int(row["worker"].rsplit(":", 1)[1]) != killed         # made again, whole, by the new one
    assert len(df) == 8 and df["index"].is_unique


def test_a_url_the_client_cannot_see_is_lost_not_ok(cluster, work, tmp_path):
    """file:// output that only the worker's private temporary folder holds: rows lost, exit 1."""
    if cluster.worker is None:
        cluster.start_worker()
    cluster.wait_workers(1)
    url = f"file://{tmp_path / 'store'}"
    p = swarm_run(work, "--scheduler", cluster.address, "-o", url, "--set", "sweep.runs=2",
                  "--set", "simulation.t_end=0.5", "-q")
    rc, _, err = finish(p)
    df = pd.read_csv(tmp_path / "store" / "summary.csv", keep_default_na=False)
    if ISOLATED:
        assert rc == 1, err
        assert set(df["status"]) == {"lost"} and (df["mcap"] == "").all()
        assert "does not arrive" in err or "did not arrive" in err
        assert not list((tmp_path / "store").glob("run-*"))
    else:                                                         # the same file system after all
        assert rc == 0 and set(df["status"]) == {"ok"}
    assert "Traceback" not in err


def test_an_unreachable_scheduler_is_a_message(work):
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]                                 # closed again: nothing listens
    p = swarm_run(work, "--scheduler", f"tcp://127.0.0.1:{port}", "--set", "sweep.runs=2",
                  env={"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"})
    rc, _, err = finish(p, timeout=60)
    assert rc == 1
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in err and "nothing was run" in err
    assert "Traceback" not in err
    assert not (work / "out").exists()


def test_a_scheduler_lost_mid_sweep_keeps_the_finished_runs(work, tmp_path):
    (tmp_path / "own").mkdir()
    own = Cluster(tmp_path / "own")
    try:
        own.start_worker()
        own.wait_workers(1)
        out_dir = work / "out" / "montecarlo"
        p = swarm_run(work, "--scheduler", own.address, "--set", "sweep.runs=20", "--set", "simulation.t_end=5")
        err = Lines(p.stderr)
        t0 = time.time()
        while len(list(out_dir.glob("run-*.mcap"))) < 2:
            assert time.time() - t0 < 90 and p.poll() is None, err.text()
            time.sleep(0.05)
        _kill(own.procs[0])                                       # the scheduler goes
        rc, _, text = finish(p, err=err)
    finally:
        own.close()
    assert rc == 1 and "Traceback" not in text and "ERROR" not in text, text
    assert f"lost the connection to the Dask scheduler at {own.address} after" in text
    df = pd.read_csv(out_dir / "summary.csv", keep_default_na=False)
    assert 2 <= len(df) < 20 and (df["status"] == "ok").all(), (df[["index", "status", "error"]], text)
    assert sorted(x.name for x in out_dir.glob("run-*.mcap")) == sorted(df["mcap"])
