"""`swarm-fmu`: tools around the FMUs and the logs (build, validate, plot, env, export-ssp)."""
import argparse
import importlib
import sys

from .commands import MODULES


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="swarm-fmu", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    for name in MODULES:
        try:
            module = importlib.import_module(f"swarm_fmu_runner.cli.commands.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"swarm_fmu_runner.cli.commands.{name}":
                raise
            continue                      # a subcommand not written yet
        module.register(sub)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
