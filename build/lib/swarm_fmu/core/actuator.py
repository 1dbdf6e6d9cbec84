"""The actuator-fault rule, one place for the dynamics FMU and the direct engine.

Over a step starting at t the actuators apply ``stuck`` once t >= ``fail_time`` (the fail time
is snapped half a step before a grid time, see scenario.faults.fail_time_parameter), else the
commanded torque plus ``bias`` (exactly the command when the bias is zero).
"""


def applied(u, t: float, fail_time: float, stuck, bias):
    """The body torque the actuators apply over a step starting at t (a 3-tuple)."""
    if t >= fail_time:
        return (stuck[0], stuck[1], stuck[2])
    if bias[0] or bias[1] or bias[2]:
        return (u[0] + bias[0], u[1] + bias[1], u[2] + bias[2])
    return (u[0], u[1], u[2])
