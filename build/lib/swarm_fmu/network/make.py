"""A scenario's network, evaluated on its time grid, into the network block's inputs.

The one place where a link's delay and weight expressions become numbers: ``evaluate`` gives
the tables (of the whole grid, or of a block of it), ``make_network`` the ready
:class:`~swarm_fmu.network.Network` that evaluates them a block at a time as the run goes
(its memory does not grow with t_end), and ``swarm_fmu.network.tables`` the whole-grid
tables as a file for the network FMU.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from ..grid import times
from .block import BLOCK_STEPS, Network
from .faults import LinkFaults

ARRAYS = ("delay", "k_i", "k_j", "k_s")


def link_faults(scenario) -> LinkFaults | None:
    """The scenario's network faults for the network block (None: none), seeded by simulation.seed."""
    f = scenario.faults
    if f is None or not f.on_links:
        return None
    return LinkFaults(loss=f.packet_loss, jitter=f.jitter,
                      dropouts=tuple((d.link, d.start, d.end) for d in f.dropouts),
                      silent=tuple((s.satellite, s.start, s.hold) for s in f.silent),
                      seed=scenario.simulation.seed)


def faults_json(faults: LinkFaults | None) -> str:
    """LinkFaults as JSON ("" for none); ``faults_from_json`` reads it back."""
    return "" if faults is None else json.dumps(dataclasses.asdict(faults))


def faults_from_json(text: str) -> LinkFaults | None:
    if not text:
        return None
    f = json.loads(text)
    tuples = lambda rows: tuple(tuple(r) for r in rows)
    return LinkFaults(loss=None if f["loss"] is None else tuple(f["loss"]),
                      jitter=None if f["jitter"] is None else tuple(f["jitter"]),
                      dropouts=tuples(f["dropouts"]), silent=tuples(f["silent"]), seed=int(f["seed"]))


def evaluate(scenario, start: int = 0, stop: int | None = None) -> dict[str, np.ndarray]:
    """Every link's delay and weights at grid steps start .. stop - 1 (default: the whole grid):
    {delay, k_i, k_j, k_s}, (stop - start, L). A block's rows equal the whole grid's rows."""
    sim = scenario.simulation
    t = times(sim.n_steps, sim.h, start, stop)
    ev = scenario.network.evaluate(t)
    return {k: np.asarray(ev[k], dtype=np.float64).reshape(t.size, len(scenario.network.links))
            for k in ARRAYS}


def make_network(scenario, tables: dict | None = None, *, block: int = BLOCK_STEPS) -> Network:
    """The network block of a scenario, evaluating the links a block of ``block`` grid steps
    at a time as the run reaches it (``tables``: whole-grid ``evaluate`` result already made)."""
    links = scenario.network.links
    args = (len(scenario.satellites), np.array([l.sender for l in links], dtype=int),
            np.array([l.receiver for l in links], dtype=int), scenario.simulation.h)
    if tables is not None:
        return Network(*args, *(tables[k] for k in ARRAYS), faults=link_faults(scenario), block=block)

    def source(start, stop):
        ev = evaluate(scenario, start, stop)
        return tuple(ev[k] for k in ARRAYS)

    def delays(start, stop):           # the delays alone (Link.evaluate's), to size the history
        t = times(scenario.simulation.n_steps, scenario.simulation.h, start, stop)
        out = np.empty((t.size, len(links)))
        for col, l in enumerate(links):
            out[:, col] = l.delay.evaluate(t, i=float(l.receiver + 1), j=float(l.sender + 1))
        return out
    return Network.from_source(*args, scenario.simulation.n_steps, source, delays=delays,
                               faults=link_faults(scenario), block=block)
