"""The build cache keeps only the KEEP most recently used builds of each kind (cache_prune):
least recently used first out, never the current one, nothing that is not a build of ours."""
import os
import time

from swarm_fmu_fmus import build, cache_prune, compiled_core


def make_builds(parent, marker, n, t0=1_000_000):
    out = []
    for i in range(n):
        d = parent / f"{i:016x}"
        d.mkdir(parents=True)
        (d / marker).write_text("x\n")
        (d / "a.fmu").write_bytes(b"zip")
        os.utime(d / marker, (t0 + i, t0 + i))     # build i used at t0 + i
        out.append(d)
    return out


def test_the_least_recently_used_beyond_keep_are_removed_and_nothing_else(tmp_path):
    builds = make_builds(tmp_path, "BUILD-HASH", 8)
    (tmp_path / "notes").mkdir()                                   # no marker: not ours
    (tmp_path / "notes" / "keep.txt").write_text("mine")
    (tmp_path / ".swarm_fmu_build_x").mkdir()                      # a build being written
    (tmp_path / "loose.fmu").write_bytes(b"zip")
    removed = cache_prune.prune(tmp_path, "BUILD-HASH", keep=5)
    assert sorted(removed) == builds[:3]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [".swarm_fmu_build_x", "loose.fmu", "notes"] + [b.name for b in builds[3:]])
    assert (tmp_path / "notes" / "keep.txt").read_text() == "mine"


def test_using_a_build_keeps_it_and_the_current_one_is_never_removed(tmp_path):
    builds = make_builds(tmp_path, "COMPILED-OK", 7)
    cache_prune.touch(builds[0], "COMPILED-OK")                    # the oldest, used now
    assert cache_prune.prune(tmp_path, "COMPILED-OK", keep=5, current=builds[1]) == [builds[2]]
    assert builds[0].is_dir() and builds[1].is_dir() and not builds[2].exists()
    cache_prune.touch(tmp_path / "missing", "COMPILED-OK")         # nothing to touch: no error
    assert cache_prune.prune(tmp_path / "missing", "COMPILED-OK") == []


def test_a_cache_hit_marks_the_build_used(tmp_path, monkeypatch):
    """ensure_built on a current build in the cache and the compiled core's cache hit touch their
    markers (so a build in use is the last to go)."""
    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path))
    here = build.default_dir()
    here.mkdir(parents=True)
    (here / build.HASH_FILE).write_text("x\n")
    os.utime(here / build.HASH_FILE, (1_000_000, 1_000_000))
    monkeypatch.setattr(build, "is_current", lambda outdir=None: True)
    build.ensure_built()
    assert time.time() - (here / build.HASH_FILE).stat().st_mtime < 60
    key = compiled_core.key()
    if key != "pure":
        core = tmp_path / "core" / key
        core.mkdir(parents=True)
        (core / compiled_core.OK_FILE).write_text("x\n")
        os.utime(core / compiled_core.OK_FILE, (1_000_000, 1_000_000))
        assert compiled_core.build() == core
        assert time.time() - (core / compiled_core.OK_FILE).stat().st_mtime < 60


def test_a_new_build_in_the_cache_prunes_the_old_ones(tmp_path, monkeypatch):
    """ensure_built, after building into the cache (the build itself stubbed here: it is what
    every other test of the FMUs exercises), leaves KEEP builds, the new one among them."""
    import subprocess
    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path))
    old = make_builds(tmp_path / "fmus", build.HASH_FILE, 6)
    here = build.default_dir()

    def fake_build(cmd, **kw):
        here.mkdir(parents=True, exist_ok=True)
        (here / build.HASH_FILE).write_text("x\n")
        return subprocess.CompletedProcess(cmd, 0, "", "")
    monkeypatch.setattr(build.subprocess, "run", fake_build)
    build.ensure_built()
    left = sorted(p.name for p in (tmp_path / "fmus").iterdir())
    assert left == sorted([here.name] + [b.name for b in old[2:]])
