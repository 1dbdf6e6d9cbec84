"""What the master feeds at every step: the MCAP log (decimated) and the run summary (every step)."""
import math

import numpy as np

from swarm_fmu.analysis import settling_time, pair_angles_deg, pair_names, relative_angle_deg
from swarm_fmu.core.mrp import principal_angle, relative

from .plant import OMEGA, OMEGA_BR, SIGMA, SIGMA_BR, THETA, TORQUE, TORQUE_CMD


class McapSink:
    """Writes one MCAP step every `log_every` steps (and always at the last step)."""

    def __init__(self, recorder, log_every: int, n_steps: int, extras: bool = False):
        self.rec, self.every, self.last = recorder, log_every, n_steps
        self.extras = extras           #: the plant has extra components (plant.extras())
        names = list(recorder.satellites)
        logged = list(recorder.pair_names)
        #: None: every pair (the recorder's default); else (i, j) of the pairs /pairs carries
        self.pairs = None if logged == pair_names(names) else [
            (names.index(a), names.index(b)) for a, b in (_split_pair(p, names) for p in logged)]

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
        sig = [x[SIGMA] for x in plant.x]
        if self.pairs is None:
            angles = pair_angles_deg(sig)
        else:                          # the same formula as pair_angles_deg, on the chosen pairs
            angles = [math.degrees(principal_angle(relative(sig[j], sig[i]))) for i, j in self.pairs]
        self.rec.write_step(round(t * 1e9), states, (ref[0:3], ref[3:6]), angles, links,
                            plant.extras() if self.extras else ())


class SummarySink:
    """Keeps theta_e, theta_ij and torque statistics at every step for the end-of-run table."""

    def __init__(self, scenario):
        sim = scenario.simulation
        n = sim.n_steps + 1
        self.names = [s.name for s in scenario.satellites]
        self.pairs = pair_names(self.names)      #: every pair (what sigma allows; run_case's table)
        #: (i, j) of the pairs table() reports (scenario output.pairs), and their names
        self.pair_index = selected_pairs(scenario)
        self.table_pairs = [f"{self.names[i]}-{self.names[j]}" for i, j in self.pair_index]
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
        ij = np.array(self.pair_index, dtype=np.int64).reshape(-1, 2)
        sig = self.sigma[:n]           # every pair at once: (steps, pairs), as pair_angles_deg_array
        theta_ij = relative_angle_deg(sig[:, ij[:, 0]], sig[:, ij[:, 1]])
        for j, name in enumerate(self.table_pairs):
            err = theta_ij[:, j]
            rows.append({"name": name, "settling": [settling_time(t, err, tol) for tol in self.tolerances],
                         "final_deg": float(err[-1]), "peak_torque": math.nan,
                         "peak_applied_torque": math.nan, "saturated_share": math.nan})
        return rows


def selected_pairs(scenario) -> list[tuple[int, int]]:
    """(i, j), i < j, of the pairs ``output.pairs`` asks for, in pair order: every pair ("all"),
    the pairs joined by a network link in either direction ("links"), or none."""
    n = len(scenario.satellites)
    mode = getattr(scenario.output, "pairs", "all")
    if mode == "none":
        return []
    if mode == "all":
        return [(i, j) for i in range(n) for j in range(i + 1, n)]
    names = [s.name for s in scenario.satellites]
    linked = {tuple(sorted((names.index(lk.sender_name), names.index(lk.receiver_name))))
              for lk in scenario.network.links}
    return sorted(linked)


def selected_pair_names(scenario) -> list[str]:
    """The names "<i>-<j>" of selected_pairs (McapRecorder(pairs=...))."""
    names = [s.name for s in scenario.satellites]
    return [f"{names[i]}-{names[j]}" for i, j in selected_pairs(scenario)]


def _split_pair(pair: str, names) -> tuple[str, str]:
    """"<a>-<b>" into (a, b); satellite names may hold '-', so split where both halves are names."""
    known = set(names)
    for k in range(1, len(pair)):
        if pair[k] == "-" and pair[:k] in known and pair[k + 1:] in known:
            return pair[:k], pair[k + 1:]
    raise ValueError(f"not a pair of these satellites: {pair!r}")
