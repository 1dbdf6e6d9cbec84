"""Run the paper scenario through runner.cli.execute with one extra, failing FMU instance.

    python _probe_run.py PROBE_FMU OUT.mcap FMU_DIR MODE FAIL_TIME

Prints one JSON line: the exit code, stderr, and which FMI life-cycle calls each instance got
at clean-up. Run as a subprocess: a fatal instance must be left alone, and if it were not, the
crash would take this process down, not the test session.
"""
import contextlib
import io
import json
import sys
from pathlib import Path

from fmpy import extract

import swarm_fmu_runner.assemble as build_run
from swarm_fmu_runner.cli.swarm_run import execute
from swarm_fmu_runner.fmi import Fmu, Instance
from swarm_fmu.scenario.loader import load_scenario

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper.yaml"


def main(probe_fmu, out, fmu_dir, mode, fail_time):
    calls = {}
    make_plant = build_run.make_plant

    def with_probe(scenario, engine, fmu_dir=None, processes=1):
        assert processes == 1             # the probe joins a one-process plant
        plant = make_plant(scenario, engine, fmu_dir)
        inst = Instance(Fmu(extract(probe_fmu, str(plant._tmp / "probe"))), "probe")
        inst.setup(0.0)
        inst.set_parameters({"mode": int(mode), "fail_time": float(fail_time)})
        inst.exit_initialization()
        plant.instances.append(inst)
        plant.steps.append(inst.stepper())
        for i in plant.instances:         # record the clean-up calls each instance gets
            s, log = i._slave, calls.setdefault(i.name, [])
            for name in ("terminate", "freeInstance"):
                def spy(*a, _f=getattr(s, name), _n=name, _log=log):
                    _log.append(_n)
                    return _f(*a)
                setattr(s, name, spy)
        return plant

    build_run.make_plant = with_probe
    sc = load_scenario(PAPER, overrides=["simulation.t_end=2", "simulation.log_every=1"])
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = execute(sc, Path(out), engine="fmu", fmu_dir=fmu_dir, quiet=True)
    print(json.dumps({"code": code, "stderr": err.getvalue(), "calls": calls}))


if __name__ == "__main__":
    main(*sys.argv[1:])
