"""The direct engine: the same swarm stepped by calling the core in this process, no FMI.

It mirrors the FMUs call for call (the same core functions, in the same order, on the same
floats), so the two engines agree to rounding, and the ratio between them measures the cost
of FMI. It runs the core the FMUs run: the compiled one where it could be built
(swarm_fmu_fmus.compiled_core), else the pure-Python swarm_fmu.core (`core=` chooses).
"""

from swarm_fmu.scenario.faults import fail_time_parameter
from swarm_fmu_fmus import compiled_core

from .fmu_error import FmuError
from .plant import TORQUE


class DirectPlant:
    engine = "direct"

    def __init__(self, scenario, core="auto"):
        self.core = core = compiled_core.modules(core)
        actuator, rigid_body, reference, control = core.actuator, core.rigid_body, core.reference, core.control
        self._actuator, self._rigid_body, self._reference, self._control = actuator, rigid_body, reference, control
        short, Manifold = core.mrp.short, core.sliding.Manifold
        r = scenario.reference
        self.motion = reference.ReferenceMotion(tuple(r.amplitude), tuple(r.period), tuple(r.phase))
        self.substeps = scenario.simulation.substeps
        self.sigma_d = short(tuple(r.sigma0))
        self.t_ref = 0.0
        self.names = [sat.name for sat in scenario.satellites]
        self.bodies, self.params, self.state, self.dist = [], [], [], []
        faults, h = scenario.faults, scenario.simulation.h
        self.actuators = []         # per satellite: None, or (fail time, stuck, bias, biased) as in the FMU
        for i, sat in enumerate(scenario.satellites):
            act = faults.actuator(i) if faults is not None else None
            self.actuators.append(None if act is None else (
                fail_time_parameter(act, h), tuple(act.stuck_B), tuple(act.bias_B), any(act.bias_B)))
            c = sat.controller
            self.bodies.append(rigid_body.Body.from_inertia(sat.J))
            self.params.append(control.ControlParams(
                tuple(tuple(float(x) for x in row) for row in sat.J0),
                Manifold(c.manifold, c.a, c.b, c.alpha, c.eps), c.d0, c.u_max, c.boundary_layer))
            self.state.append((short(tuple(sat.sigma0)), tuple(float(x) for x in sat.omega0)))
            self.dist.append(tuple(float(x) for x in sat.disturbance))
        self.any_actuator = any(a is not None for a in self.actuators)
        self.x = self.ref = self.out = self.tracks = None
        self.t = 0.0

    def sliding(self, t):
        self.t = t
        m, tr_t, sd, state = self.motion, self.t_ref, self.sigma_d, self.state
        wd, wdd = m.omega(tr_t), m.omega_dot(tr_t)
        self.ref = sd + wd + wdd                       # tuples throughout: rows the sinks only read
        self.x = [s + w for s, w in state]
        tracking = self._control.tracking
        self.tracks = tracks = [tracking(p, s, w, sd, wd, wdd) for p, (s, w) in zip(self.params, state)]
        return [tr.s for tr in tracks]

    def actuate(self, coordination):
        torque = self._control.torque
        out = []
        for p, tr, c in zip(self.params, self.tracks, coordination):
            u_cmd, u = torque(p, tr, c[0], (c[1], c[2], c[3]), c[4])
            out.append(u_cmd + u + tr.sigma_e + tr.omega_e + (tr.theta_deg,))
        if self.any_actuator:
            applied = self._actuator.applied
            for i, act in enumerate(self.actuators):   # what SatelliteDynamics outputs and applies
                if act is not None:
                    fail, stuck, b, _ = act
                    o = out[i]
                    out[i] = o[:3] + applied(o[TORQUE], self.t, fail, stuck, b) + o[6:]
        self.out = out

    def advance(self, t, h):
        reference, rigid_body = self._reference, self._rigid_body
        self.sigma_d, _ = reference.propagate(self.motion, self.sigma_d, t, h, self.substeps)
        self.t_ref = t + h
        new = []
        for name, body, (s, w), d, o in zip(self.names, self.bodies, self.state, self.dist, self.out):
            torque = (o[3] + d[0], o[4] + d[1], o[5] + d[2])
            s, w, _ = rigid_body.propagate(body, s, w, torque, h, self.substeps)
            if not rigid_body.finite(s, w):
                raise FmuError(f"{name}.dynamics", "the direct step", 3, t,
                               [f"the state became non-finite in the step from t={t!r} s; the motion diverged"])
            new.append((s, w))
        self.state = new

    def close(self):
        pass

    def logs(self):
        return {}
