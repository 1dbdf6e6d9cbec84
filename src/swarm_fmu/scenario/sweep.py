"""The `sweep` section: a grid and/or Monte Carlo dispersion over a scenario.

Placeholder until the sweep feature lands: a scenario with a `sweep` section is refused.
"""
from .fields import Field


def build_sweep(ck, root: Field):
    """Parse `sweep`; None when absent."""
    f = root.child("sweep")
    if f is None or f.value is None:
        return None
    ck.add(f, "sweeps are not supported yet")
    return None
