"""The FMU engine: the swarm as 2n + 1 FMI instances (n dynamics, n controllers, 1 reference).

Each .fmu is extracted once; each satellite gets its own SatelliteDynamics and
AttitudeController instance, parameters from the scenario. All value references and ctypes
buffers are resolved here, once, so the per-step methods are a flat sequence of FMI calls.
"""
import shutil
import tempfile
from pathlib import Path

from fmpy import extract

from swarm_fmu.wiring import (CONTROLLER, COORD, CTL_OUT, CTL_STATE_IN, DYN_OUT, DYNAMICS, REF_OUT,
                              REFERENCE, SLIDING, TORQUE_APPLIED, TORQUE_IN, controller_parameters,
                              dynamics_parameters, reference_parameters)

from .fmi import Fmu, Instance
from .plant import TORQUE


class FmuPlant:
    """The swarm's FMUs behind the three calls the master makes each step."""

    engine = "fmu"

    def __init__(self, scenario, fmu_paths: dict):
        self._tmp = Path(tempfile.mkdtemp(prefix="swarm_fmu_run_"))
        self.instances: list[Instance] = []
        fmus = {name: Fmu(extract(str(p), str(self._tmp / name))) for name, p in fmu_paths.items()}
        sim = scenario.simulation
        ref = self._new(fmus[REFERENCE], "reference", reference_parameters(scenario.reference, sim.substeps))
        self.read_ref = ref.real_reader(REF_OUT)
        self.steps = [ref.stepper()]
        self.sats = []
        faults = scenario.faults
        for i, sat in enumerate(scenario.satellites):
            act = faults.actuator(i) if faults is not None else None
            dyn = self._new(fmus[DYNAMICS], f"{sat.name}.dynamics",
                            dynamics_parameters(sat, sim.substeps, act, sim.h))
            ctl = self._new(fmus[CONTROLLER], f"{sat.name}.controller", controller_parameters(sat))
            self.sats.append((dyn.real_reader(DYN_OUT), ctl.real_writer(CTL_STATE_IN),
                              ctl.real_reader(SLIDING), ctl.real_writer(COORD),
                              ctl.real_reader(CTL_OUT), dyn.real_writer(TORQUE_IN),
                              dyn.real_reader(TORQUE_APPLIED) if act is not None else None))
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

        With an actuator fault, out[i][TORQUE] is the torque the dynamics applies, not the command."""
        out = self.out = []
        for (_, _, _, write_coord, read_out, write_u, read_applied), c in zip(self.sats, coordination):
            write_coord(c)
            o = read_out()
            write_u(o[TORQUE])
            if read_applied is not None:
                o[TORQUE] = read_applied()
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
