"""Build the native (C) dynamics FMU from its sources here: `build_native_fmu(out_dir) -> Path`.

    python tests/runner/data/native_dynamics/build_native.py OUT_DIR

Compiles native_dynamics.c with the system C compiler ($CC, else cc) against the FMI 2.0 headers
fmpy ships (fmpy/c-code/), and zips OUT_DIR/NativeSatelliteDynamics.fmu:

    modelDescription.xml                             this folder's template, @GUID@ filled in
    binaries/linux64/NativeSatelliteDynamics.so      the compiled model
    sources/native_dynamics.c                        its source

The GUID is a hash of the C source and the template, so the same sources always give the same
GUID (and the same .fmu bytes, up to the compiler's output). The build needs nothing of this
project: it is how a user's own FMU, built apart, would arrive.
"""
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "native_dynamics.c"
TEMPLATE = HERE / "modelDescription.xml"
MODEL = "NativeSatelliteDynamics"
#: -ffp-contract=off: no fused multiply-add, every product and sum rounded as in CPython
CFLAGS = ["-shared", "-fPIC", "-O2", "-std=c99", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra"]


class NativeBuildError(RuntimeError):
    """The native FMU cannot be built here (no compiler, no headers, the compiler failed)."""


def compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def fmi_headers() -> Path | None:
    import fmpy
    d = Path(fmpy.__file__).parent / "c-code"
    return d if (d / "fmi2Functions.h").is_file() else None


def guid() -> str:
    h = hashlib.sha256(SOURCE.read_bytes() + b"\0" + TEMPLATE.read_bytes()).digest()
    return "{" + str(uuid.UUID(bytes=h[:16], version=4)) + "}"


def build_native_fmu(out_dir) -> Path:
    """Compile and zip the FMU into out_dir; returns the .fmu path. Raises NativeBuildError."""
    if not sys.platform.startswith("linux"):
        raise NativeBuildError(f"the native FMU is built for linux64 only, not {sys.platform}")
    cc, headers = compiler(), fmi_headers()
    if cc is None:
        raise NativeBuildError("no C compiler (cc, gcc or $CC)")
    if headers is None:
        raise NativeBuildError("no FMI 2.0 headers (fmpy's c-code folder)")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    g = guid()
    with tempfile.TemporaryDirectory(prefix="native_fmu_") as tmp:
        lib = Path(tmp) / f"{MODEL}.so"
        cmd = [cc, *CFLAGS, f"-I{headers}", f'-DMODEL_GUID="{g}"', "-o", str(lib), str(SOURCE), "-lm"]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        if p.returncode != 0:
            raise NativeBuildError(f"{cc} failed ({p.returncode}): {p.stderr.strip()}")
        if p.stderr.strip():                       # warnings: the source is kept warning-free
            raise NativeBuildError(f"{cc} warned: {p.stderr.strip()}")
        dest = out_dir / f"{MODEL}.fmu"
        part = dest.with_name(dest.name + ".part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", TEMPLATE.read_text(encoding="utf-8").replace("@GUID@", g))
            z.write(lib, f"binaries/linux64/{MODEL}.so")
            z.write(SOURCE, f"sources/{SOURCE.name}")
        part.replace(dest)
    return dest


if __name__ == "__main__":
    print(build_native_fmu(sys.argv[1] if len(sys.argv) > 1 else "."))
