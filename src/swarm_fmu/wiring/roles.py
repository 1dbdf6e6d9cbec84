"""The roles a swarm's FMUs fill, and their interfaces as the master and the SSP export see them.

Each satellite has a dynamics and a controller; the swarm has one reference (and, in the SSP
export, one network FMU). The names here are the FMI variable names of the built-in FMUs; the
parameter functions turn a scenario's records into the values the master sets.
"""
from __future__ import annotations

from ..scenario.faults import fail_time_parameter


def V3(name: str) -> list[str]:
    """The three scalar FMI variables of a 3-vector: name[1], name[2], name[3]."""
    return [f"{name}[{k}]" for k in (1, 2, 3)]


#: model name of each built-in FMU (its file is <model>.fmu)
REFERENCE, DYNAMICS, CONTROLLER, NETWORK = ("AttitudeReference", "SatelliteDynamics",
                                            "AttitudeController", "SwarmNetwork")

REF_OUT = V3("sigma_RN") + V3("omega_RN_R") + V3("omega_dot_RN_R")      #: reference -> controllers
DYN_OUT = V3("sigma_BN") + V3("omega_BN_B")                             #: dynamics -> its controller
CTL_STATE_IN = DYN_OUT + REF_OUT                                        #: controller: own state, reference
COORD = ["coord_K"] + V3("coord_S") + ["coord_Phi"]                     #: network -> controller
SLIDING = V3("s")                                                       #: controller -> network
TORQUE_IN = V3("torque_B")                                              #: controller -> dynamics
TORQUE_APPLIED = V3("torque_applied_B")                                 #: dynamics, with an actuator fault
#: what the master reads from a controller each step, in this order (see runner/plant.py's Out)
CTL_OUT = V3("torque_cmd_B") + V3("torque_B") + V3("sigma_BR") + V3("omega_BR_B") + ["theta_err_deg"]


def _flat(name, m):
    return {f"{name}[{i + 1}]": float(x) for i, x in enumerate(v for row in m for v in row)}


def _vec(name, v):
    return dict(zip(V3(name), (float(x) for x in v)))


def dynamics_parameters(sat, substeps, actuator=None, h=None):
    """The dynamics FMU's parameters; `actuator` (scenario.faults.Actuator, needs the step h)
    adds the actuator fault (fail time snapped on the grid: see fail_time_parameter)."""
    p = {**_flat("J", sat.J), **_vec("sigma0", sat.sigma0), **_vec("omega0", sat.omega0),
         **_vec("disturbance_B", sat.disturbance), "substeps": int(substeps)}
    if actuator is not None:
        p.update({"actuator_fail_time": fail_time_parameter(actuator, h),
                  **_vec("actuator_stuck_B", actuator.stuck_B), **_vec("torque_bias_B", actuator.bias_B)})
    return p


def controller_parameters(sat):
    c = sat.controller
    return {**_flat("J0", sat.J0), "a": c.a, "b": c.b, "alpha": c.alpha, "eps": c.eps, "d0": c.d0,
            "u_max": 1.0 if c.u_max is None else c.u_max, "limit_torque": c.u_max is not None,
            "boundary_layer": c.boundary_layer, "manifold": c.manifold}


def reference_parameters(ref, substeps):
    return {**_vec("amplitude", ref.amplitude), **_vec("period", ref.period), **_vec("phase", ref.phase),
            **_vec("sigma0", ref.sigma0), "substeps": int(substeps)}
