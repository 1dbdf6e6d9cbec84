"""The `faults` section: what goes wrong during a run (link drop-outs, packet loss, actuators).

Placeholder until the faults feature lands: a scenario with a `faults` section is refused.
"""
from .fields import Field


def build_faults(ck, root: Field, sat_names, sim):
    """Parse `faults`; None when absent."""
    f = root.child("faults")
    if f is None or f.value is None:
        return None
    ck.add(f, "faults are not supported yet")
    return None
