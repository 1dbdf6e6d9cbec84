"""What the simulating process hands the MCAP writer, importable without the writer (which may
be in a process of its own: background.py): LinkColumns, a step's links as columns, the size
of a flat satellite state, and the checks of the log's names, metadata and attachments."""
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


def check_names(satellites, links):
    sats = tuple(satellites)
    problems = []
    if not sats:
        problems.append("satellites: at least one satellite is needed")
    for name in sats:
        if not isinstance(name, str) or not name or "/" in name:
            problems.append(f"satellite name {name!r}: must be a non-empty string without '/'")
        elif name in ("world", "reference"):
            problems.append(f"satellite name {name!r}: reserved for a /tf frame")
    if len(set(sats)) != len(sats):
        problems.append(f"satellite names must be unique: {list(sats)}")
    lks = tuple((a, b) for a, b in links)
    for a, b in lks:
        if a not in sats or b not in sats or a == b:
            problems.append(f"link {a!r} -> {b!r}: both ends must be distinct known satellites")
    if len(set(lks)) != len(lks):
        problems.append("links must be unique")
    if problems:
        raise ValueError("McapRecorder: " + "; ".join(problems))
    return sats, lks
