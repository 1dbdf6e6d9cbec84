"""Where a sweep's files go: atomic local writes checked by size and sha256, fsspec URLs
(in-memory and local file systems), and a table that lists only logs that are there."""
import io

import fsspec
import pandas as pd
import pytest
from mcap.reader import make_reader

from swarm_fmu_runner.sweep.output import FsspecOutput, LocalOutput, LogMismatch, output_for
from swarm_fmu_runner.sweep.plan import RunPlan
from swarm_fmu_runner.sweep.summary import Summary

SWEEP = "runs: 3\nseed: 5\ndisperse:\n  - attitude: uniform\n"


def test_a_local_output_is_absolute_and_writes_only_what_checks_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = output_for("out/sw")
    assert isinstance(out, LocalOutput) and out.root == tmp_path / "out" / "sw"
    out.receive("run-0000.mcap", [b"abc", b"def"], size=6)
    assert (out.root / "run-0000.mcap").read_bytes() == b"abcdef" and out.size("run-0000.mcap") == 6
    with pytest.raises(LogMismatch):
        out.receive("run-0001.mcap", [b"abc"], size=3, sha256="0" * 64)
    with pytest.raises(LogMismatch):
        out.receive("run-0002.mcap", [b"ab"], size=3)
    assert sorted(p.name for p in out.root.iterdir()) == ["run-0000.mcap"]   # no part file, no half log


def test_an_fsspec_output(tmp_path):
    mem = output_for("memory://swarm-test-out/a")
    assert isinstance(mem, FsspecOutput) and mem.where("x.csv") == "memory://swarm-test-out/a/x.csv"
    mem.write_bytes("x.csv", b"1,2\n")
    assert mem.size("x.csv") == 4 and mem.size("nope") is None and mem.names("*.csv") == ["x.csv"]
    with pytest.raises(LogMismatch):
        mem.receive("y.mcap", [b"12"], size=3)
    assert mem.names("*") == ["x.csv"]
    loc = output_for(f"file://{tmp_path}/b")
    assert loc.url == f"file://{tmp_path}/b"
    src = tmp_path / "src.bin"
    src.write_bytes(b"z" * 10)
    loc.put_file(src, "run-0000.mcap")
    assert (tmp_path / "b" / "run-0000.mcap").read_bytes() == b"z" * 10
    assert loc.names(".*") == []


def test_the_table_lists_only_logs_that_are_there(tmp_path):
    plans = [RunPlan(index=k, seed=k) for k in range(3)]
    s = Summary(tmp_path, plans, {k: [] for k in range(3)}, (1.0,))
    (tmp_path / "run-0000.mcap").write_bytes(b"x" * 5)
    (tmp_path / "run-0002.mcap").write_bytes(b"x" * 4)
    s.add({"index": 0, "status": "ok", "error": "", "mcap": str(tmp_path / "run-0000.mcap")}, size=5)
    s.add({"index": 1, "status": "ok", "error": "", "mcap": str(tmp_path / "run-0001.mcap")})
    s.add({"index": 2, "status": "failed", "error": "x", "mcap": str(tmp_path / "run-0002.mcap")}, size=5)
    assert s.verify() == [1, 2]
    s.write(final=True)
    df = pd.read_csv(tmp_path / "summary.csv", keep_default_na=False)
    assert list(df["status"]) == ["ok", "lost", "lost"] and list(df["mcap"]) == ["run-0000.mcap", "", ""]
    assert "is not there" in df["error"][1] and "4 bytes, 5 were written" in df["error"][2]


def _valid(data: bytes) -> int:
    return sum(1 for _ in make_reader(io.BytesIO(data), validate_crcs=True).iter_messages())


def _memory_sweep(url):
    fs, root = fsspec.core.url_to_fs(url)
    with fs.open(f"{root}/summary.csv", "rb") as fh:
        df = pd.read_csv(fh, keep_default_na=False)
    assert (df["status"] == "ok").all() and sorted(df["index"]) == [0, 1, 2]
    for name in df["mcap"]:
        assert _valid(fs.cat_file(f"{root}/{name}")) > 0
    assert fs.exists(f"{root}/settling-times.png") and not fs.glob(f"{root}/.*")
    return df.drop(columns=["wall_s", "worker"])


@pytest.mark.slow
def test_memory_urls_in_process_and_on_dask_threads(sweep_file, fmu_dir, swarm_run):
    from dask.distributed import LocalCluster
    path = sweep_file(SWEEP, t_end=0.3)
    assert swarm_run(path, "--workers", 0, "-o", "memory://swarm-test/serial", "--fmu-dir", fmu_dir, "-q") == 0
    # threads in this process share its memory file system: the workers write there directly
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster:   # 8787 may be taken
        assert swarm_run(path, "--scheduler", cluster.scheduler_address, "-o", "memory://swarm-test/dask",
                         "--fmu-dir", fmu_dir, "-q") == 0
    pd.testing.assert_frame_equal(_memory_sweep("memory://swarm-test/serial"),
                                  _memory_sweep("memory://swarm-test/dask"), check_exact=True)


@pytest.mark.slow
def test_a_file_url_on_a_local_cluster(sweep_file, fmu_dir, tmp_path, swarm_run):
    path = sweep_file(SWEEP, t_end=0.3)
    assert swarm_run(path, "--workers", 2, "-o", f"file://{tmp_path}/store", "--fmu-dir", fmu_dir, "-q") == 0
    df = pd.read_csv(tmp_path / "store" / "summary.csv", keep_default_na=False)
    assert (df["status"] == "ok").all() and len(df) == 3
    for name in df["mcap"]:
        assert _valid((tmp_path / "store" / name).read_bytes()) > 0
    assert not list((tmp_path / "store").glob(".*"))


def test_the_shipped_scenario_text_loads_as_the_file_does(sweep_file, tmp_path):
    """What a worker loads (loader.merged_text: extends merged, no --set) plus the run's
    overrides is the scenario the file gives with them."""
    from swarm_fmu.scenario.loader import load_scenario, merged_text
    from swarm_fmu_runner.sweep import plan_sweep
    from swarm_fmu_runner.sweep.worker import _load
    from swarm_fmu_runner.sweep.ship import install_scenario, pack_scenario
    path = sweep_file(SWEEP + "grid: {controller.a: [0.6, 1.2]}\n", t_end=0.3)
    sc = load_scenario(path, ["simulation.log_every=5", "sweep.runs=2"])
    assert "extends" not in merged_text(path)
    planner, plans = plan_sweep(sc)
    shipped = pack_scenario(sc)
    install_scenario(shipped)
    for p in plans:
        overrides = planner.overrides(p)
        here = load_scenario(path, overrides)
        there = _load({"scenario": shipped["hash"], "overrides": overrides})
        assert there.effective_text == here.effective_text
        assert (there.source_path, there.source_text, there.overrides) == (here.source_path, here.source_text,
                                                                         here.overrides)
    from swarm_fmu.scenario.errors import ScenarioError
    with pytest.raises(ScenarioError) as exc:          # a problem is located as the client would
        _load({"scenario": shipped["hash"], "overrides": ["controller.alpha=2", "simulation.h=-1"]})
    files = {p.file for p in exc.value.problems}
    assert "controller.alpha" in str(exc.value) and not any("merged.yaml" in f for f in files)
