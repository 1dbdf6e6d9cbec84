"""Problems found while loading a scenario, and the one exception the loader raises."""
from __future__ import annotations

from dataclasses import dataclass

MAX_SHOWN = 60           #: longest user value echoed in a message, characters
MAX_MESSAGE = 400        #: longest message printed, characters


def escape(text: str) -> str:
    """``text`` with every character that is not printable ASCII written as an escape
    (``simul\\u0430tion``): invisible and lookalike characters cannot hide in a message."""
    if text.isascii() and text.isprintable():
        return text
    out = []
    for ch in text:
        o = ord(ch)
        if 32 <= o < 127:
            out.append(ch)
        elif o < 256:
            out.append(f"\\x{o:02x}")
        elif o < 0x10000:
            out.append(f"\\u{o:04x}")
        else:
            out.append(f"\\U{o:08x}")
    return "".join(out)


def clip(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` cut to about ``limit`` characters, saying how long it was."""
    if len(text) <= limit:
        return text
    return f"{text[:max(limit - 20, 10)]}...{text[-12:]} ({len(text)} characters)"


def show(value, limit: int = MAX_SHOWN) -> str:
    """A user-supplied string for a message: quoted, escaped, and cut to ``limit`` characters
    (a 10,000-digit literal is not echoed in full)."""
    text = value if isinstance(value, str) else str(value)
    if len(text) > limit:
        return f"'{escape(text[:max(limit - 20, 10)])}...{escape(text[-12:])}' ({len(text)} characters)"
    return repr(text) if text.isascii() else "'" + escape(text).replace("'", "\\'") + "'"


def _clip(text: str) -> str:
    text = escape(text)
    if len(text) > MAX_MESSAGE:
        text = f"{text[:MAX_MESSAGE - 100]} ... {text[-80:]}"
    return text


@dataclass(frozen=True)
class Problem:
    """One finding, located at the key (or list item) it is about.

    ``file`` is the YAML file the offending value came from (``--set`` for a
    command-line override, whose ``line`` is then the override's 1-based
    number); ``line`` and ``column`` are 1-based; ``key_path`` is dotted, with
    list items addressed by name (satellites) or 0-based index (links).
    """

    file: str
    line: int
    column: int
    key_path: str
    message: str
    expected: str | None = None

    def __str__(self) -> str:
        path = f" {_clip(self.key_path)}:" if self.key_path else ""
        expected = f" (expected {_clip(self.expected)})" if self.expected else ""
        return f"{escape(self.file)}:{self.line}:{self.column}:{path} {_clip(self.message)}{expected}"


class ScenarioError(ValueError):
    """A scenario could not be loaded; ``problems`` lists every problem found."""

    def __init__(self, problems):
        self.problems: list[Problem] = list(problems)
        super().__init__(self.problems)

    def __str__(self) -> str:
        n = len(self.problems)
        lines = "\n".join(f"  {p}" for p in self.problems)
        return f"scenario has {n} problem{'s' if n != 1 else ''}:\n{lines}"
