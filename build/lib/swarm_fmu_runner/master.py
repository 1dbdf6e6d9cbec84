"""The master algorithm: a fixed-step, sampled-data loop over the swarm.

At every t_k = k h (integer clock):
  1. plant.sliding(t_k): plant and reference outputs at t_k go into the controllers, which
     return s_i(t_k) through their direct feedthrough (no doStep needed, no one-step lag);
  2. network.push(k, s): every sender's s_j(t_k) enters its delay line;
  3. plant.actuate(network.coordination(k)): each receiver's K_i, S_i, Phi_i from the delayed
     s_j(t_k - T_ij(t_k)) and the weights at t_k; the controllers' torque u_i(t_k) goes into the
     dynamics and is held over [t_k, t_k + h];
  4. the sinks see everything at t_k (the MCAP every `log_every` steps, the summary every step);
  5. network.prefetch(k + 1): the next coordination computed now where it needs no s(t_k+1)
     (every delay at t_k+1 more than h; the same floats), while a plant across processes waits
     for its workers' next s rather than after it (a network without prefetch: nothing);
  6. plant.advance(t_k, h): every FMU does one step.
The plant is the FMU engine or the direct engine; the network and sinks are collaborators.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class Progress:
    """Called with the number of steps done; `every` steps between calls."""
    callback: object = None
    every: int = 100


def run(scenario, plant, network, sinks, progress: Progress | None = None):
    """Step the swarm from t = 0 to t_end; returns the last step index reached."""
    progress = progress or Progress()
    sim = scenario.simulation
    n, h = sim.n_steps, sim.h
    push, coordination = network.push, network.coordination_rows
    ahead = getattr(network, "prefetch", None) or (lambda k: None)
    sliding, actuate, advance = plant.sliding, plant.actuate, plant.advance
    tick, every = progress.callback, progress.every
    for k in range(n + 1):
        t = k * h
        s = sliding(t)
        push(k, s)
        actuate(coordination(k))
        for sink in sinks:
            sink(k, t, plant, network, s)
        if k == n:
            break
        ahead(k + 1)
        advance(t, h)
        if tick is not None and k % every == 0:
            tick(k)
    return n
