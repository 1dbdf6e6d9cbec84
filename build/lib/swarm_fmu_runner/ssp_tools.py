"""Run an exported archive in libcosim (libcosimpy) or Ecos (ecospy), both loading it as SSP.

    python -m swarm_fmu_runner.ssp_tools {libcosim|ecos} ARCHIVE N_STEPS OUT.npz   (--help: usage)

writes `x`, the state_record() columns after steps 1..N (t_1 .. t_N), and `params`, every
value the .ssv files bind (bound_parameters order), read back from the tool after the run, as
strings. Run it in a process of
its own: the FMUs execute in this interpreter (numpy and swarm_fmu must be importable), and a
crash in a tool or an FMU then takes only that process down. Neither tool is a dependency of
swarm-fmu: pip install libcosimpy==0.0.6, or ecospy==0.7.2 and tbb.
"""
from __future__ import annotations

import ctypes
import sys
from pathlib import Path

import numpy as np

from swarm_fmu.ssp.compare import state_record
from swarm_fmu.ssp.read import read_ssp
from swarm_fmu.ssp.ssd import PARAMETER_SET


def run_libcosim(archive, n_steps, record, params=()):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    h = read_ssp(archive)[0].h
    ex = CosimExecution.from_ssp_file(str(archive), step_size=int(round(h * 1e9)))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {}

    def ref(el, var):
        if el not in refs:
            idx = ex.slave_index_from_instance_name(el)
            refs[el] = idx, {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
        return refs[el][0], refs[el][1][var]
    cols = [ref(el, var) for el, var in record]
    rows = []
    for _ in range(n_steps):
        ex.step(1)
        rows.append([obs.last_real_values(i, [r])[0] for i, r in cols])
    get = {"Real": obs.last_real_values, "Integer": obs.last_integer_values,
           "Boolean": obs.last_boolean_values, "String": obs.last_string_values}
    values = []
    for el, var, kind in params:
        i, r = ref(el, var)
        values.append(get[kind](i, [r])[0])
    return np.array(rows), [v.decode() if isinstance(v, bytes) else v for v in values]


def run_ecos(archive, n_steps, record, params=()):
    # ecospy's library needs libtbb.so.12 (pip package tbb, in <venv>/lib): loaded by path here,
    # so that LD_LIBRARY_PATH need not be set before the interpreter starts.
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if tbb.exists():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    from ecospy.EcosSimulation import EcosSimulation
    sim = EcosSimulation(ssp_path=str(archive), step_size=read_ssp(archive)[0].h)
    try:
        if not sim.init(parameter_set=PARAMETER_SET):
            raise RuntimeError("Ecos: init failed")
        ids = [f"{el}::{var}" for el, var in record]
        rows = []
        for _ in range(n_steps):
            sim.step(1)
            rows.append([sim.get_real(i) for i in ids])
        get = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool,
               "String": sim.get_string}
        values = [get[kind](f"{el}::{var}") for el, var, kind in params]
        sim.terminate()
    finally:
        sim.free()
    return np.array(rows), values


RUNNERS = {"libcosim": run_libcosim, "ecos": run_ecos}


def bound_parameters(wiring, connectors) -> list[tuple[str, str, str]]:
    """(element, parameter, type) of every value the archive's .ssv files set."""
    return [(c.name, name, connectors[c.name][name][1]) for c in wiring.components for name, _ in c.parameters]


def _parser():
    import argparse
    ap = argparse.ArgumentParser(
        prog="python -m swarm_fmu_runner.ssp_tools",
        description="Run an exported SSP archive in libcosim (libcosimpy) or Ecos (ecospy) and save "
                    "the satellites' states after steps 1..N and the parameter values read back.",
        epilog="Run it in a process of its own (the FMUs execute in this interpreter). libcosim's "
               "log level is set to ERROR here (log_output_level); at its default it prints a few "
               "hundred debug lines while it loads an archive. "
               "Needs pip install libcosimpy==0.0.6, or ecospy==0.7.2 tbb.")
    ap.add_argument("tool", choices=sorted(RUNNERS), help="the co-simulation tool")
    ap.add_argument("archive", help="the .ssp archive (swarm-fmu export-ssp)")
    ap.add_argument("n_steps", type=int, help="number of steps of h to run")
    ap.add_argument("out", help=".npz to write: x (states, one row per step), params (as strings)")
    return ap


def main(argv=None):
    args = _parser().parse_args(argv)
    tool, archive, n_steps, out = args.tool, args.archive, args.n_steps, args.out
    import swarm_fmu.network  # noqa: F401  (the host's package first, before an FMU's bundled copy)
    wiring, connectors = read_ssp(archive)
    x, values = RUNNERS[tool](archive, int(n_steps), state_record(wiring), bound_parameters(wiring, connectors))
    np.savez(out, x=x, params=np.array([str(v) for v in values]))


if __name__ == "__main__":
    main()
