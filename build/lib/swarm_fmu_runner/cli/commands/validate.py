"""`swarm-fmu validate [DIR]`: fmpy's validation on each FMU, every problem printed."""
import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("validate", help="run fmpy's validation on each FMU; non-zero exit on any problem")
    p.add_argument("dir", nargs="?", help="folder with .fmu files, or one .fmu (default: the build cache)")
    p.set_defaults(func=run)


def run(args) -> int:
    from fmpy.validation import validate_fmu
    from swarm_fmu_fmus.build import default_dir
    folder = Path(args.dir) if args.dir else default_dir()
    if not folder.is_dir() and folder.suffix.lower() in (".yaml", ".yml"):
        print(f"swarm-fmu validate: {folder} is a scenario, not an FMU: check a scenario with "
              f"`swarm-run --check {folder}` (validate checks .fmu files)", file=sys.stderr)
        return 2
    fmus = sorted(folder.glob("*.fmu")) if folder.is_dir() else [folder]
    if not fmus or not all(p.exists() for p in fmus):
        print(f"swarm-fmu validate: no .fmu files in {folder} (run `swarm-fmu build` first)", file=sys.stderr)
        return 2
    bad = 0
    for p in fmus:
        try:
            problems = validate_fmu(str(p))
        except Exception as e:         # not a zip, no modelDescription.xml, ...
            problems = [f"cannot read {p.name} as an FMU: {e}"]
            if p.suffix.lower() != ".fmu":
                problems.append("validate checks .fmu files; for a scenario: swarm-run --check FILE")
        print(f"{p}: {'no problems found' if not problems else f'{len(problems)} problem(s)'}")
        for prob in problems:
            print(f"  {prob}")
        bad += bool(problems)
    return 1 if bad else 0
