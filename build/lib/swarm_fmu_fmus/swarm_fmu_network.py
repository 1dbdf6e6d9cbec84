"""SwarmNetwork: the swarm's communication network as an FMU of its own (for SSP export).

One FMU per exported scenario: its links, delays and weights, evaluated on the scenario's time
grid, are baked into resources/swarm_network_tables.npz (see swarm_fmu.network.tables) and
loaded at instantiation, with the scenario's link faults (packet loss, jitter, drop-outs, silent
senders, seed) if any. It wraps swarm_fmu.network.Network, so it needs numpy in the host.

Variables (satellite names from the scenario, quoted unless identifiers; FMI structured names):
- inputs  `<sat>.s[1..3]`: each satellite's sliding variable s_j at the FMU's current time;
- outputs per receiver `<sat>.coord_K`, `<sat>.coord_S[1..3]`, `<sat>.coord_Phi`, the
  controller's coord_* inputs: K_i = sum k^i, S_i = sum k^j s_j(t - T_ij), Phi_i = sum k^s |.|^1/2.

Time and direct feedthrough. The FMU's time is t_k = k h with k = round(t / h) from doStep's
currentCommunicationPoint (k = 0 after initialization). Its outputs at t_k are a function of the
inputs just set, taken as s_j(t_k) (sample k of the history, replaced whenever the inputs change
before the step), and of the samples committed before: coord_S/coord_Phi of a receiver depend
directly on the s of each of its senders (a zero delay reads s_j(t_k)); coord_K depends on time
only. doStep(t_k, h) commits sample k and moves to t_{k+1}. A master that reads the outputs only
after doStep, without setting fresh inputs first, sees sample k+1 = s_j(t_k): the ZOH of the
stale inputs. State (get/set FMU state): the grid index and the samples so far.

Not fresh (the stale bit STORE: an input set, a step, initialization): the next get of any variable
evaluates first, as before; the native loader serves gets only while it is clear.
"""
import re
from pathlib import Path

try:                                   # inside the .fmu: a top-level module in resources/
    from swarm_fmu_slave import SwarmSlave, STEP_COMPLETE, INITIALIZATION_MODE, STALE
except ImportError:                    # in the source tree: the swarm_fmu_fmus package
    from swarm_fmu_fmus.swarm_fmu_slave import SwarmSlave, STEP_COMPLETE, INITIALIZATION_MODE, STALE

import numpy as np
from pythonfmu.enums import Fmi2Status

from swarm_fmu.core.grid import SNAP
from swarm_fmu.network import Network, make, tables



def var_prefix(name):
    """A satellite's name as the first part of an FMI structured name (quoted unless an identifier)."""
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) else f"'{name}'"


EVALUATING = (STEP_COMPLETE, INITIALIZATION_MODE)   # states in which a read evaluates the network
STORE = 1                              # stale bit: the outputs do not reflect the current inputs


class SwarmNetwork(SwarmSlave):
    description = "Delay/topology network of a satellite swarm: delayed, weighted s_j per receiver (swarm-fmu)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.tables = t = tables.read_tables(Path(self.resources) / tables.FILE_NAME)
        names = [var_prefix(str(x)) for x in t["names"]]
        snd, rcv = t["senders"].tolist(), t["receivers"].tolist()
        self.n, self.h = len(names), float(t["h"])
        self.n_steps = t["delay"].shape[0] - 1
        self.description = f"{self.description}; scenario {str(t['scenario'])!r}, {len(snd)} links"
        vrs = [self.input(f"{name}.s", (0.0,) * 3, f"sliding variable s of {name}", "1/s", raises=STORE)
               for name in names]
        self.vr_s = vrs[0]
        outs = []
        for i, name in enumerate(names):
            senders = sorted({j for j, r in zip(snd, rcv) if r == i})
            deps = [vrs[j] + c for j in senders for c in range(3)]
            outs.append(self.output(f"{name}.coord_K", (0.0,), f"K of {name}: sum of k^i over its links", "1/s",
                                    needs=STORE))
            self.output(f"{name}.coord_S", (0.0,) * 3, f"S of {name}: sum of k^j s_j(t - T)", "1/s2", deps,
                        needs=STORE)
            self.output(f"{name}.coord_Phi", (0.0,), f"Phi of {name}: sum of k^s |s_j(t - T)|^1/2", "rad/s2", deps,
                        needs=STORE)
        self.vr_out = outs[0]            # n blocks [K, S1, S2, S3, Phi], one per receiver
        for vr in self.vars:             # a read of any variable evaluates first
            self._needs[vr] = STORE
        self.net = None
        self.k = 0                     # grid index of the FMU's current time
        self.samples = []              # s of every satellite (3n floats) at t_0 .. t_k (last: tentative)
        self._ctl[STALE] = STORE       # clear: the outputs reflect the current inputs
        self.start_time = 0.0

    def experiment(self, start_time, stop_time, tolerance):
        self.start_time = start_time or 0.0

    def validate(self):
        if abs(self.start_time) > SNAP * self.h:
            return [f"start time {self.start_time} s: the network's tables start at t = 0"]
        return []

    def initialize(self):
        t = self.tables
        faults = make.faults_from_json(str(t["faults"]))
        self.net = Network(self.n, t["senders"], t["receivers"], self.h, t["delay"], t["k_i"],
                                  t["k_j"], t["k_s"], **({"faults": faults} if faults is not None else {}))
        self.k, self.samples = 0, []
        self._ctl[STALE] = STORE

    # ---- the history: sample k is replaced while the FMU is at t_k ----------------------------
    def _store(self, k):
        s = tuple(self.r[self.vr_s:self.vr_s + 3 * self.n])
        if len(self.samples) == k + 1:
            if self.samples[k] == s:
                return
            self.samples[k] = s
            self.net._next = k         # Network.push has no "replace"; sample k is the last pushed
        else:
            self.samples.append(s)
        self.net.push(k, [s[3 * j:3 * j + 3] for j in range(self.n)])

    def _evaluate(self):
        self._store(self.k)
        rows = self.net.coordination_rows(self.k)
        self.put(self.vr_out, [x for row in rows for x in row])
        self._ctl[STALE] = 0

    # ---- FMI -----------------------------------------------------------------------------------
    def refresh(self, vrs, bits):
        if self.net is not None and self.state in EVALUATING:
            try:
                self._evaluate()
            except Exception as e:    # never let an exception reach pythonfmu (fmi2Fatal)
                self.invalid = f"evaluating the outputs at t = {self.k * self.h:g} s failed: {e!r}"
                self._refuse("fmi2GetReal", f"{self._names(vrs)}: {self.invalid}")
                return [float("nan")] * len(vrs)
        return None

    def step(self, t, h):
        k = round(t / self.h)
        if abs(t / self.h - k) > SNAP or abs(h / self.h - 1.0) > SNAP:
            self._refuse("fmi2DoStep", f"currentCommunicationPoint={t!r}, communicationStepSize={h!r}: off the "
                                       f"network's grid t_k = k * {self.h!r}")
            return False
        if k != self.k:
            self._refuse("fmi2DoStep", f"currentCommunicationPoint={t!r}: step {k}, expected step {self.k} "
                                       f"(t = {self.k * self.h:g} s)")
            return False
        if k + 1 > self.n_steps:      # the model cannot go on: fmi2Discard, then StepFailed
            self.log(f"{self.instance_name}: fmi2DoStep: currentCommunicationPoint={t!r}: the network's tables "
                     f"end at t = {self.n_steps * self.h:g} s (at most step {self.n_steps - 1})",
                     Fmi2Status.discard)
            return False
        self._store(k)                 # commit s_j(t_k): the inputs as they are now
        self.k = k + 1
        self._ctl[STALE] = STORE
        return True

    # ---- whole state ---------------------------------------------------------------------------
    def _get_fmu_state(self):
        return {**super()._get_fmu_state(), "k": self.k, "samples": [list(s) for s in self.samples]}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self.invalid is None and self.net is not None and len(state["r"]) == len(self.r):
            self.initialize()
            for k, s in enumerate(state["samples"]):
                self.put(self.vr_s, s)
                self._store(k)
            self._set_r(state["r"])
            self.k = state["k"]
        self._ctl[STALE] = STORE
