"""The delay/topology network block and what it is made from.

- ``block``: :class:`Network`, per-link delay lines and switching weights, stepped by the master;
- ``checks``: a Network's arguments checked, every problem at once;
- ``faults``: :class:`LinkFaults`, packet loss, jitter, drop-outs and silent senders folded in;
- ``link_stats``: what the warnings say of the links' tables (clamped delays, dT/dt >= 1), block by block;
- ``link_views``: each step's link columns for the log (arrays, values, bytes), and the warnings;
- ``make``: a scenario's links evaluated on the time grid, once, into a ready :class:`Network`;
- ``tables``: the same evaluation as a file (the network FMU of the SSP export loads it).
"""
from .block import Network
from .faults import LinkFaults

__all__ = ["Network", "LinkFaults"]
