"""Build the swarm-fmu FMUs, hermetic, and keep a build cache keyed by the sources' hash.

What an FMU runs is bundled in it under module names of its own. Each build of a model gets one
package, `swarm_fmu_<ModelIdentifier>_<hash>` (hash of everything staged into it), in resources/:

    resources/swarm_fmu_<Model>_<hash>/            the FMU's code, imports rewritten into it:
        pythonfmu/   pythonfmu's pure-Python runtime (fmi2slave, enums, variables, ...)
        core/        a copy of swarm_fmu.core (plain Python), with the compiled hot
                     modules beside it where Cython and cc are at hand (compiled_core.py)
        swarm_fmu_slave.py, <script>.py            the shared base and the FMU script
        swarm_fmu_fsm.py, _vars, _fast, _snapshot, _xml   the base's parts (stage.BASE_PARTS)
    resources/swarm_fmu_<Model>_<hash>_slave.py   the entry module named in slavemodule.txt
    resources/swarm_fmu_python.txt                the libpython and home this was built with
    binaries/linux64/<Model>.so                   the native loader (fmus/loader/), compiled here
    binaries/linux64/<Model>_pythonfmu.so         pythonfmu's binary, which the loader forwards to

pythonfmu's binary puts resources/ first on sys.path and imports the entry module by name; the
entry module loads the package from its own folder by file location (never a sys.path lookup),
imports every module of it eagerly, removes the sys.path entry again, and is the only module the
binary sees. So an installed swarm-fmu or pythonfmu in the host changes nothing, two builds of one
FMU in one process each run their own code, and nothing reads the unpack folder after the first
instantiation of a build (fmpy.simulate_fmu deletes it). The host needs a CPython of the minor
version the FMU was built with, and nothing else; a host that is not Python gets it from the loader.

Building needs a C compiler (`cc`, or $CC) for the loader; without one the FMU gets pythonfmu's
binary alone (it then only loads in a Python host, or with libpython preloaded) and a notice.
The compiled core (compiled_core.py) needs the same compiler and Cython; without them the FMUs
carry the pure-Python core alone. Staging (each FMU's package, its imports, its entry module)
is stage.py.
"""
import argparse
import contextlib
import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from . import cache_prune, compiled_core
from .stage import (BASE, LOADER_SOURCES, LOADER_SRC, BuildError, _libpython, _model_description, base_files,  # noqa: F401
                    _pythonfmu_dir, pythonfmu_runtime, stage_fmu)

HERE = Path(__file__).resolve().parent
SCRIPTS = {"SatelliteDynamics": "swarm_fmu_dynamics.py",
           "AttitudeReference": "swarm_fmu_reference.py",
           "AttitudeController": "swarm_fmu_controller.py",
           "ReactionWheels": "swarm_fmu_wheels.py"}
HASH_FILE = "BUILD-HASH"
LOCK_FILE = ".build-lock"          #: held while a process builds into the folder (build_lock)
CACHE_ENV = "SWARM_FMU_CACHE"      #: overrides the cache folder (default ~/.cache/swarm-fmu)
LIBPYTHON_ENV = "SWARM_FMU_LIBPYTHON"   #: the loader's override of the libpython it loads
INNER_SUFFIX = "_pythonfmu.so"          #: pythonfmu's binary, next to the loader


class ForeignFmuDir(RuntimeError):
    """An FMU folder holds .fmu files this project did not build: it is never overwritten."""


# ---- the cache --------------------------------------------------------------------------------
def cache_root() -> Path:
    """The project's own build cache: $SWARM_FMU_CACHE, else $XDG_CACHE_HOME/swarm-fmu, else
    ~/.cache/swarm-fmu. Never inside the package or the checkout."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "swarm-fmu"


def default_dir() -> Path:
    """Where this build of the FMUs lives in the cache: one folder per source hash."""
    return cache_root() / "fmus" / source_hash()


def source_hash(src_dir=None) -> str:
    """Hash of everything that goes into the three FMUs (scripts, base, core, pythonfmu's runtime
    and binary, the loader, tool versions); src_dir: the folder of the scripts and base (fmus/)."""
    src = Path(src_dir) if src_dir is not None else HERE
    import pythonfmu
    import swarm_fmu
    h = hashlib.sha256(f"{pythonfmu.__version__} {swarm_fmu.__version__} {sys.version_info[:2]} "
                       f"{_libpython() or ''} {compiled_core.key()}".encode())
    files = ([src / s for s in SCRIPTS.values()] + base_files(src / BASE.name) + [*LOADER_SOURCES, Path(__file__), HERE / "stage.py"]
             + compiled_core.core_sources() + pythonfmu_runtime() + _pythonfmu_binaries())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def fmu_paths(outdir) -> dict[str, Path]:
    return {name: Path(outdir) / f"{name}.fmu" for name in SCRIPTS}



# ---- the native loader --------------------------------------------------------------------------

def _fmi_headers():
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def _pythonfmu_binaries() -> list[Path]:
    src = _pythonfmu_dir() / "resources" / "binaries"
    return sorted(p for ext in ("*.so", "*.dll", "*.dylib") for p in src.rglob(ext))


def compile_loader(out) -> Path | None:
    """Compile fmus/loader/ (the loader and the native steps) into the shared library `out` with
    the system C compiler ($CC, else cc), without fused multiply-add and with pow() left to libm
    (-ffp-contract=off, -fno-builtin-pow: GCC makes pow(x, 2.0) x*x, which differs from Python's
    x ** 2 in the last bit about once in 1,200 values): the native steps give the Python step's floats. None, with a one-line notice on stderr, if that is not possible."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    headers = _fmi_headers()
    why = None
    if not sys.platform.startswith("linux"):
        why = f"no native loader for {sys.platform}"
    elif not cc:
        why = "no C compiler (cc)"
    elif headers is None:
        why = "no FMI 2.0 headers (fmpy's c-code folder)"
    if why is None:
        cmd = [cc, "-shared", "-fPIC", "-O2", "-ffp-contract=off", "-fno-builtin-pow", "-Wall", "-Wno-format-truncation", f"-I{headers}",
               f"-DSWARM_PY_MAJOR={sys.version_info[0]}", f"-DSWARM_PY_MINOR={sys.version_info[1]}",
               "-Wl,-z,nodelete", "-o", str(out), *(str(f) for f in LOADER_SOURCES if f.suffix == ".c"),
               "-ldl", "-lm", "-lpthread"]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
            why = None if p.returncode == 0 else f"{cc} failed: {p.stderr.strip().splitlines()[-1:]}"
        except OSError as e:
            why = f"{cc}: {e}"
    if why is not None:
        print(f"swarm-fmu build: {why}: the FMUs get pythonfmu's binary alone, which loads only in a "
              f"Python host (or with libpython preloaded)", file=sys.stderr)
        return None
    return Path(out)


# ---- building -----------------------------------------------------------------------------------
def build_fmu(model: str, script, dest, modules=(), data_files=(), loader="auto", base=BASE) -> Path:
    """Build the FMU `model` (the class in `script`) at `dest` (a .fmu path), in this process.
    modules: extra files or packages of swarm_fmu it runs (put next to core/ in its package);
    data_files: files for its resources/ (paths, or (path, name) pairs); loader: a compiled loader, None for none, "auto" to
    compile one; base: the shared base to bundle (default fmus/swarm_fmu_slave.py)."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="swarm_fmu_stage_") as tmp:
        if loader == "auto":
            loader = compile_loader(Path(tmp) / "loader.so")
        staged = stage_fmu(model, script, Path(tmp) / "fmu", modules, data_files, base)
        xml = _model_description(staged, model)
        part = dest.with_name(dest.name + ".part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", xml)
            root = staged["resources"].parent
            for f in sorted(staged["resources"].rglob("*")):
                if f.is_file() and ("__pycache__" not in f.parts or f.suffix == ".pyc"):   # stage._byte_compile
                    z.write(f, f.relative_to(root).as_posix())
            src = _pythonfmu_dir() / "resources" / "binaries"
            for f in _pythonfmu_binaries():
                platform = f.relative_to(src).parent.as_posix()
                if loader is not None and platform == "linux64":
                    z.write(loader, f"binaries/linux64/{model}.so")
                    z.write(f, f"binaries/linux64/{model}{INNER_SUFFIX}")
                else:
                    z.write(f, f"binaries/{platform}/{model}{f.suffix}")
        part.replace(dest)
    return dest


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@contextlib.contextmanager
def build_lock(outdir: Path):
    """Held while one process checks or builds the FMUs in outdir (an flock on outdir/.build-lock):
    a second swarm-run or build started meanwhile waits for it, then finds the build current,
    instead of replacing files under the first or taking its half-written folder for a foreign one."""
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        fd = os.open(outdir / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise BuildError(f"cannot build the FMUs into {outdir}: {e.strerror or e}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)            # releases the lock


def build_all(outdir=None, src_dir=None, if_stale=False) -> dict[str, Path]:
    """Build every FMU into outdir (in this process) and record the build in BUILD-HASH: the
    source hash, then one `<sha256> <file>` line per FMU written. Raises ForeignFmuDir if outdir
    holds FMUs it did not build. Nothing in outdir changes unless every FMU builds. src_dir: a
    folder with the scripts and the base to build instead of fmus/ (a variant, e.g. for tests).
    if_stale: build only if outdir does not hold this build already (checked under the lock)."""
    src = Path(src_dir) if src_dir is not None else HERE
    outdir = Path(outdir) if outdir is not None else default_dir()
    with build_lock(outdir):
        if if_stale and src_dir is None and is_current(outdir):
            return fmu_paths(outdir)
        check_fmu_dir(outdir)
        with tempfile.TemporaryDirectory(prefix=".swarm_fmu_build_", dir=outdir) as tmp:
            loader = compile_loader(Path(tmp) / "loader.so")
            built = {name: build_fmu(name, src / script, Path(tmp) / f"{name}.fmu", loader=loader, base=src / BASE.name)
                     for name, script in SCRIPTS.items()}
            lines = [source_hash(src)] + [f"{_digest(p)} {p.name}" for p in built.values()]
            (outdir / HASH_FILE).unlink(missing_ok=True)
            for name, p in built.items():
                p.replace(outdir / p.name)
            (Path(tmp) / HASH_FILE).write_text("\n".join(lines) + "\n")
            (Path(tmp) / HASH_FILE).replace(outdir / HASH_FILE)
    return fmu_paths(outdir)


def _recorded(outdir: Path):
    """(source hash, {file name: sha256}) from outdir's BUILD-HASH, or None if there is none."""
    marker = Path(outdir) / HASH_FILE
    if not marker.is_file():
        return None
    lines = marker.read_text().split("\n")
    digests = dict(reversed(ln.split(" ", 1)) for ln in lines[1:] if " " in ln)
    return lines[0].strip(), digests


def check_fmu_dir(outdir) -> None:
    """Raise ForeignFmuDir if outdir holds a .fmu that this project did not build there (no
    BUILD-HASH, or the file is not the one BUILD-HASH records): building must not overwrite it."""
    outdir = Path(outdir)
    fmus = sorted(outdir.glob("*.fmu")) if outdir.is_dir() else []
    if not fmus:
        return
    rec = _recorded(outdir)
    if rec is None:
        foreign = fmus
    else:
        foreign = [f for f in fmus if f.name in rec[1] and rec[1][f.name] != _digest(f)]
        ours = {p.name for p in fmu_paths(outdir).values()}
        foreign += [f for f in fmus if f.name not in rec[1] and f.name in ours]
    if foreign:
        names = ", ".join(f.name for f in foreign)
        why = f"no {HASH_FILE} of swarm-fmu's" if rec is None else f"not the files its {HASH_FILE} records"
        raise ForeignFmuDir(
            f"{outdir} holds FMUs that swarm-fmu did not build there ({names}: {why}); refusing to "
            f"overwrite them. Give --fmu-dir an empty folder or one swarm-fmu built, or leave it out to "
            f"use the build cache ({cache_root() / 'fmus'}).")


def is_current(outdir=None) -> bool:
    """outdir holds this build of the FMUs, unchanged since it was written."""
    outdir = Path(outdir) if outdir is not None else default_dir()
    rec = _recorded(outdir)
    if rec is None or rec[0] != source_hash():
        return False
    return all(p.exists() and rec[1].get(p.name) == _digest(p) for p in fmu_paths(outdir).values())


def ensure_built(outdir=None) -> dict[str, Path]:
    """The FMUs in outdir, rebuilt in a subprocess if missing or stale.

    Raises ForeignFmuDir, before building anything, if outdir holds .fmu files it did not build.
    A subprocess keeps this process's module cache free of the FMU code."""
    outdir = Path(outdir) if outdir is not None else default_dir()
    cached = outdir.parent == cache_root() / "fmus"
    if is_current(outdir):
        if cached:
            cache_prune.touch(outdir, HASH_FILE)
    else:
        with build_lock(outdir):        # not while another process is halfway through its build
            check_fmu_dir(outdir)
        p = subprocess.run([sys.executable, "-m", "swarm_fmu_fmus.build", "-o", str(outdir), "--if-stale"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.stderr:
            sys.stderr.write(p.stderr)
        if p.returncode != 0:
            raise BuildError(f"building the FMUs into {outdir} failed (exit {p.returncode}): "
                             f"{p.stderr.strip().splitlines()[-1:] if p.stderr.strip() else ''}")
        if cached:
            cache_prune.prune(outdir.parent, HASH_FILE, current=outdir)
    return fmu_paths(outdir)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_fmus.build")
    ap.add_argument("-o", "--out", default=None, help="output folder (default: the build cache)")
    ap.add_argument("--if-stale", action="store_true", help="only if the folder does not hold this build")
    args = ap.parse_args(argv)
    try:
        paths = build_all(args.out, if_stale=args.if_stale)
    except (ForeignFmuDir, BuildError) as e:
        print(f"swarm-fmu build: {e}", file=sys.stderr)
        return 2
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
