"""The roles (typed interfaces of the reference, dynamics, controller and network FMUs) and the
one wiring of a swarm: its instances, connections and parameter values, as data."""
from .roles import (COORD, CONTROLLER, CTL_OUT, CTL_STATE_IN, DYN_OUT, DYNAMICS, NETWORK, REF_OUT,
                    REFERENCE, SLIDING, TORQUE_APPLIED, TORQUE_IN, V3, controller_parameters,
                    dynamics_parameters, reference_parameters)
from .system import Component, Connection, SystemWiring, element_names, swarm_wiring, var_prefix

__all__ = ["COORD", "CONTROLLER", "CTL_OUT", "CTL_STATE_IN", "DYN_OUT", "DYNAMICS", "NETWORK",
           "REF_OUT", "REFERENCE", "SLIDING", "TORQUE_APPLIED", "TORQUE_IN", "V3",
           "controller_parameters", "dynamics_parameters", "reference_parameters", "Component",
           "Connection", "SystemWiring", "element_names", "swarm_wiring", "var_prefix"]
