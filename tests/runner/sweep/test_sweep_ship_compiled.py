"""The client's compiled modules (the log's encoder, the network's rows) shipped to a sweep's
workers (runner/sweep/ship.py): used where they fit the worker (the same interpreter ABI and
.pyx), else not; a worker with no build cache of its own: tests/runner/sweep/test_sweep_cluster.py."""
from swarm_fmu_fmus import compiled_core, compiled_pyx
from swarm_fmu_runner.sweep import ship


def test_the_compiled_modules_go_to_a_worker_they_fit(tmp_path, monkeypatch, stepc, rowsc):
    monkeypatch.setattr(ship, "worker_cache_root", lambda: tmp_path / "worker")
    items = ship.pack_compiled()
    by_name = {i["name"]: i for i in items}
    assert sorted(by_name) == ["rowsc", "stepc"]
    built = {ext.name: ext.path().read_bytes() for ext in compiled_pyx.ALL}
    assert all(len(by_name[n]["data"]) < by_name[n]["size"] == len(built[n]) for n in built)   # compressed
    try:
        assert ship.install_compiled(items) == ["stepc", "rowsc"]
        for ext in compiled_pyx.ALL:
            assert ext.path() == ext.shipped and ext.shipped.read_bytes() == built[ext.name]
            assert tmp_path / "worker" in ext.shipped.parents
        assert ship.install_compiled(items) == ["stepc", "rowsc"]          # again: nothing rewritten
        monkeypatch.setenv(compiled_core.PURE_ENV, "1")
        assert all(ext.path() is None for ext in compiled_pyx.ALL)        # Python asked for: Python
        monkeypatch.delenv(compiled_core.PURE_ENV)
        ship.forget()
        assert all(ext.shipped is None for ext in compiled_pyx.ALL) and not (tmp_path / "worker" / "compiled").exists()
        assert compiled_pyx.LOG.path() is not None and str(compiled_pyx.LOG.path()) == stepc   # the cache's again
    finally:
        for ext in compiled_pyx.ALL:
            ext.shipped = None


def test_a_build_for_another_interpreter_or_source_is_not_used(tmp_path, monkeypatch, stepc, rowsc):
    monkeypatch.setattr(ship, "worker_cache_root", lambda: tmp_path / "worker")
    items = ship.pack_compiled()
    suffix, version, source = items[0]["fits"].split()
    try:
        for fits in (f"{suffix.replace('311', '312')} {version} {source}", f"{suffix} 3.12 {source}",
                     f"{suffix} {version} 0123456789abcdef", None):
            assert ship.install_compiled([dict(i, fits=fits) for i in items]) == []
            assert all(ext.shipped is None for ext in compiled_pyx.ALL)
        assert not (tmp_path / "worker").exists()                         # nothing written either
    finally:
        for ext in compiled_pyx.ALL:
            ext.shipped = None
