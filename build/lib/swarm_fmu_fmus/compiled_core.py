"""The core's hot path compiled with Cython, for the FMUs and the direct engine.

swarm_fmu.core stays plain Python: it is the oracle and the fallback. Next to the hot modules
(listed in COMPILED) lie augmenting Cython declarations (`<module>.pxd`) that give the compiled
build C doubles for the locals of the hot functions; the .py files are compiled as they are
("pure Python mode"), so the compiled functions do the same IEEE operations in the same order
and return the same floats (a test compares them bit for bit: tests/fmus/test_compiled_core.py).
`cpow` is on so that `x ** y` of two doubles is C's pow(), as in Python's float power (without it
Cython computes it through complex numbers, which rounds differently), and the C compiler is
kept from rewriting the arithmetic (CFLAGS below).

One difference is known and pinned by a test: where a power's result overflows, Python raises
OverflowError and C's pow returns inf (e.g. dcm() of an MRP beyond 1e77, far outside the short
set |sigma| <= 1 that the dynamics keep).

One build per machine: the extension modules are compiled once into the build cache,
``<cache>/core/<key>/`` (key: the core's sources, Cython's version, the interpreter's ABI), with a
copy of the pure-Python modules beside them. The FMU build copies the extension modules into each
FMU's own core/ folder, next to the .py files; Python's import system prefers an extension
module over a source file of the same name, so an FMU runs the compiled core in a CPython of the
ABI it was built for and the pure-Python one anywhere else. The direct engine loads the cached
folder as a package of its own (`modules()`).

Building needs Cython (a dependency of the project) and the C compiler; without them, or with
$SWARM_FMU_PURE_CORE=1, everything runs the pure-Python core, after a one-line notice.
"""
import hashlib
import importlib
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import SimpleNamespace

from . import cache_prune

PURE_ENV = "SWARM_FMU_PURE_CORE"          #: "1": never compile, run the pure-Python core
COMPILED = ("mrp", "sliding", "rigid_body", "control", "reference")   #: the modules with a .pxd, compiled
USED = ("actuator", "control", "mrp", "reference", "rigid_body", "sliding")  #: what the engines use
OK_FILE = "COMPILED-OK"
_notified = False
_loaded = {}


def core_dir() -> Path:
    """swarm_fmu.core's folder."""
    import swarm_fmu.core
    return Path(swarm_fmu.core.__file__).resolve().parent


def _cython_version():
    try:
        import Cython
    except ImportError:
        return None
    return Cython.__version__


def core_sources() -> list[Path]:
    """The core's sources: its modules and the Cython declarations of the compiled build."""
    core = core_dir()
    return sorted(core.glob("*.py")) + sorted(core.glob("*.pxd"))


def pure_requested() -> bool:
    return os.environ.get(PURE_ENV, "") not in ("", "0")


def key() -> str:
    """What the compiled core depends on: its sources, this file, Cython, the interpreter's ABI.
    'pure' if it is not to be compiled ($SWARM_FMU_PURE_CORE) or Cython is missing."""
    if pure_requested() or _cython_version() is None:
        return "pure"
    return source_key(core_sources() + [Path(__file__)])


def source_key(files, extra: str = "") -> str:
    """A compiled build's key in the cache: Cython's version, the interpreter's ABI and version,
    ``extra``, and the ``files`` (their names and bytes)."""
    h = hashlib.sha256(f"{_cython_version()} {sys.implementation.cache_tag} {sysconfig.get_config_var('EXT_SUFFIX')} "
                       f"{sys.version}{extra}".encode())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _notice(why: str):
    global _notified
    if not _notified:
        print(f"swarm-fmu: {why}: running the pure-Python core (slower, same results)", file=sys.stderr)
        _notified = True


#: -fno-builtin: pow(x, 2.0) stays a call to libm's pow, as in Python's float power (GCC would
#: make it x*x, which differs from glibc's pow in the last bit now and then); -ffp-contract=off:
#: no fused multiply-add, whatever -march the environment asks for; -g0 and -s: no debug info.
CFLAGS = "-g0 -fno-builtin -ffp-contract=off"


def cflags() -> str:
    """The interpreter's own CFLAGS (-O3 -fwrapv -DNDEBUG ...) followed by ours. Both in $CFLAGS:
    setuptools' distutils (80.x) replaces the interpreter's flags by $CFLAGS instead of adding to
    them, which compiled the core without optimisation (2.8x slower, found by measurement)."""
    return f"{sysconfig.get_config_var('CFLAGS') or ''} {CFLAGS}".strip()

BUILD_SCRIPT = r'''
import sys
from setuptools import setup
from Cython.Build import cythonize
files = sys.argv[1].split(",")
sys.argv = [sys.argv[0], "build_ext", "--inplace", "-j", "2", "-q"]
setup(script_args=sys.argv[1:], ext_modules=cythonize(
    files, quiet=True, compiler_directives={"language_level": 3, "cpow": True}))
'''


def is_built(cache=None) -> bool:
    """build() has nothing to compile: the compiled core is in the cache, or the core is pure Python."""
    from .build import cache_root
    k = key()
    return k == "pure" or (Path(cache or cache_root()) / "core" / k / OK_FILE).is_file()


def build(cache=None) -> Path | None:
    """The folder of the compiled core (built now if it is not in the cache), or None (with a
    one-line notice on stderr) if it cannot be compiled here."""
    from .build import cache_root
    k = key()
    if k == "pure":
        _notice(f"{PURE_ENV} is set" if pure_requested() else "Cython is not installed")
        return None
    return cached_build(Path(cache or cache_root()) / "core" / k, k, "the core", core_dir(), COMPILED, ".py",
                        keep_py=True)


def cached_build(dest: Path, k: str, what: str, src_dir: Path, names, ext: str, keep_py: bool,
                 notice=None) -> Path | None:
    """The cache folder ``dest`` (named by its key ``k``) with the extension modules ``names``
    compiled from ``src_dir``'s ``<name><ext>`` (a .py with its .pxd beside it, or a .pyx), and
    src_dir's .py files beside them if ``keep_py``; compiled now if it is not there. None, after
    a one-line ``notice(why)`` (the core's by default) naming ``what``, where it cannot be compiled."""
    notice = notice or _notice
    if (dest / OK_FILE).is_file():
        cache_prune.touch(dest, OK_FILE)
        return dest
    try:
        built = _compile(dest, k, what, src_dir, tuple(names), ext, keep_py, notice)
        if built is not None:
            cache_prune.prune(dest.parent, OK_FILE, current=dest)
        return built
    except OSError as e:                   # e.g. a cache folder that cannot be written
        notice(f"compiling {what} failed ({e})")
        return None


def _compile(dest: Path, k: str, what: str, src_dir: Path, names, ext: str, keep_py: bool, notice) -> Path | None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{dest.parent.name}_build_", dir=dest.parent) as tmp:
        work = Path(tmp) / "src"
        stage = work / src_dir.name
        if keep_py:                        # the package as it is (its .pxd files cimport one another)
            shutil.copytree(src_dir, stage, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            stage.mkdir(parents=True)
            (stage / "__init__.py").write_text("")     # a package: build_ext puts the modules in it
            for m in names:
                shutil.copy2(src_dir / f"{m}{ext}", stage / f"{m}{ext}")
        (work / "setup_build.py").write_text(BUILD_SCRIPT)
        try:
            env = dict(os.environ, CFLAGS=cflags(), LDFLAGS="-s")
            p = subprocess.run([sys.executable, "setup_build.py", ",".join(f"{stage.name}/{m}{ext}" for m in names)],
                               cwd=work, env=env, capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as e:
            notice(f"compiling {what} failed ({e})")
            return None
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
        built = [stage / f"{m}{suffix}" for m in names]
        if p.returncode != 0 or not all(f.is_file() for f in built):
            last = (p.stderr.strip().splitlines() or ["no output"])[-1]
            notice(f"compiling {what} failed: {last}")
            return None
        out = Path(tmp) / "out"
        if keep_py:
            shutil.copytree(src_dir, out, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pxd"))
        else:
            out.mkdir()
        for f in built:
            shutil.copy2(f, out / f.name)
        (out / OK_FILE).write_text(f"{k}\ncflags={cflags()}\n")
        try:
            out.rename(dest)
        except OSError:                    # built meanwhile by another process
            if not (dest / OK_FILE).is_file():
                raise
    return dest


def extension_files(compiled: Path | None) -> list[Path]:
    """The extension modules in a compiled core folder (none for None)."""
    if compiled is None:
        return []
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    return [compiled / f"{m}{suffix}" for m in COMPILED]


def modules(compiled="auto") -> SimpleNamespace:
    """The core modules the engines use, as a namespace (actuator, control, mrp, reference,
    rigid_body, sliding) and `.compiled` (bool): from the compiled core folder (`compiled`, or
    built/cached now for "auto"), else the pure-Python swarm_fmu.core."""
    folder = build() if compiled == "auto" else compiled
    if folder is None:
        import swarm_fmu.core as pkg
        name = pkg.__name__
    else:
        folder = Path(folder)
        name = f"swarm_fmu_core_{folder.name}"
        if name not in sys.modules:
            spec = importlib.util.spec_from_file_location(name, folder / "__init__.py",
                                                          submodule_search_locations=[str(folder)])
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
    if name not in _loaded:
        ns = SimpleNamespace(**{m: importlib.import_module(f"{name}.{m}") for m in USED})
        ns.compiled = folder is not None and all(
            Path(getattr(ns, m).__file__).suffix != ".py" for m in COMPILED)
        _loaded[name] = ns
    return _loaded[name]
