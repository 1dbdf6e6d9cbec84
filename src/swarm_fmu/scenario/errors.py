"""Problems found while loading a scenario, and the one exception the loader raises."""
from __future__ import annotations

from dataclasses import dataclass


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
        path = f" {self.key_path}:" if self.key_path else ""
        expected = f" (expected {self.expected})" if self.expected else ""
        return f"{self.file}:{self.line}:{self.column}:{path} {self.message}{expected}"


class ScenarioError(ValueError):
    """A scenario could not be loaded; ``problems`` lists every problem found."""

    def __init__(self, problems):
        self.problems: list[Problem] = list(problems)
        super().__init__(self.problems)

    def __str__(self) -> str:
        n = len(self.problems)
        lines = "\n".join(f"  {p}" for p in self.problems)
        return f"scenario has {n} problem{'s' if n != 1 else ''}:\n{lines}"
