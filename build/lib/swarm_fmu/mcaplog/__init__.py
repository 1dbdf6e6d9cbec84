"""MCAP logging of swarm-fmu runs: McapRecorder (writer) and read_mcap & co. (reader).

``McapRecorder`` needs only mcap and orjson, and loads them on first use (a run whose log is
written in a process of its own never loads them here: background.py); the readers need pandas
and load it on first use. Format: docs/mcap-format.md.
"""
from .links import LinkColumns

__all__ = ["McapRecorder", "LinkColumns", "read_mcap", "read_metadata", "read_attachment"]


def __getattr__(name):
    if name == "McapRecorder":
        from .writer import McapRecorder
        return McapRecorder
    if name in ("read_mcap", "read_metadata", "read_attachment"):
        from . import reader
        return getattr(reader, name)
    raise AttributeError(name)
