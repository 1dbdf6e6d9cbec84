"""What the simulating process hands the MCAP writer, importable without the writer (which may
be in a process of its own: background.py): LinkColumns, a step's links as columns, the size
of a flat satellite state, and the checks of the log's metadata and attachments."""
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


def check_metadata(metadata) -> dict[str, str]:
    out = {}
    for k, v in dict(metadata or {}).items():
        if not isinstance(k, str):
            raise TypeError(f"metadata key {k!r} is not a string")
        out[k] = v if isinstance(v, str) else str(v)
    return out


def check_attachments(attachments) -> list[tuple[str, bytes, str]]:
    out = []
    for name, data, media_type in attachments or ():
        if isinstance(data, str):
            data = data.encode()
        out.append((str(name), bytes(data), str(media_type)))
    return out
