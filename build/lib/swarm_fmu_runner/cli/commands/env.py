"""`swarm-fmu env`: the environment a non-Python FMI host needs to run the swarm-fmu FMUs.

A pythonfmu FMU carries no interpreter: its binary uses the libpython already in the host
process. A host that is not Python (the `ecos` CLI, proxyfmu, FMUChecker, a C++ master) must
therefore preload this Python's shared libpython, or it segfaults with no message. PYTHONPATH
puts this environment's site-packages on the FMUs' import path (ours bundle pythonfmu and the
core, so they need only the preload; an FMU that imports installed packages needs both). Use it as

    eval "$(swarm-fmu env)"

Exit code 1 (and nothing on stdout) if this Python has no shared libpython (built without
--enable-shared, e.g. a default pyenv build): no host can load the FMUs with it.
"""
import shlex
import sys
import sysconfig
from pathlib import Path


class NoSharedLibpython(RuntimeError):
    pass


def libpython() -> Path:
    """This interpreter's shared libpython3.x.so (the SONAME first, as the dynamic linker names it)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise NoSharedLibpython(
            f"{sys.executable} (Python {sys.version.split()[0]}) has no shared libpython: it was built "
            f"without --enable-shared, so its interpreter is linked statically and a non-Python FMI "
            f"host cannot load the FMUs with it. Use a Python built with --enable-shared (pyenv: "
            f"PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install <version>; distribution Pythons are shared).")
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    for name in filter(None, names):
        if ".so" in name and (libdir / name).is_file():
            return libdir / name
    raise NoSharedLibpython(f"this Python is built shared, but none of {', '.join(filter(None, names))} "
                            f"is in its LIBDIR {libdir}")


def site_packages() -> list[str]:
    """Where this environment's packages (pythonfmu, and swarm-fmu itself) are installed."""
    paths = sysconfig.get_paths()
    return list(dict.fromkeys([paths["purelib"], paths["platlib"]]))


def lines() -> list[str]:
    lib = shlex.quote(str(libpython()))
    path = shlex.quote(":".join(site_packages()))
    return ["# swarm-fmu env: for an FMI host that is not Python (docs/other-tools.md)",
            f'export LD_PRELOAD={lib}"${{LD_PRELOAD:+ $LD_PRELOAD}}"',
            f'export PYTHONPATH={path}"${{PYTHONPATH:+:$PYTHONPATH}}"']


def register(sub):
    p = sub.add_parser("env", help="print the shell lines a non-Python FMI host needs (eval \"$(swarm-fmu env)\")",
                       description=__doc__.split("\n\n")[0])
    p.set_defaults(func=run)


def run(args) -> int:
    try:
        text = lines()
    except NoSharedLibpython as e:
        print(f"swarm-fmu env: {e}", file=sys.stderr)
        return 1
    print("\n".join(text))
    return 0
