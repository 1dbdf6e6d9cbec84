"""Fixtures shared by every test folder."""
import pytest


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """The project's three FMUs, built once per test session into a temporary folder (in a
    subprocess, as swarm-run builds them); the folder."""
    from swarm_fmu_fmus.build import ensure_built
    out = tmp_path_factory.mktemp("fmus_built")
    ensure_built(out)
    return out


@pytest.fixture(scope="session")
def build_pythonfmu(tmp_path_factory):
    """build_pythonfmu(script) -> the .fmu that plain `pythonfmu build` makes of script (a user's
    own FMU, built apart from this project), once per script per session."""
    import subprocess
    import sys
    cache = {}

    def build(script):
        if script not in cache:
            out = tmp_path_factory.mktemp("pythonfmu")
            subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(out)],
                           check=True, cwd=out, stdout=subprocess.DEVNULL)
            cache[script] = next(out.glob("*.fmu"))
        return cache[script]
    return build


@pytest.fixture(scope="session")
def stepc():
    """The path of the log's compiled step encoder (swarm_fmu_fmus.compiled_pyx.LOG), built into the
    build cache if it is not there; skipped only where Cython is missing or $SWARM_FMU_PURE_CORE
    asks for Python (a failed compile fails the test)."""
    return _compiled("LOG")


@pytest.fixture(scope="session")
def rowsc():
    """The network's compiled rows (swarm_fmu_fmus.compiled_pyx.ROWS), its module loaded, built
    as ``stepc`` is."""
    from swarm_fmu import extension
    from swarm_fmu_fmus.compiled_pyx import ROWS
    return extension.load(_compiled("ROWS"), ROWS.name, ROWS.fallback)


def _compiled(which: str) -> str:
    from swarm_fmu_fmus import compiled_pyx
    ext = getattr(compiled_pyx, which)
    if ext.key() == "pure":
        pytest.skip(f"{ext.what} not compiled: Cython missing or SWARM_FMU_PURE_CORE set")
    path = ext.build()
    assert path is not None, f"{ext.what} did not compile"
    return str(path)
