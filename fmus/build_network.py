"""Build the SwarmNetwork FMU of one scenario: the network script, the shared base, a copy of
`swarm_fmu/core`, `swarm_fmu/network.py` and the modules it imports, and the scenario's tables (see
swarm_fmu.ssp.network_tables), with pythonfmu's FmuBuilder as `build.py` does.

`ensure_network_fmu` builds in a subprocess, so the caller's module cache never holds the FMU
script (a script the host already imported is a known pythonfmu hazard).
"""
import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from .build import BASE, HERE, stage_package

SCRIPT = HERE / "swarm_fmu_network.py"
TABLES = "swarm_network_tables.npz"    # the name the FMU script loads


def network_modules() -> list[Path]:
    """swarm_fmu/network.py and the sibling modules it imports (`from .x import ...`)."""
    import swarm_fmu.network
    src = Path(swarm_fmu.network.__file__)
    names = re.findall(r"^from \.(\w+) import", src.read_text(), flags=re.MULTILINE)
    return [src] + [src.with_name(f"{n}.py") for n in names]


def build_network_fmu(tables, dest) -> Path:
    """Build SwarmNetwork.fmu at `dest` (a .fmu path) around the tables file, in this process."""
    from pythonfmu import FmuBuilder
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="swarm_fmu_net_stage_") as tmp:
        pkg = stage_package(tmp, network_modules())
        staged = Path(tmp) / TABLES
        shutil.copy2(tables, staged)
        FmuBuilder.build_FMU(SCRIPT, dest=dest, project_files=[BASE, pkg, staged],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
    return dest


def ensure_network_fmu(tables, dest) -> Path:
    """build_network_fmu in a fresh Python process (same interpreter)."""
    subprocess.run([sys.executable, "-m", "swarm_fmu_fmus.build_network", str(tables), "-o", str(dest)],
                   check=True, stdout=subprocess.DEVNULL)
    return Path(dest)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m swarm_fmu_fmus.build_network")
    ap.add_argument("tables", help=f"the scenario's network tables ({TABLES} format)")
    ap.add_argument("-o", "--out", required=True, help="the .fmu to write")
    args = ap.parse_args(argv)
    print(build_network_fmu(args.tables, args.out))


if __name__ == "__main__":
    main()
