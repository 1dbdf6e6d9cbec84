"""The values a parsed scenario is made of: dicts and lists that know where they and their
keys and items are in the file (:class:`PosDict`, :class:`PosList`, :class:`Pos`), the
:data:`BAD` marker of a value already reported as invalid, :class:`Implicit` strings (YAML 1.1
values a reader would not take for what PyYAML makes of them), and :func:`plain` to turn them
back into plain dicts and lists. yaml_lines.parse_yaml makes them; the checks read them."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Pos:
    """A 1-based position in a file (``--set`` for command-line overrides)."""

    file: str
    line: int
    column: int


class PosDict(dict):
    """A dict that knows where it is (``pos``) and where each key is (``key_pos``)."""

    def __init__(self, pos: Pos, *args, key_pos: dict | None = None):
        super().__init__(*args)
        self.pos = pos
        self.key_pos: dict[str, Pos] = dict(key_pos or {})


class PosList(list):
    """A list that knows where it is (``pos``) and where each item is (``item_pos``)."""

    def __init__(self, pos: Pos, items=(), item_pos=()):
        super().__init__(items)
        self.pos = pos
        self.item_pos: list[Pos] = list(item_pos)


class _Bad:
    """Marker for a value that was already reported as invalid."""

    def __repr__(self):
        return "<invalid>"


BAD = _Bad()


class Implicit(str):
    """A plain YAML 1.1 scalar that PyYAML would read as a date, a timestamp, a base-60 or an
    octal number: kept as its text (a string where a string is wanted), refused where a
    number or an expression is expected (``t_end: 2001-12-14`` is not 1975 s)."""

    kind: str = "a YAML 1.1 value"

    def __new__(cls, text: str, kind: str):
        self = super().__new__(cls, text)
        self.kind = kind
        return self

    def __reduce__(self):
        return (Implicit, (str(self), self.kind))


def plain(value):
    """A deep copy of ``value`` with plain dicts/lists (e.g. for ``yaml.safe_dump``)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    if isinstance(value, Implicit):
        return str(value)
    return None if value is BAD else value
