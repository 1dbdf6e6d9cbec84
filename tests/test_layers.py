"""The package layout holds by construction: import-linter's contracts in pyproject.toml (the
layers runner > fmus > library, a pure-Python core, no import circles) are all kept."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_import_linter_contract_is_kept():
    exe = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail("lint-imports is not installed (it is in the test extras: pip install -e '.[test]')")
    p = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]
    assert "BROKEN" not in p.stdout and p.stdout.count("KEPT") >= 5


def test_the_library_never_finds_the_checkout():
    """No module of the library or the runner locates files relative to its own source file's
    parents (the checkout): folders are passed in."""
    bad = []
    for folder in ("src/swarm_fmu", "runner"):
        for f in sorted((ROOT / folder).rglob("*.py")):
            text = f.read_text()
            if "parents[" in text and "__file__" in text:
                bad.append(str(f.relative_to(ROOT)))
    assert not bad, bad


def test_the_fmu_code_contract_names_every_module_an_fmu_bundles():
    """pyproject's contract for the FMUs' code (TOML cannot read stage.BASE_PARTS) lists the base,
    each of its parts and each FMU script: the modules a new part or FMU adds are covered."""
    import tomllib
    from swarm_fmu_fmus.build import SCRIPTS
    from swarm_fmu_fmus.build_network import SCRIPT as NETWORK
    from swarm_fmu_fmus.stage import base_files
    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    fmu = next(c for c in contracts if c["name"].startswith("The FMU scripts use only"))
    bundled = [f.stem for f in base_files()] + [Path(s).stem for s in SCRIPTS.values()] + [NETWORK.stem]
    assert sorted(fmu["source_modules"]) == sorted(f"swarm_fmu_fmus.{m}" for m in bundled)


def test_a_wheel_carries_every_file_a_build_reads():
    """pyproject's package-data names every file of the packages that is not Python but that
    a build reads (the loader's C, the core's .pxd, the .pyx modules), so that an installed
    project, a Dask worker's say, has them too (its compiled modules' check reads the .pyx)."""
    import fnmatch
    import tomllib
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    dirs, data = conf["package-dir"], conf["package-data"]

    def folder(pkg):
        top, *rest = pkg.split(".")
        return ROOT / dirs.get(top, dirs[""] + "/" + top) / "/".join(rest)
    missing = []
    for pkg in conf["packages"]:
        base = folder(pkg)
        for f in sorted(p for p in base.rglob("*") if p.suffix in (".c", ".h", ".pyx", ".pxd")):
            rel = f.relative_to(base).as_posix()
            if not any(fnmatch.fnmatch(rel, pat) for pat in data.get(pkg, ())) and \
                    not any(f.is_relative_to(folder(sub)) for sub in conf["packages"] if sub.startswith(pkg + ".")):
                missing.append(f"{pkg}: {rel}")
    assert missing == []
    assert data["swarm_fmu.network"] == ["*.pyx"] and "loader/*.c" in data["swarm_fmu_fmus"]
