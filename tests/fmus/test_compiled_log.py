"""The log's compiled step encoder's build (fmus/compiled_log.py): once per machine into the build
cache; off with $SWARM_FMU_PURE_CORE; where it cannot be compiled, None and one line, and the log
is written in Python (its bytes: tests/lib/mcaplog/test_mcap_stepc.py)."""
import sysconfig
from pathlib import Path

from swarm_fmu_fmus import compiled_core, compiled_log


def test_built_once_into_the_cache(stepc):
    assert Path(stepc) == compiled_log.path() == compiled_log.build()
    assert Path(stepc).name == "stepc" + sysconfig.get_config_var("EXT_SUFFIX")
    assert Path(stepc).parent.name == compiled_log.key() and compiled_log.is_built()


def test_off_when_the_pure_core_is_asked_for(monkeypatch, capsys):
    monkeypatch.setenv(compiled_core.PURE_ENV, "1")
    monkeypatch.setattr(compiled_log, "_notified", False)
    assert compiled_log.key() == "pure" and compiled_log.path() is None and compiled_log.build() is None
    assert compiled_log.is_built()                    # nothing to build
    assert capsys.readouterr().err == ""              # asked for: no notice


def test_without_its_source_it_is_not_built(monkeypatch, tmp_path):
    monkeypatch.setattr(compiled_log, "source", lambda: tmp_path / "stepc.pyx")
    assert compiled_log.key() == "pure" and compiled_log.build() is None


def test_no_compiler_means_python_and_one_notice(monkeypatch, capsys, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setattr(compiled_log, "_notified", False)
    assert compiled_log.build(cache=tmp_path) is None
    assert compiled_log.build(cache=tmp_path) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "compiling the log's encoder failed" in err and "in Python" in err
    assert compiled_log.path(cache=tmp_path) is None
    assert not (tmp_path / "logstep" / compiled_log.key()).exists()
