"""Build the swarm-fmu FMUs, hermetic, and keep a build cache keyed by the sources' hash.

What an FMU runs is bundled in it under module names of its own. Each build of a model gets one
package, `swarm_fmu_<ModelIdentifier>_<hash>` (hash of everything staged into it), in resources/:

    resources/swarm_fmu_<Model>_<hash>/            the FMU's code, imports rewritten into it:
        pythonfmu/   pythonfmu's pure-Python runtime (fmi2slave, enums, variables, ...)
        core/        a copy of swarm_fmu.core (plain Python), with the compiled hot
                     modules beside it where Cython and cc are at hand (compiled_core.py)
        swarm_fmu_slave.py, <script>.py            the shared base and the FMU script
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
"""
import argparse
import ast
import hashlib
import io
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import tokenize
import zipfile
from pathlib import Path

from . import compiled_core

HERE = Path(__file__).resolve().parent
SCRIPTS = {"SatelliteDynamics": "swarm_fmu_dynamics.py",
           "AttitudeReference": "swarm_fmu_reference.py",
           "AttitudeController": "swarm_fmu_controller.py",
           "ReactionWheels": "swarm_fmu_wheels.py"}
BASE = HERE / "swarm_fmu_slave.py"
LOADER_SRC = HERE / "loader" / "swarm_fmu_loader.c"
HASH_FILE = "BUILD-HASH"
CACHE_ENV = "SWARM_FMU_CACHE"      #: overrides the cache folder (default ~/.cache/swarm-fmu)
LIBPYTHON_ENV = "SWARM_FMU_LIBPYTHON"   #: the loader's override of the libpython it loads
PYTHON_RECORD = "swarm_fmu_python.txt"  #: resources/ file: libpython=, home=, version= (read by the loader)
INNER_SUFFIX = "_pythonfmu.so"          #: pythonfmu's binary, next to the loader
THIRD_PARTY = {"numpy"}                 #: packages an FMU may take from the host (the network FMU)
FMU_OPTIONS = {"canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
#: pythonfmu 0.7.0's binary Py_DECREFs the borrowed dict of the slave module at every
#: instantiation (PySlaveInstance.cpp, findClass); the entry module gives that reference back.
DECREF_BUG_VERSIONS = {"0.7.0"}


class BuildError(RuntimeError):
    """The FMU cannot be built (e.g. its code imports a module it does not bundle)."""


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


def _core_dir() -> Path:
    import swarm_fmu.core
    return Path(swarm_fmu.core.__file__).resolve().parent


def _core_files() -> list[Path]:
    """The core's sources: its modules and the Cython declarations of the compiled build."""
    return sorted(_core_dir().glob("*.py")) + sorted(_core_dir().glob("*.pxd"))


def _pythonfmu_dir() -> Path:
    import pythonfmu
    return Path(pythonfmu.__file__).resolve().parent


def pythonfmu_runtime() -> list[Path]:
    """pythonfmu's modules an FMU runs: its __init__ and the closure of its relative imports,
    without the builder (builder, csvbuilder, deploy are build-time only)."""
    src = _pythonfmu_dir()
    todo, seen = ["fmi2slave", "enums", "variables", "default_experiment", "_version"], set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for node in ast.walk(ast.parse((src / f"{name}.py").read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                todo += [node.module] if node.module else [a.name for a in node.names]
    return [src / f"{n}.py" for n in sorted(seen)]


def _runtime_init() -> str:
    """pythonfmu's __init__ without the build-time imports."""
    lines = (_pythonfmu_dir() / "__init__.py").read_text().splitlines()
    keep = [ln for ln in lines if not any(f".{m} " in ln for m in ("builder", "csvbuilder", "deploy"))]
    return "\n".join(keep) + "\n"


def source_hash(src_dir=None) -> str:
    """Hash of everything that goes into the three FMUs (scripts, base, core, pythonfmu's runtime
    and binary, the loader, tool versions); src_dir: the folder of the scripts and base (fmus/)."""
    src = Path(src_dir) if src_dir is not None else HERE
    import pythonfmu
    import swarm_fmu
    h = hashlib.sha256(f"{pythonfmu.__version__} {swarm_fmu.__version__} {sys.version_info[:2]} "
                       f"{_libpython() or ''} {compiled_core.key()}".encode())
    files = ([src / s for s in SCRIPTS.values()] + [src / BASE.name, LOADER_SRC, Path(__file__)]
             + _core_files() + pythonfmu_runtime() + _pythonfmu_binaries())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def fmu_paths(outdir) -> dict[str, Path]:
    return {name: Path(outdir) / f"{name}.fmu" for name in SCRIPTS}


# ---- staging: one package per FMU build, imports rewritten into it ---------------------------
def _rename_map(pkg):
    """Dotted-name prefixes (at the start of a name, in code) and what they become."""
    return [("swarm_fmu_fmus.swarm_fmu_slave", f"{pkg}.swarm_fmu_slave"),
            ("swarm_fmu_slave", f"{pkg}.swarm_fmu_slave"),
            ("swarm_fmu", pkg),
            ("pythonfmu", f"{pkg}.pythonfmu")]


def rewrite_imports(text: str, pkg: str) -> str:
    """`text` with every dotted name that starts with swarm_fmu, swarm_fmu_slave,
    swarm_fmu_fmus.swarm_fmu_slave or pythonfmu (in code, not strings or comments) moved into the
    package `pkg`: `from swarm_fmu.core import x` -> `from <pkg>.core import x`, and so on."""
    toks = list(tokenize.generate_tokens(io.StringIO(text).readline))
    edits = []                              # (row, col0, col1, new)
    i = 0
    while i < len(toks):
        t = toks[i]
        prev = toks[i - 1] if i else None
        if t.type == tokenize.NAME and not (prev and prev.type == tokenize.OP and prev.string == "."):
            parts, j = [t], i + 1               # the dotted name t(.NAME)*, on one line
            while (j + 1 < len(toks) and toks[j].string == "." and toks[j + 1].type == tokenize.NAME
                   and toks[j + 1].start[0] == t.start[0]):
                parts.append(toks[j + 1])
                j += 2
            dotted = ".".join(p.string for p in parts)
            for old, new in _rename_map(pkg):
                if dotted == old or dotted.startswith(old + "."):
                    n = old.count(".") + 1
                    edits.append((t.start[0], t.start[1], parts[n - 1].end[1], new))
                    break
            i = j
        else:
            i += 1
    lines = text.splitlines(keepends=True)
    for row, c0, c1, new in reversed(edits):
        line = lines[row - 1]
        lines[row - 1] = line[:c0] + new + line[c1:]
    return "".join(lines)


def check_imports(path: Path, text: str, pkg: str):
    """Every absolute import in a staged module is of the FMU's package, the stdlib or an
    allowed third-party package: else the host's sys.path would supply FMU code."""
    for node in ast.walk(ast.parse(text, str(path))):
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
        for name in names:
            top = name.split(".")[0]
            if top != pkg and top not in sys.stdlib_module_names and top not in THIRD_PARTY:
                raise BuildError(f"{path.name}:{node.lineno} imports {name!r}, which the FMU does not bundle: "
                                 f"it would come from the host's sys.path")


def _copy_tree(src: Path, dst: Path):
    if src.is_dir():
        shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pxd"))
    else:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def _build_id(model, script, modules, base=BASE) -> str:
    """Hash of what goes into one FMU: its name, code, pythonfmu, the loader, the Python version."""
    import pythonfmu
    h = hashlib.sha256(f"{model} {pythonfmu.__version__} {sys.version_info[:2]} {compiled_core.key()}".encode())
    files = [Path(script), Path(base), LOADER_SRC, Path(__file__)] + pythonfmu_runtime() + _core_files()
    for m in modules:
        m = Path(m)
        files += sorted(p for p in m.rglob("*.py") if "__pycache__" not in p.parts) if m.is_dir() else [m]
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


ENTRY = '''\
"""Entry module of the FMU {model} (swarm-fmu {version}, build {build}), generated by fmus/build.py.

pythonfmu's binary imports it by the name in slavemodule.txt, with resources/ first on sys.path, and
evaluates this source again in the module's namespace at every instantiation. The FMU's code is the
package {pkg} in the same folder: loaded from there by file location on the first instantiation, all
of it, so later instantiations need no file (the host may have deleted the unpack folder)."""
import sys as _sys
if _sys.version_info[:2] != {pyver!r}:
    raise ImportError("the FMU {model} was built for CPython {pyver[0]}.{pyver[1]}; this process runs Python "
                      + _sys.version.split()[0])
import os as _os
_here = _sys.path[0] if _sys.path and _os.path.isfile(_os.path.join(_sys.path[0], {entry_file!r})) else None
if _here is not None:                       # the entry pythonfmu's binary adds per instantiation
    del _sys.path[0]
    _sys.path_importer_cache.pop(_here, None)
else:
    _here = _os.path.dirname(_os.path.abspath(__file__))
if {pkg!r} not in _sys.modules:
    import importlib as _il
    import importlib.util as _ilu
    _root = _os.path.join(_here, {pkg!r})
    _spec = _ilu.spec_from_file_location({pkg!r}, _os.path.join(_root, "__init__.py"),
                                         submodule_search_locations=[_root])
    _mod = _ilu.module_from_spec(_spec)
    _sys.modules[{pkg!r}] = _mod
    try:
        _spec.loader.exec_module(_mod)
        for _name in {modules!r}:
            _il.import_module({pkg!r} + "." + _name)
    except BaseException:
        for _key in list(_sys.modules):
            if _key == {pkg!r} or _key.startswith({pkg_dot!r}):
                del _sys.modules[_key]
        raise
if {compensate!r} and locals() is not globals():     # pythonfmu's binary evaluating this again
    import ctypes as _ct
    _ct.pythonapi.Py_IncRef(_ct.py_object(globals()))  # the reference its findClass() drops
from {pkg}.{script_module} import {model}
'''


def stage_fmu(model: str, script, root, modules=(), data_files=(), base=BASE) -> dict:
    """Stage the resources/ of one FMU into the folder root: the package (see the module doc),
    the entry module, slavemodule.txt, the data files. Returns {"resources", "package", "entry"}."""
    import pythonfmu
    import swarm_fmu
    script = Path(script)
    base = Path(base)
    build = _build_id(model, script, modules, base)
    pkg = f"swarm_fmu_{model}_{build}"
    entry = f"{pkg}_slave"
    res = Path(root) / "resources"
    code = res / pkg
    (code / "pythonfmu").mkdir(parents=True)
    (code / "__init__.py").write_text(f'"""The code of the FMU {model}, build {build} (generated by fmus/build.py)."""\n'
                                      f'__version__ = "{swarm_fmu.__version__}"\nMODEL = "{model}"\nBUILD = "{build}"\n')
    (code / "pythonfmu" / "__init__.py").write_text(_runtime_init())
    for f in pythonfmu_runtime():
        shutil.copy2(f, code / "pythonfmu" / f.name)
    _copy_tree(_core_dir(), code / "core")
    for f in compiled_core.extension_files(compiled_core.build()):
        shutil.copy2(f, code / "core" / f.name)      # preferred by import over the .py beside it
    shutil.copy2(base, code / BASE.name)
    shutil.copy2(script, code / script.name)
    for m in modules:
        _copy_tree(Path(m), code / Path(m).name)
    names = []
    for f in sorted(code.rglob("*.py")):
        text = rewrite_imports(f.read_text(), pkg)
        check_imports(f, text, pkg)
        f.write_text(text)
        rel = f.relative_to(code).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        if parts:
            names.append(".".join(parts))
    names.sort(key=lambda n: (not n.startswith("pythonfmu"), n.count("."), n))
    (res / f"{entry}.py").write_text(ENTRY.format(
        model=model, version=swarm_fmu.__version__, build=build, pkg=pkg, pkg_dot=pkg + ".",
        entry_file=f"{entry}.py", pyver=tuple(sys.version_info[:2]), modules=names,
        script_module=script.stem, compensate=pythonfmu.__version__ in DECREF_BUG_VERSIONS))
    (res / "slavemodule.txt").write_text(entry)
    lib = _libpython()
    (res / PYTHON_RECORD).write_text(f"libpython={lib or ''}\nhome={sys.base_prefix}\n"
                                     f"version={sys.version_info[0]}.{sys.version_info[1]}\n")
    for f in data_files:
        src, name = (f if isinstance(f, tuple) else (f, Path(f).name))
        shutil.copy2(src, res / name)
    return {"resources": res, "package": pkg, "entry": entry}


def _model_description(staged: dict, model: str) -> bytes:
    """The modelDescription.xml of a staged FMU: its class instantiated from the staged package
    (in this process; the package and entry names are unique, and removed again afterwards)."""
    import importlib.util
    from xml.dom.minidom import parseString
    from xml.etree.ElementTree import tostring
    res, pkg, entry = staged["resources"], staged["package"], staged["entry"]
    spec = importlib.util.spec_from_file_location(entry, res / f"{entry}.py")
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
        instance = getattr(module, model)(instance_name="dummyInstance", resources=str(res))
        if instance.modelName != model:
            raise BuildError(f"{model}: the class's modelName is {instance.modelName!r}")
        xml = instance.to_xml()
    finally:
        for key in list(sys.modules):
            if key == pkg or key.startswith(pkg + "."):
                del sys.modules[key]
    node = xml.find("CoSimulation")
    for k, v in FMU_OPTIONS.items():
        node.set(k, v)
    return parseString(tostring(xml, "UTF-8")).toprettyxml(encoding="UTF-8")


# ---- the native loader --------------------------------------------------------------------------
def _libpython():
    """This interpreter's shared libpython (the SONAME, as the dynamic linker names it), or None."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    for key in ("INSTSONAME", "LDLIBRARY"):
        name = sysconfig.get_config_var(key)
        if name and ".so" in name and (libdir / name).is_file():
            return str(libdir / name)
    return None


def _fmi_headers():
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def _pythonfmu_binaries() -> list[Path]:
    src = _pythonfmu_dir() / "resources" / "binaries"
    return sorted(p for ext in ("*.so", "*.dll", "*.dylib") for p in src.rglob(ext))


def compile_loader(out) -> Path | None:
    """Compile fmus/loader/swarm_fmu_loader.c into the shared library `out` with the system C
    compiler ($CC, else cc). None, with a one-line notice on stderr, if that is not possible."""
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
        cmd = [cc, "-shared", "-fPIC", "-O2", "-Wall", "-Wno-format-truncation", f"-I{headers}",
               f"-DSWARM_PY_MAJOR={sys.version_info[0]}", f"-DSWARM_PY_MINOR={sys.version_info[1]}",
               "-Wl,-z,nodelete", "-o", str(out), str(LOADER_SRC), "-ldl", "-lpthread"]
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
                if f.is_file() and "__pycache__" not in f.parts:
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


def build_all(outdir=None, src_dir=None) -> dict[str, Path]:
    """Build every FMU into outdir (in this process) and record the build in BUILD-HASH: the
    source hash, then one `<sha256> <file>` line per FMU written. Raises ForeignFmuDir if outdir
    holds FMUs it did not build. Nothing in outdir changes unless every FMU builds. src_dir: a
    folder with the scripts and the base to build instead of fmus/ (a variant, e.g. for tests)."""
    src = Path(src_dir) if src_dir is not None else HERE
    outdir = Path(outdir) if outdir is not None else default_dir()
    outdir.mkdir(parents=True, exist_ok=True)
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
    if not is_current(outdir):
        check_fmu_dir(outdir)
        p = subprocess.run([sys.executable, "-m", "swarm_fmu_fmus.build", "-o", str(outdir)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if p.stderr:
            sys.stderr.write(p.stderr)
        if p.returncode != 0:
            raise BuildError(f"building the FMUs into {outdir} failed (exit {p.returncode}): "
                             f"{p.stderr.strip().splitlines()[-1:] if p.stderr.strip() else ''}")
    return fmu_paths(outdir)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_fmus.build")
    ap.add_argument("-o", "--out", default=None, help="output folder (default: the build cache)")
    args = ap.parse_args(argv)
    try:
        paths = build_all(args.out)
    except (ForeignFmuDir, BuildError) as e:
        print(f"swarm-fmu build: {e}", file=sys.stderr)
        return 2
    for name, path in paths.items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
