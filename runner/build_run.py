"""Turning a Scenario into the run's collaborators: the plant (FMU or direct engine) and the network."""
import numpy as np

from swarm_fmu.network import Network
from swarm_fmu.network_faults import LinkFaults


def link_faults(scenario) -> LinkFaults | None:
    """The scenario's network faults for the network block (None: none), seeded by simulation.seed."""
    f = scenario.faults
    if f is None or not f.on_links:
        return None
    return LinkFaults(loss=f.packet_loss, jitter=f.jitter,
                      dropouts=tuple((d.link, d.start, d.end) for d in f.dropouts),
                      silent=tuple((s.satellite, s.start, s.hold) for s in f.silent),
                      seed=scenario.simulation.seed)


def make_network(scenario) -> Network:
    """The network block with every link's delay and weights evaluated once on the time grid."""
    sim = scenario.simulation
    t = np.arange(sim.n_steps + 1) * sim.h
    links = scenario.network.links
    ev = scenario.network.evaluate(t)
    return Network(len(scenario.satellites), np.array([l.sender for l in links], dtype=int),
                   np.array([l.receiver for l in links], dtype=int), sim.h,
                   ev["delay"], ev["k_i"], ev["k_j"], ev["k_s"], faults=link_faults(scenario))


def make_plant(scenario, engine: str, fmu_dir=None):
    if engine == "direct":
        from .plant_direct import DirectPlant
        return DirectPlant(scenario)
    from swarm_fmu_fmus.build import ensure_built
    from .plant_fmu import FmuPlant
    return FmuPlant(scenario, ensure_built(fmu_dir))
