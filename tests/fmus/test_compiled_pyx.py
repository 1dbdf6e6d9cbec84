"""The runner's compiled modules' build (fmus/compiled_pyx.py: the log's step encoder, the
network's rows): once per machine into the build cache; off with $SWARM_FMU_PURE_CORE; where
they cannot be compiled, None and one line each, and the work is done in Python (the same bytes:
tests/lib/mcaplog/test_mcap_stepc.py; the same floats: tests/lib/network/test_rowsc.py)."""
import sysconfig
from pathlib import Path

import pytest

from swarm_fmu_fmus import compiled_core, compiled_pyx

EXTS = pytest.mark.parametrize("ext", compiled_pyx.ALL, ids=lambda e: e.name)


@pytest.fixture
def fresh(monkeypatch):
    """Each module's notice not yet said in this test."""
    for ext in compiled_pyx.ALL:
        monkeypatch.setattr(ext, "notified", False)


def test_built_once_into_the_cache(stepc, rowsc):
    for ext, folder in ((compiled_pyx.LOG, "logstep"), (compiled_pyx.ROWS, "rows")):
        path = ext.path()
        assert path == ext.build() and path.name == ext.name + sysconfig.get_config_var("EXT_SUFFIX")
        assert path.parent.name == ext.key() and path.parent.parent.name == folder and ext.is_built()
    assert str(compiled_pyx.LOG.path()) == stepc and rowsc.__file__ == str(compiled_pyx.ROWS.path())
    assert compiled_pyx.LOG.key() != compiled_pyx.ROWS.key()


@EXTS
def test_off_when_the_pure_core_is_asked_for(ext, monkeypatch, capsys, fresh):
    monkeypatch.setenv(compiled_core.PURE_ENV, "1")
    assert ext.key() == "pure" and ext.path() is None and ext.build() is None
    assert ext.is_built()                             # nothing to build
    assert capsys.readouterr().err == ""              # asked for: no notice


@EXTS
def test_without_its_source_it_is_not_built(ext, monkeypatch, tmp_path):
    monkeypatch.setattr(ext, "source", lambda: tmp_path / f"{ext.name}.pyx")
    assert ext.key() == "pure" and ext.build() is None


@EXTS
def test_no_compiler_means_python_and_one_notice(ext, monkeypatch, capsys, tmp_path, fresh):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert ext.build(cache=tmp_path) is None
    assert ext.build(cache=tmp_path) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"compiling {ext.what} failed" in err and "in Python" in err
    assert ext.path(cache=tmp_path) is None
    assert not (tmp_path / ext.folder / ext.key()).exists()
