"""`swarm-fmu build [-o DIR]`: build every FMU."""


def register(sub):
    p = sub.add_parser("build", help="build every FMU (default into the build cache, ~/.cache/swarm-fmu) and the runner's compiled modules (the log's encoder, the network's rows)")
    p.add_argument("-o", "--out", default=None, help="output folder (default: the build cache)")
    p.set_defaults(func=run)


def run(args) -> int:
    from swarm_fmu_fmus import compiled_pyx
    from swarm_fmu_fmus.build import build_all
    for name, path in build_all(args.out).items():
        print(f"built {name}: {path}")
    for ext in compiled_pyx.ALL:
        path = ext.build()
        if path is not None:
            print(f"built {ext.what} in C: {path}")
    return 0
