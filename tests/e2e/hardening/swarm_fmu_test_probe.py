"""SwarmTestProbe: a tiny FMU that is meant to fail (tests/hardening only; built into tmp dirs).

At the first doStep whose start time is >= `fail_time` it fails: `mode` 0 logs an error and
returns False (pythonfmu reports fmi2Discard), `mode` 1 raises (pythonfmu reports fmi2Fatal).
"""
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Integer, Real
from pythonfmu.enums import Fmi2Status


class SwarmTestProbe(Fmi2Slave):
    description = "An FMU that fails on purpose (swarm-fmu tests)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_time, self.mode, self.steps = 0.5, 0, 0
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Integer("steps", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time:
            if self.mode == 1:
                raise RuntimeError(f"probe: deliberate exception at t={current_time!r}")
            self.log(f"probe: deliberate failure at t={current_time!r}", Fmi2Status.error)
            return False
        self.steps += 1
        return True
