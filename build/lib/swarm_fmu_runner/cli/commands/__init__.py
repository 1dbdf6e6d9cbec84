"""Subcommands of `swarm-fmu`, one module each, each with `register(subparsers)`.

A module registers its parser and sets `func` (args -> exit code) with `set_defaults`.
Modules import their heavy dependencies inside `func`, so `swarm-fmu --help` stays fast.
"""
MODULES = ("build", "validate", "plot", "env", "export_ssp")
