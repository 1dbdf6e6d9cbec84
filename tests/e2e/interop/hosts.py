"""One closed-loop satellite (reference + controller + dynamics, no network) in another FMI host.

    python hosts.py HOST FMU_DIR SCENARIO OUT.json

HOST is one of
  libcosim    libcosimpy's CosimExecution (fixed-step, Jacobi), every connection in the tool;
  ecos        ecospy's EcosSimulation (fixed-step, Jacobi), every connection in the tool;
  ecos-gs     ecospy with ref/dyn -> ctl in the tool and ctl -> dyn handed over by a pre-step
              listener: the data flow of swarm-run (Gauss-Seidel ref, dyn -> ctl -> dyn);
  ecos-proxy-gs  the same, each FMU in its own `proxyfmu` process (Ecos's out-of-process host,
              not Python: it needs `eval "$(swarm-fmu env)"` and an executable proxyfmu on PATH);
  fmpy-jacobi the reference for the Jacobi hosts: the FMUs through fmpy, with the data flow
              the two tools have (measured): the dynamics get over [t_k, t_{k+1}] the torque
              the controller computed from the state at t_{k-1}; over [0, h] they get the
              controller's start value 0, its output in Initialization Mode.
OUT.json gets {"t": [t_1 .. t_n], "x": [[sigma_BN[1..3], omega_BN_B[1..3]] at t_1 .. t_n]}.

Run in a subprocess by the tests: a host that crashes (a pythonfmu FMU missing a module
segfaults the process) fails that test only, and each host gets a clean module cache.
"""
import ctypes
import json
import sys
from pathlib import Path

from fmpy import read_model_description

from swarm_fmu.scenario import load_scenario
from swarm_fmu.wiring import (CTL_STATE_IN, DYN_OUT, REF_OUT, V3, controller_parameters,
                             dynamics_parameters, reference_parameters)

TORQUE = V3("torque_B")


def instances(scenario, fmu_dir):
    """(instance name, .fmu path, {variable: value} with values of the variable's FMI type)."""
    sat, sim = scenario.satellites[0], scenario.simulation
    spec = [("ref", "AttitudeReference", reference_parameters(scenario.reference, sim.substeps)),
            ("dyn", "SatelliteDynamics", dynamics_parameters(sat, sim.substeps)),
            ("ctl", "AttitudeController", controller_parameters(sat))]
    cast = {"Real": float, "Integer": int, "Boolean": bool, "String": str}
    out = []
    for name, model, params in spec:
        path = Path(fmu_dir) / f"{model}.fmu"
        types = {v.name: v.type for v in read_model_description(str(path)).modelVariables}
        out.append((name, path, {k: cast[types[k]](v) for k, v in params.items()}))
    return out


def connections(with_torque=True):
    """(from instance, variable, to instance, variable): state and reference into the controller,
    the controller's torque into the dynamics."""
    conns = [("dyn", v, "ctl", v) for v in DYN_OUT] + [("ref", v, "ctl", v) for v in REF_OUT]
    if with_torque:
        conns += [("ctl", v, "dyn", v) for v in TORQUE]
    return conns


def run_libcosim(scenario, fmu_dir):
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    sim = scenario.simulation
    ex = CosimExecution.from_step_size(round(sim.h * 1e9))        # libcosim's clock is in ns
    keep, index, vr = [], {}, {}
    setters = {CosimVariableType.REAL.value: ex.real_initial_value,
               CosimVariableType.INTEGER.value: ex.integer_initial_value,
               CosimVariableType.BOOLEAN.value: ex.boolean_initial_value,
               CosimVariableType.STRING.value: ex.string_initial_value}
    for name, path, params in instances(scenario, fmu_dir):
        slave = CosimLocalSlave(fmu_path=str(path), instance_name=name)
        keep.append(slave)
        index[name] = i = ex.add_local_slave(slave)
        vr[name] = {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(i)}
        for k, value in params.items():
            ref, kind = vr[name][k]
            if not setters[kind](i, ref, value):
                raise RuntimeError(f"libcosim refused the initial value {name}.{k} = {value!r}")
    for a, va, b, vb in connections():
        if ex.connect_real_variables(index[a], vr[a][va][0], index[b], vr[b][vb][0]) != 0:
            raise RuntimeError(f"libcosim refused the connection {a}.{va} -> {b}.{vb}")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    dyn_refs = [vr["dyn"][v][0] for v in DYN_OUT]
    t, x = [], []
    for k in range(1, sim.n_steps + 1):
        if not ex.step(1):
            raise RuntimeError(f"libcosim step {k} failed")
        t.append(k * sim.h)
        x.append(list(obs.last_real_values(index["dyn"], dyn_refs)))
    return t, x


def load_ecospy():
    """Import ecospy; its libecosc.so needs libtbb.so.12 (the `tbb` wheel, in <prefix>/lib).
    Loading that first, globally, saves setting LD_LIBRARY_PATH before Python starts."""
    tbb = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if tbb.exists():
        ctypes.CDLL(str(tbb), mode=ctypes.RTLD_GLOBAL)
    import ecospy
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def run_ecos(scenario, fmu_dir, gauss_seidel=False, proxy=False):
    ecospy = load_ecospy()
    sim = scenario.simulation
    structure = ecospy.EcosSimulationStructure()
    params = {}
    for name, path, p in instances(scenario, fmu_dir):
        structure.add_model(name, f"proxyfmu://localhost?file={path}" if proxy else str(path))
        params.update({f"{name}::{k}": v for k, v in p.items()})
    structure.add_parameter_set("scenario", params)
    for a, va, b, vb in connections(with_torque=not gauss_seidel):
        structure.make_real_connection(f"{a}::{va}", f"{b}::{vb}")
    t, x = [], []
    with ecospy.EcosSimulation(structure=structure, step_size=sim.h) as es:
        get = lambda names: [es.get_real(f"dyn::{v}") for v in names]

        class HandOverTorque(ecospy.SimulationListener):
            """After each step Ecos re-reads every output with the new inputs set, so the
            controller's torque for the state at t_k is there before the step from t_k."""
            def pre(self, info):
                for v in TORQUE:
                    es.set_real(f"dyn::{v}", es.get_real(f"ctl::{v}"))

        class Record(ecospy.SimulationListener):
            def post(self, info):
                t.append(info.time)
                x.append(get(DYN_OUT))

        if gauss_seidel:
            es.add_listener("torque", HandOverTorque())
        es.add_listener("record", Record())
        if es.init(parameter_set="scenario") is False:
            raise RuntimeError(f"Ecos init failed: {ecospy.EcosLib.get_last_error()}")
        es.step(sim.n_steps)
        es.terminate()
    return t, x


def run_fmpy_jacobi(scenario, fmu_dir):
    import shutil
    import tempfile
    from fmpy import extract
    from swarm_fmu_runner.fmi import Fmu, Instance

    sim = scenario.simulation
    tmp = tempfile.mkdtemp(prefix="swarm_fmu_jacobi_")
    inst = {}
    for name, path, params in instances(scenario, fmu_dir):
        inst[name] = i = Instance(Fmu(extract(str(path), f"{tmp}/{name}")), name)
        i.setup(0.0)
        i.set_parameters(params)
    for i in inst.values():
        i.exit_initialization()
    ref, dyn, ctl = inst["ref"], inst["dyn"], inst["ctl"]
    read_ref, read_dyn = ref.real_reader(REF_OUT), dyn.real_reader(DYN_OUT)
    write_ctl, read_u, write_u = ctl.real_writer(CTL_STATE_IN), ctl.real_reader(TORQUE), dyn.real_writer(TORQUE)
    steps = [i.stepper() for i in (ref, dyn, ctl)]
    # In Initialization Mode the FMUs' outputs follow the values set so far, so the tools'
    # initial exchange hands the dynamics u(x_0): the first step is consistent, the rest lag.
    write_ctl(read_dyn() + read_ref())
    held = read_u()
    t, x = [], []
    for k in range(sim.n_steps):
        write_ctl(read_dyn() + read_ref())
        u = read_u()                        # u(t_k): the dynamics get it one step later
        write_u(held)
        held = u
        for step in steps:
            step(k * sim.h, sim.h)
        t.append((k + 1) * sim.h)
        x.append(read_dyn())
    for i in inst.values():
        i.terminate_and_free()
    shutil.rmtree(tmp, ignore_errors=True)
    return t, x


HOSTS = {"libcosim": run_libcosim, "ecos": run_ecos,
         "ecos-gs": lambda sc, d: run_ecos(sc, d, gauss_seidel=True),
         "ecos-proxy-gs": lambda sc, d: run_ecos(sc, d, gauss_seidel=True, proxy=True),
         "fmpy-jacobi": run_fmpy_jacobi}


def main(argv):
    host, fmu_dir, scenario_path, out = argv
    t, x = HOSTS[host](load_scenario(scenario_path), fmu_dir)
    Path(out).write_text(json.dumps({"t": t, "x": x}))


if __name__ == "__main__":
    main(sys.argv[1:])
