"""The FMU engine: the swarm as 2n + 1 FMI instances (n dynamics, n controllers, 1 reference).

Each .fmu is extracted once; each satellite gets its own SatelliteDynamics and
AttitudeController instance, parameters from the scenario. All value references and ctypes
buffers are resolved here, once, so the per-step methods are a flat sequence of FMI calls.
"""
import shutil
import tempfile
from pathlib import Path

from fmpy import extract

from swarm_fmu.scenario.faults import fail_time_parameter

from .fmi import Fmu, Instance

V3 = lambda name: [f"{name}[{k}]" for k in (1, 2, 3)]
REF_OUT = V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R")
DYN_OUT = V3("sigma_BN") + V3("omega_BN_B")
CTL_STATE_IN = V3("sigma_BN") + V3("omega_BN_B") + V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R")
CTL_COORD_IN = ["coord_K"] + V3("coord_S") + ["coord_Phi"]
CTL_OUT = V3("torque_cmd_B") + V3("torque_B") + V3("sigma_BR") + V3("omega_BR_B") + ["theta_err_deg"]


def _flat(name, m):
    return {f"{name}[{i + 1}]": float(x) for i, x in enumerate(v for row in m for v in row)}


def _vec(name, v):
    return dict(zip(V3(name), (float(x) for x in v)))


def dynamics_parameters(sat, substeps, actuator=None, h=None):
    """The dynamics FMU's parameters; `actuator` (scenario.faults.Actuator, needs the step h)
    adds the actuator fault (fail time snapped on the grid: see fail_time_parameter)."""
    p = {**_flat("J", sat.J), **_vec("sigma0", sat.sigma0), **_vec("omega0", sat.omega0),
         **_vec("disturbance_B", sat.disturbance), "substeps": int(substeps)}
    if actuator is not None:
        p.update({"actuator_fail_time": fail_time_parameter(actuator, h),
                  **_vec("actuator_stuck_B", actuator.stuck_B), **_vec("torque_bias_B", actuator.bias_B)})
    return p


def controller_parameters(sat):
    c = sat.controller
    return {**_flat("J0", sat.J0), "a": c.a, "b": c.b, "alpha": c.alpha, "eps": c.eps, "d0": c.d0,
            "u_max": 1.0 if c.u_max is None else c.u_max, "limit_torque": c.u_max is not None,
            "boundary_layer": c.boundary_layer, "manifold": c.manifold}


def reference_parameters(ref, substeps):
    return {**_vec("amplitude", ref.amplitude), **_vec("period", ref.period), **_vec("phase", ref.phase),
            **_vec("sigma0", ref.sigma0), "substeps": int(substeps)}


class FmuPlant:
    """The swarm's FMUs behind the three calls the master makes each step."""

    engine = "fmu"

    def __init__(self, scenario, fmu_paths: dict):
        self._tmp = Path(tempfile.mkdtemp(prefix="swarm_fmu_run_"))
        self.instances: list[Instance] = []
        fmus = {name: Fmu(extract(str(p), str(self._tmp / name))) for name, p in fmu_paths.items()}
        sim = scenario.simulation
        ref = self._new(fmus["AttitudeReference"], "reference", reference_parameters(scenario.reference, sim.substeps))
        self.read_ref = ref.real_reader(REF_OUT)
        self.steps = [ref.stepper()]
        self.sats = []
        faults = scenario.faults
        for i, sat in enumerate(scenario.satellites):
            act = faults.actuator(i) if faults is not None else None
            dyn = self._new(fmus["SatelliteDynamics"], f"{sat.name}.dynamics",
                            dynamics_parameters(sat, sim.substeps, act, sim.h))
            ctl = self._new(fmus["AttitudeController"], f"{sat.name}.controller", controller_parameters(sat))
            self.sats.append((dyn.real_reader(DYN_OUT), ctl.real_writer(CTL_STATE_IN),
                              ctl.real_reader(V3("s")), ctl.real_writer(CTL_COORD_IN),
                              ctl.real_reader(CTL_OUT), dyn.real_writer(V3("torque_B")),
                              dyn.real_reader(V3("torque_applied_B")) if act is not None else None))
            self.steps += [dyn.stepper(), ctl.stepper()]
        for inst in self.instances:
            inst.exit_initialization()
        self.x = self.ref = self.out = None

    def _new(self, fmu, name, params):
        inst = Instance(fmu, name)
        self.instances.append(inst)
        inst.setup(0.0)
        inst.set_parameters(params)
        return inst

    def sliding(self, t):
        """Plant and reference outputs at t into the controllers; returns every s_i(t)."""
        ref = self.ref = self.read_ref()
        x = self.x = [read_dyn() for read_dyn, *_ in self.sats]
        s = []
        for (_, write_state, read_s, *_), xi in zip(self.sats, x):
            write_state(xi + ref)
            s.append(read_s())
        return s

    def actuate(self, coordination):
        """Per-receiver [K, S1, S2, S3, Phi] into the controllers, their torque into the plants.

        With an actuator fault, out[i][3:6] is the torque the dynamics applies, not the command."""
        out = self.out = []
        for (_, _, _, write_coord, read_out, write_u, read_applied), c in zip(self.sats, coordination):
            write_coord(c)
            o = read_out()
            write_u(o[3:6])
            if read_applied is not None:
                o[3:6] = read_applied()
            out.append(o)

    def advance(self, t, h):
        for step in self.steps:
            step(t, h)

    def close(self):
        for inst in self.instances:
            inst.terminate_and_free()
        shutil.rmtree(self._tmp, ignore_errors=True)

    def logs(self):
        return {inst.name: list(inst.log) for inst in self.instances if inst.log}
