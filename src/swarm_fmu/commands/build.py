"""`swarm-fmu build [-o DIR]`: build every FMU."""


def register(sub):
    from swarm_fmu_fmus.build import DEFAULT_DIR
    p = sub.add_parser("build", help="build every FMU (default into fmus/build/)")
    p.add_argument("-o", "--out", default=str(DEFAULT_DIR), help="output folder")
    p.set_defaults(func=run)


def run(args) -> int:
    from swarm_fmu_fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"built {name}: {path}")
    return 0
