"""The swarm as a system of components, connections and parameter values (typed records).

The swarm's wiring written down once as data, for the SSP export and for any master that reads it
(the FMU plant steps the same connections):

  reference.{sigma_RN, omega_RN_R, omega_dot_RN_R}[k] -> <sat>_controller (same names)
  <sat>_dynamics.{sigma_BN, omega_BN_B}[k]            -> <sat>_controller (same names)
  <sat>_controller.s[k]                               -> network.<sat>.s[k]
  network.<sat>.coord_{K, S[k], Phi}                  -> <sat>_controller.coord_{K, S[k], Phi}
  <sat>_controller.torque_B[k]                        -> <sat>_dynamics.torque_B[k]

Parameter values are those the master sets (``dynamics_parameters``, with a satellite's actuator
fault if any, ``controller_parameters``, ``reference_parameters``); the network FMU has none (its
tables, link faults included, are in its resources).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .roles import (COORD, CONTROLLER, DYN_OUT, DYNAMICS, NETWORK, REF_OUT, REFERENCE, SLIDING,
                    TORQUE_IN, controller_parameters, dynamics_parameters, reference_parameters)


@dataclass(frozen=True)
class Component:
    name: str                      #: element name in the system
    model: str                     #: FMU model name
    parameters: tuple              #: ((FMI variable name, Python value), ...), in a stable order


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


@dataclass(frozen=True)
class SystemWiring:
    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    h: float
    t_end: float


def var_prefix(name: str) -> str:
    """A satellite's name in the network FMU's variable names (as fmus/swarm_fmu_network.py)."""
    return name if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) else f"'{name}'"


def element_names(sat_name: str) -> tuple[str, str]:
    return f"{sat_name}_dynamics", f"{sat_name}_controller"


def swarm_wiring(scenario) -> SystemWiring:
    sim = scenario.simulation
    comps = [Component("reference", REFERENCE,
                       tuple(reference_parameters(scenario.reference, sim.substeps).items()))]
    conns = []
    faults = getattr(scenario, "faults", None)
    for i, sat in enumerate(scenario.satellites):
        dyn, ctl = element_names(sat.name)
        net = var_prefix(sat.name)
        act = faults.actuator(i) if faults is not None else None       # an actuator fault: as swarm-run
        dyn_params = (dynamics_parameters(sat, sim.substeps, act, sim.h) if act
                      else dynamics_parameters(sat, sim.substeps))
        comps += [Component(dyn, DYNAMICS, tuple(dyn_params.items())),
                  Component(ctl, CONTROLLER, tuple(controller_parameters(sat).items()))]
        conns += [Connection("reference", v, ctl, v) for v in REF_OUT]
        conns += [Connection(dyn, v, ctl, v) for v in DYN_OUT]
        conns += [Connection(ctl, v, "network", f"{net}.{v}") for v in SLIDING]
        conns += [Connection("network", f"{net}.{v}", ctl, v) for v in COORD]
        conns += [Connection(ctl, v, dyn, v) for v in TORQUE_IN]
    comps.append(Component("network", NETWORK, ()))
    return SystemWiring(scenario.name, tuple(comps), tuple(conns), sim.h, sim.t_end)
