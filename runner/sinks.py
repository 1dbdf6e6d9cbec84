"""What the master feeds at every step: the MCAP log (decimated) and the run summary (every step)."""
import math

import numpy as np

from swarm_fmu.analysis import settling_time, pair_angles_deg, pair_angles_deg_array, pair_names

from .plant import OMEGA, OMEGA_BR, SIGMA, SIGMA_BR, THETA, TORQUE, TORQUE_CMD


class McapSink:
    """Writes one MCAP step every `log_every` steps (and always at the last step)."""

    def __init__(self, recorder, log_every: int, n_steps: int, extras: bool = False):
        self.rec, self.every, self.last = recorder, log_every, n_steps
        self.extras = extras           #: the plant has extra components (plant.extras())

    def __call__(self, k, t, plant, network, s):
        if k % self.every and k != self.last:
            return
        states = []
        for x, o, si in zip(plant.x, plant.out, s):
            states.append((x[SIGMA], x[OMEGA], o[SIGMA_BR], o[OMEGA_BR], o[THETA], o[TORQUE_CMD], o[TORQUE], si))
        ref = plant.ref
        delay, weight, active, clamped = network.link_state(k)
        lost, held = network.link_faults(k)
        links = list(zip(delay.tolist(), weight.tolist(), active.tolist(), clamped.tolist(),
                         lost.tolist(), held.tolist()))
        self.rec.write_step(round(t * 1e9), states, (ref[0:3], ref[3:6]),
                            pair_angles_deg([x[SIGMA] for x in plant.x]), links,
                            plant.extras() if self.extras else ())


class SummarySink:
    """Keeps theta_e, theta_ij and torque statistics at every step for the end-of-run table."""

    def __init__(self, scenario):
        sim = scenario.simulation
        n = sim.n_steps + 1
        self.names = [s.name for s in scenario.satellites]
        self.pairs = pair_names(self.names)
        self.tolerances = tuple(sim.tolerances_deg)
        self.h = sim.h
        self.u_max = [s.controller.u_max for s in scenario.satellites]
        self.t = sim.times()
        self.theta = np.full((n, len(self.names)), np.nan)
        self.sigma = np.full((n, len(self.names), 3), np.nan)   # theta_ij computed at the end
        self.peak = [0.0] * len(self.names)          # commanded torque, before the limit
        self.peak_applied = [0.0] * len(self.names)  # what the dynamics gets (limit, actuator faults)
        self.saturated = [0] * len(self.names)
        self.steps = 0

    def __call__(self, k, t, plant, network, s):
        th = self.theta[k]
        for i, o in enumerate(plant.out):
            th[i] = o[THETA]
            u = o[TORQUE_CMD]
            m = max(abs(u[0]), abs(u[1]), abs(u[2]))
            if m > self.peak[i]:
                self.peak[i] = m
            ua = o[TORQUE]
            ma = max(abs(ua[0]), abs(ua[1]), abs(ua[2]))
            if ma > self.peak_applied[i]:
                self.peak_applied[i] = ma
            um = self.u_max[i]
            if um is not None and m > um:
                self.saturated[i] += 1
        self.sigma[k] = [x[SIGMA] for x in plant.x]
        self.steps = k + 1

    def table(self):
        """Rows of the summary: per satellite and per pair."""
        n = self.steps
        t = self.t[:n]
        rows = []
        for i, name in enumerate(self.names):
            err = self.theta[:n, i]
            rows.append({"name": name, "settling": [settling_time(t, err, tol) for tol in self.tolerances],
                         "final_deg": float(err[-1]), "peak_torque": self.peak[i],
                         "peak_applied_torque": self.peak_applied[i],
                         "saturated_share": self.saturated[i] / max(n, 1)})
        theta_ij = pair_angles_deg_array(self.sigma[:n])
        for j, name in enumerate(self.pairs):
            err = theta_ij[:, j]
            rows.append({"name": name, "settling": [settling_time(t, err, tol) for tol in self.tolerances],
                         "final_deg": float(err[-1]), "peak_torque": math.nan,
                         "peak_applied_torque": math.nan, "saturated_share": math.nan})
        return rows
