"""Build the SwarmNetwork FMU of one scenario: the network script, the shared base, a copy of
`swarm_fmu/core`, the `swarm_fmu/network` package and `swarm_fmu/grid.py`, and the scenario's tables (see
swarm_fmu.network.tables), hermetic as `build.py` builds the others (one package per build, the
native loader). It needs numpy in the host.

`ensure_network_fmu` builds in a subprocess, so the caller's module cache never holds the FMU
script (a script the host already imported is a known pythonfmu hazard).
"""
import argparse
import subprocess
import sys
from pathlib import Path

from .build import HERE, build_fmu

SCRIPT = HERE / "swarm_fmu_network.py"
TABLES = "swarm_network_tables.npz"    # the name the FMU script loads


def network_modules() -> list[Path]:
    """The modules of swarm_fmu the network FMU runs: the network package and the time grid."""
    import swarm_fmu.network
    pkg = Path(swarm_fmu.network.__file__).parent
    return [pkg, pkg.parent / "grid.py"]


def build_network_fmu(tables, dest) -> Path:
    """Build SwarmNetwork.fmu at `dest` (a .fmu path) around the tables file, in this process:
    hermetic like the other FMUs (build.build_fmu), the tables in resources/ as TABLES."""
    return build_fmu("SwarmNetwork", SCRIPT, dest, modules=network_modules(), data_files=[(tables, TABLES)])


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
