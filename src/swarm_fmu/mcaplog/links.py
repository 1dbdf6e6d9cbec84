"""What the simulating process hands the MCAP writer, importable without the writer (which may
be in a process of its own: background.py): LinkColumns, a step's links as columns, and the
size of a flat satellite state."""
from typing import NamedTuple

STATE_FLOATS = 22          #: a /sat/<name>/state message's floats, flat (McapRecorder.write_step)


class LinkColumns(NamedTuple):
    """write_step's links as columns over the recorder's links (sequences or numpy arrays)."""
    delay_s: object
    weight: object
    active: object
    clamped: object
    lost: object
    held: object
