"""Turning a Scenario into the run's collaborators: the plant (FMU or direct engine) and the network."""
import numpy as np

from swarm_fmu.network import Network


def make_network(scenario) -> Network:
    """The network block with every link's delay and weights evaluated once on the time grid."""
    sim = scenario.simulation
    t = np.arange(sim.n_steps + 1) * sim.h
    links = scenario.network.links
    ev = scenario.network.evaluate(t)
    return Network(len(scenario.satellites), np.array([l.sender for l in links], dtype=int),
                   np.array([l.receiver for l in links], dtype=int), sim.h,
                   ev["delay"], ev["k_i"], ev["k_j"], ev["k_s"])


def make_plant(scenario, engine: str, fmu_dir=None):
    if engine == "direct":
        from .plant_direct import DirectPlant
        return DirectPlant(scenario)
    from swarm_fmu_fmus.build import ensure_built, DEFAULT_DIR
    from .plant_fmu import FmuPlant
    return FmuPlant(scenario, ensure_built(fmu_dir or DEFAULT_DIR))
