"""Staging one FMU's resources/: its own package, imports rewritten into it, and the entry module.

What an FMU runs is bundled in it under module names of its own (see fmus/build.py for the
layout): the FMU script and the shared base, a copy of swarm_fmu.core (with the compiled hot
modules beside it where they could be built: compiled_core.py), pythonfmu's pure-Python
runtime, each in the package `swarm_fmu_<Model>_<build>`, and an entry module that loads that
package by file location. A build fails (BuildError) if any staged module imports something
that is neither the FMU's package, the standard library nor an allowed third-party package.
"""
import ast
import hashlib
import io
import shutil
import sys
import sysconfig
import tokenize
from pathlib import Path

from . import compiled_core

HERE = Path(__file__).resolve().parent
BASE = HERE / "swarm_fmu_slave.py"
#: the base's parts, modules beside it that it imports (relative imports: no renaming needed)
BASE_PARTS = ("swarm_fmu_fsm.py", "swarm_fmu_vars.py", "swarm_fmu_fast.py", "swarm_fmu_snapshot.py",
              "swarm_fmu_xml.py")
LOADER_SRC = HERE / "loader" / "swarm_fmu_loader.c"
#: everything the loader is compiled from: LOADER_SRC and the native steps (C files first)
LOADER_SOURCES = (LOADER_SRC, HERE / "loader" / "swarm_fmu_native.c", HERE / "loader" / "swarm_fmu_native.h")
PYTHON_RECORD = "swarm_fmu_python.txt"  #: resources/ file: libpython=, home=, version= (read by the loader)
THIRD_PARTY = {"numpy"}                 #: packages an FMU may take from the host (the network FMU)
FMU_OPTIONS = {"canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true"}
#: pythonfmu 0.7.0's binary Py_DECREFs the borrowed dict of the slave module at every
#: instantiation (PySlaveInstance.cpp, findClass); the entry module gives that reference back.
DECREF_BUG_VERSIONS = {"0.7.0"}


class BuildError(RuntimeError):
    """The FMU cannot be built (e.g. its code imports a module it does not bundle)."""


def base_files(base=BASE) -> list[Path]:
    """The shared base's files: the base module, then its parts (BASE_PARTS) beside it."""
    base = Path(base)
    return [base] + [base.parent / name for name in BASE_PARTS]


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
        shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pxd", "*.pyx"))
    else:
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def _build_id(model, script, modules, base=BASE) -> str:
    """Hash of what goes into one FMU: its name, code, pythonfmu, the loader, the Python version."""
    import pythonfmu
    h = hashlib.sha256(f"{model} {pythonfmu.__version__} {sys.version_info[:2]} {compiled_core.key()}".encode())
    files = [Path(script), *base_files(base), *LOADER_SOURCES, Path(__file__), HERE / "build.py"] + pythonfmu_runtime() + compiled_core.core_sources()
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


def _byte_compile(code: Path):
    """Each module of the FMU's package with its bytecode beside it (__pycache__), checked by the
    source's hash, not its mtime: an unpacked FMU's files carry the time of unpacking, and an
    mtime-checked .pyc would never match. The interpreter that the FMU requires (ENTRY) loads
    them instead of compiling ~18 modules per FMU at each load (and where bytecode is not
    written, PYTHONDONTWRITEBYTECODE, at every load again); a .py edited after the build has
    another hash and is compiled as before."""
    import py_compile
    from importlib.util import cache_from_source
    for f in sorted(code.rglob("*.py")):
        py_compile.compile(str(f), cfile=cache_from_source(str(f)), doraise=True,
                           invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)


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
    _copy_tree(compiled_core.core_dir(), code / "core")
    for f in compiled_core.extension_files(compiled_core.build()):
        shutil.copy2(f, code / "core" / f.name)      # preferred by import over the .py beside it
    for f in base_files(base):
        shutil.copy2(f, code / f.name)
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
    _byte_compile(code)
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
