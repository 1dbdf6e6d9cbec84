"""`swarm-fmu export-ssp SCENARIO -o swarm.ssp`: the scenario's swarm as an SSP 1.0 archive."""
import sys


def register(sub):
    p = sub.add_parser("export-ssp", help="export a scenario's swarm (FMUs, wiring, parameters) as an SSP archive",
                       description="Write an SSP 1.0 archive: SystemStructure.ssd, the FMUs (with the "
                                   "scenario's network as an FMU of its own) and .ssv parameter sets. "
                                   "See docs/ssp-export.md.")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("-o", "--output", help="the .ssp to write (default: <scenario name>.ssp)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a scenario value, e.g. --set simulation.t_end=20 (repeatable)")
    p.add_argument("--fmu-dir", help="where the FMUs are built and cached (default: the build cache, ~/.cache/swarm-fmu)")
    p.set_defaults(func=run)


def run(args) -> int:
    from swarm_fmu.scenario.loader import load_or_report
    from ...ssp_export import ExportError, export_ssp
    scenario = load_or_report(args.scenario, args.overrides, "swarm-fmu export-ssp")
    if scenario is None:
        return 2
    try:
        res = export_ssp(scenario, args.output or f"{scenario.name}.ssp", fmu_dir=args.fmu_dir)
    except ExportError as e:
        for p in e.problems:
            print(p, file=sys.stderr)
        print("swarm-fmu export-ssp: the wiring does not fit the FMUs; nothing written.", file=sys.stderr)
        return 1
    print(f"wrote {res.path}: {res.components} components, {res.connections} connections, "
          f"FMUs {', '.join(sorted(res.fmus))}")
    return 0
