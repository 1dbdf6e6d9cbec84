"""The network block's tables: a scenario's links, delays and weights on the time grid, as a file.

The SSP export bakes this file into the resources of the SwarmNetwork FMU, which loads it at
instantiation (``fmus/swarm_fmu_network.py``). It holds exactly what
``swarm_fmu.network.make.make_network`` gives ``swarm_fmu.network.Network``, so the FMU and
the master's network compute the same numbers. Format (``numpy.savez_compressed``, no pickles):

=============  ==============  =====================================================
key            shape, dtype    meaning
=============  ==============  =====================================================
format         (), int         FORMAT (bumped on any change)
scenario       (), str         the scenario's name
names          (n,), str       satellite names, in scenario order
h              (), float       communication step h, s; the grid is t_k = k h
senders        (L,), int       0-based sending satellite of link l
receivers      (L,), int       0-based receiving satellite of link l
delay          (N + 1, L)      T_ij(t_k), s, as written (the network clamps < 0 to 0)
k_i, k_j, k_s  (N + 1, L)      the link weights at t_k
faults         (), str         JSON of the swarm_fmu.network.faults.LinkFaults fields the
                               master's network gets (packet loss, jitter, drop-outs, silent
                               senders, seed), "" for none; the FMU rebuilds it
=============  ==============  =====================================================
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import make

FILE_NAME = "swarm_network_tables.npz"   #: its name inside the network FMU's resources/
FORMAT = 1
ARRAYS = make.ARRAYS


def network_tables(scenario) -> dict[str, np.ndarray]:
    """The scenario's network tables: ``make.evaluate`` (the one grid evaluation) with its links."""
    links = scenario.network.links
    return {"format": np.array(FORMAT), "scenario": np.array(scenario.name),
            "names": np.array([s.name for s in scenario.satellites]),
            "h": np.array(float(scenario.simulation.h)),
            "senders": np.array([l.sender for l in links], dtype=np.int64).reshape(-1),
            "receivers": np.array([l.receiver for l in links], dtype=np.int64).reshape(-1),
            **make.evaluate(scenario), "faults": np.array(make.faults_json(make.link_faults(scenario)))}


def write_tables(tables: dict, path) -> Path:
    path = Path(path)
    np.savez_compressed(path, **tables)
    return path


def read_tables(path) -> dict[str, np.ndarray]:
    """The tables back (the network FMU has its own copy of these few lines)."""
    with np.load(Path(path), allow_pickle=False) as z:
        out = {k: z[k] for k in z.files}
    if int(out.get("format", -1)) != FORMAT:
        raise ValueError(f"{path}: network tables format {out.get('format')}, expected {FORMAT}")
    return out
