"""`swarm-fmu`: tools around the FMUs and the logs (build, validate, plot, ...)."""
import argparse
import sys
from pathlib import Path


def _build(args) -> int:
    from swarm_fmu_fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"built {name}: {path}")
    return 0


def _validate(args) -> int:
    from fmpy.validation import validate_fmu
    from swarm_fmu_fmus.build import DEFAULT_DIR
    folder = Path(args.dir or DEFAULT_DIR)
    fmus = sorted(folder.glob("*.fmu")) if folder.is_dir() else [folder]
    if not fmus or not all(p.exists() for p in fmus):
        print(f"swarm-fmu validate: no .fmu files in {folder} (run `swarm-fmu build` first)", file=sys.stderr)
        return 2
    bad = 0
    for p in fmus:
        problems = validate_fmu(str(p))
        print(f"{p}: {'no problems found' if not problems else f'{len(problems)} problem(s)'}")
        for prob in problems:
            print(f"  {prob}")
        bad += bool(problems)
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="swarm-fmu", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build every FMU (default into fmus/build/)")
    from swarm_fmu_fmus.build import DEFAULT_DIR
    b.add_argument("-o", "--out", default=str(DEFAULT_DIR), help="output folder")
    b.set_defaults(func=_build)
    v = sub.add_parser("validate", help="run fmpy's validation on each FMU; non-zero exit on any problem")
    v.add_argument("dir", nargs="?", help="folder with .fmu files, or one .fmu (default fmus/build/)")
    v.set_defaults(func=_validate)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
