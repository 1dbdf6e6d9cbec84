"""`swarm-fmu build [-o DIR]`: build every FMU."""


def register(sub):
    p = sub.add_parser("build", help="build every FMU (default into the build cache, ~/.cache/swarm-fmu) and the log's compiled encoder")
    p.add_argument("-o", "--out", default=None, help="output folder (default: the build cache)")
    p.set_defaults(func=run)


def run(args) -> int:
    from swarm_fmu_fmus import compiled_log
    from swarm_fmu_fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"built {name}: {path}")
    encoder = compiled_log.build()
    if encoder is not None:
        print(f"built the log's compiled encoder: {encoder}")
    return 0
