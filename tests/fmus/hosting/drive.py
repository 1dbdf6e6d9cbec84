"""Run FMUs in one Python FMI host, as the hosting tests ask (always in a subprocess of its own).

    python drive.py HOST SPEC.json OUT.json

HOST: fmpy-simulate | fmpy-slave | libcosim | ecospy | proxyfmu.
SPEC: {"runs": [[fmu, ...], ...], "free": true}; the runs one after another in this process, the
FMUs of one run side by side (one execution). fmu = {"path", "instance", "sets": {name: value},
"gets": [name, ...]}: the Real inputs set before initialization, the Real outputs read after
STEPS steps of H. OUT gets [{instance: {name: value}}, ...], one dict per run.
"""
import ctypes
import json
import shutil
import sys
import tempfile
from pathlib import Path

STEPS, H = 10, 0.01


def fmpy_simulate(run, free):
    from fmpy import simulate_fmu
    assert len(run) == 1, "simulate_fmu runs one FMU"
    f = run[0]
    r = simulate_fmu(f["path"], start_values=f["sets"], stop_time=STEPS * H, output_interval=H,
                     output=f["gets"], fmi_type="CoSimulation")
    return {f["instance"]: {g: float(r[g][-1]) for g in f["gets"]}}


def fmpy_slave(run, free, keep=[]):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    tmp = tempfile.mkdtemp(prefix="swarm_fmu_drive_")
    live = []
    for i, f in enumerate(run):
        md = read_model_description(f["path"])
        vr = {v.name: v.valueReference for v in md.modelVariables}
        s = FMU2Slave(guid=md.guid, unzipDirectory=extract(f["path"], f"{tmp}/{i}"),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f["instance"])
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        if f["sets"]:
            s.setReal([vr[k] for k in f["sets"]], list(f["sets"].values()))
        s.exitInitializationMode()
        live.append((f, s, vr))
    for k in range(STEPS):
        for _, s, _ in live:
            s.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
    out = {f["instance"]: dict(zip(f["gets"], s.getReal([vr[g] for g in f["gets"]]))) for f, s, vr in live}
    if free:
        for _, s, _ in live:
            s.terminate()
            s.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)      # as simulate_fmu does: the unpack folder goes
    else:
        keep.extend(live)                           # exit with live instances
    return out


def libcosim(run, free):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(round(H * 1e9))
    keep, index = [], {}
    for f in run:
        slave = CosimLocalSlave(fmu_path=f["path"], instance_name=f["instance"])
        keep.append(slave)
        i = ex.add_local_slave(slave)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
        index[f["instance"]] = (i, vr)
        for k, v in f["sets"].items():
            assert ex.real_initial_value(i, vr[k], float(v))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    for _ in range(STEPS):
        assert ex.step(1)
    out = {}
    for f in run:
        i, vr = index[f["instance"]]
        out[f["instance"]] = dict(zip(f["gets"], obs.last_real_values(i, [vr[g] for g in f["gets"]])))
    return out


def _ecospy():
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if tbb.exists():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    import ecospy
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def ecos(run, free, proxy=False):
    ecospy = _ecospy()
    structure = ecospy.EcosSimulationStructure()
    params = {}
    for f in run:
        structure.add_model(f["instance"], f"proxyfmu://localhost?file={f['path']}" if proxy else f["path"])
        params.update({f"{f['instance']}::{k}": float(v) for k, v in f["sets"].items()})
    if params:
        structure.add_parameter_set("probe", params)
    with ecospy.EcosSimulation(structure=structure, step_size=H) as es:
        if es.init(parameter_set="probe" if params else None) is False:
            raise RuntimeError(f"Ecos init failed: {ecospy.EcosLib.get_last_error()}")
        es.step(STEPS)
        out = {f["instance"]: {g: es.get_real(f"{f['instance']}::{g}") for g in f["gets"]} for f in run}
        es.terminate()
    return out


HOSTS = {"fmpy-simulate": fmpy_simulate, "fmpy-slave": fmpy_slave, "libcosim": libcosim, "ecospy": ecos,
         "proxyfmu": lambda run, free: ecos(run, free, proxy=True)}


def main(host, spec_path, out_path):
    spec = json.loads(Path(spec_path).read_text())
    results = []
    for run in spec["runs"]:
        results.append(HOSTS[host](run, spec.get("free", True)))
        Path(out_path).write_text(json.dumps(results))      # what ran, even if a later run crashes
    print("DONE", flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
