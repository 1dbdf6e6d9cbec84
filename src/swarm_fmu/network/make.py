"""A scenario's network, evaluated on its time grid once, into the network block's inputs.

The one place where a link's delay and weight expressions become numbers: ``evaluate`` gives
the tables, ``make_network`` the ready :class:`~swarm_fmu.network.Network` built from them,
and ``swarm_fmu.network.tables`` the same tables as a file for the network FMU.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from .block import Network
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


def evaluate(scenario) -> dict[str, np.ndarray]:
    """Every link's delay and weights at every grid time: {delay, k_i, k_j, k_s}, (n_steps + 1, L)."""
    ev = scenario.network.evaluate(scenario.simulation.times())
    n, L = scenario.simulation.n_steps + 1, len(scenario.network.links)
    return {k: np.asarray(ev[k], dtype=np.float64).reshape(n, L) for k in ARRAYS}


def make_network(scenario, tables: dict | None = None) -> Network:
    """The network block of a scenario (``tables``: an ``evaluate`` result already made)."""
    ev = evaluate(scenario) if tables is None else tables
    links = scenario.network.links
    return Network(len(scenario.satellites), np.array([l.sender for l in links], dtype=int),
                   np.array([l.receiver for l in links], dtype=int), scenario.simulation.h,
                   ev["delay"], ev["k_i"], ev["k_j"], ev["k_s"], faults=link_faults(scenario))
