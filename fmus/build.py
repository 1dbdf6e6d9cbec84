"""Build the swarm-fmu FMUs with pythonfmu, and keep a build cache keyed by the sources' hash.

Each .fmu bundles its script, the shared base `swarm_fmu_slave.py` and a copy of the pure core
(`swarm_fmu/core`, plain Python), so a host needs only a CPython of the same minor version: no
numpy, no installed swarm-fmu (an installed swarm-fmu, if importable, takes precedence).
"""
import argparse
import hashlib
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = {"SatelliteDynamics": "swarm_fmu_dynamics.py",
           "AttitudeReference": "swarm_fmu_reference.py",
           "AttitudeController": "swarm_fmu_controller.py"}
BASE = HERE / "swarm_fmu_slave.py"
HASH_FILE = "BUILD-HASH"
CACHE_ENV = "SWARM_FMU_CACHE"   #: overrides the cache folder (default ~/.cache/swarm-fmu)


def cache_root() -> Path:
    """The project's own build cache: $SWARM_FMU_CACHE, else $XDG_CACHE_HOME/swarm-fmu, else
    ~/.cache/swarm-fmu. Never inside the package or the checkout."""
    import os
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "swarm-fmu"


def default_dir() -> Path:
    """Where this build of the FMUs lives in the cache: one folder per source hash."""
    return cache_root() / "fmus" / source_hash()


def _core_dir() -> Path:
    import swarm_fmu.core
    return Path(swarm_fmu.core.__file__).resolve().parent


def source_hash() -> str:
    """Hash of everything that goes into the FMUs (scripts, base, core, tool versions)."""
    import pythonfmu
    import swarm_fmu
    h = hashlib.sha256(f"{pythonfmu.__version__} {swarm_fmu.__version__} {sys.version_info[:2]}".encode())
    files = [HERE / s for s in SCRIPTS.values()] + [BASE] + sorted(_core_dir().glob("*.py"))
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def fmu_paths(outdir) -> dict[str, Path]:
    return {name: Path(outdir) / f"{name}.fmu" for name in SCRIPTS}


def stage_package(tmp, modules=()) -> Path:
    """A minimal `swarm_fmu` package in the folder tmp, to bundle into an FMU: its version, a
    copy of `core/`, and the extra top-level modules given (paths)."""
    import swarm_fmu
    pkg = Path(tmp) / "swarm_fmu"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(f'"""swarm-fmu, the parts bundled into an FMU."""\n'
                                     f'__version__ = "{swarm_fmu.__version__}"\n')
    shutil.copytree(_core_dir(), pkg / "core", ignore=shutil.ignore_patterns("__pycache__"))
    for module in modules:
        shutil.copy2(module, pkg / Path(module).name)
    return pkg


def build_all(outdir=None) -> dict[str, Path]:
    """Build every FMU into outdir (in this process) and record the source hash."""
    from pythonfmu import FmuBuilder
    outdir = Path(outdir) if outdir is not None else default_dir()
    outdir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="swarm_fmu_stage_") as tmp:
        pkg = stage_package(tmp)
        for name, script in SCRIPTS.items():
            FmuBuilder.build_FMU(HERE / script, dest=outdir / f"{name}.fmu", project_files=[BASE, pkg],
                                 canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    (outdir / HASH_FILE).write_text(source_hash() + "\n")
    return fmu_paths(outdir)


def is_current(outdir=None) -> bool:
    outdir = Path(outdir) if outdir is not None else default_dir()
    marker = outdir / HASH_FILE
    return (marker.exists() and marker.read_text().strip() == source_hash()
            and all(p.exists() for p in fmu_paths(outdir).values()))


def ensure_built(outdir=None) -> dict[str, Path]:
    """The FMUs in outdir, rebuilt in a subprocess if missing or stale.

    A subprocess keeps this process's module cache free of the FMU scripts (an FMU script
    already imported by the host is a known pythonfmu hazard)."""
    outdir = Path(outdir) if outdir is not None else default_dir()
    if not is_current(outdir):
        subprocess.run([sys.executable, "-m", "swarm_fmu_fmus.build", "-o", str(outdir)], check=True,
                       stdout=subprocess.DEVNULL)
    return fmu_paths(outdir)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_fmus.build")
    ap.add_argument("-o", "--out", default=None, help="output folder (default: the build cache)")
    args = ap.parse_args(argv)
    for name, path in build_all(args.out).items():
        print(f"{name}: {path}")


if __name__ == "__main__":
    main()
