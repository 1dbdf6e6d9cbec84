"""MCAP logging of swarm-fmu runs: McapRecorder (writer) and read_mcap & co. (reader).

``McapRecorder`` needs only mcap and orjson; the readers need pandas and load it on first use.
Format: docs/mcap-format.md.
"""
from .writer import LinkColumns, McapRecorder

__all__ = ["McapRecorder", "LinkColumns", "read_mcap", "read_metadata", "read_attachment"]


def __getattr__(name):
    if name in ("read_mcap", "read_metadata", "read_attachment"):
        from . import reader
        return getattr(reader, name)
    raise AttributeError(name)
