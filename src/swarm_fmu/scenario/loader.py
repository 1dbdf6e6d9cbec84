"""Load a scenario file: read, ``extends``, ``--set`` overrides, validation.

>>> sc = load_scenario("scenarios/paper.yaml", ["simulation.t_end=20"])  # doctest: +SKIP

For bad input the loader raises :class:`~.errors.ScenarioError` and nothing
else, listing every problem found (file:line:col: key.path: message).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import yaml

from .errors import Problem, ScenarioError
from .fields import Field
from .merge import apply_override, deep_merge
from .model import Scenario
from .validate import build_scenario
from .yaml_lines import BAD, MAX_BYTES, Pos, PosDict, parse_yaml, plain

MAX_EXTENDS = 16  #: longest chain of `extends`


def _read(path: Path, shown: str, where: Pos | None, key_path: str) -> tuple[str | None, list[Problem]]:
    at = where or Pos(shown, 1, 1)

    def fail(message):
        return None, [Problem(at.file, at.line, at.column, key_path, message)]

    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        return fail(f"cannot read {shown}: {exc.strerror or exc}")
    if len(data) > MAX_BYTES:
        return fail(f"{shown} is larger than {MAX_BYTES} bytes")
    try:
        return data.decode("utf-8-sig"), []
    except UnicodeDecodeError as exc:
        return fail(f"{shown} is not UTF-8 text (byte {exc.start})")


def _load_doc(path: Path, shown: str, chain: tuple, where: Pos | None = None):
    """``(document, text, problems)`` for ``path`` with its ``extends`` chain merged in."""
    text, problems = _read(path, shown, where, "extends" if where else "")
    if text is None:
        return None, None, problems
    doc, problems = parse_yaml(text, shown)
    if doc is None or doc is BAD or not isinstance(doc, PosDict):
        if not problems:
            got = "an empty file" if doc is None else "not a mapping"
            problems = [Problem(shown, 1, 1, "", f"{shown} is {got}", "a YAML mapping (key: value lines)")]
        return None, text, problems
    if "extends" not in doc:
        return doc, text, problems
    ext, pos = doc.pop("extends"), doc.key_pos.pop("extends")
    if ext is None:
        return doc, text, problems
    if not isinstance(ext, str) or not ext.strip():
        return None, text, problems + [Problem(pos.file, pos.line, pos.column, "extends",
                                               "expected a file name", "a path relative to this file")]
    base = path.parent / ext
    real = os.path.realpath(base)
    if real in chain:
        cycle = " -> ".join([*(os.path.basename(c) for c in chain), os.path.basename(real)])
        return None, text, problems + [Problem(pos.file, pos.line, pos.column, "extends",
                                               f"extends cycle: {cycle}")]
    if len(chain) >= MAX_EXTENDS:
        return None, text, problems + [Problem(pos.file, pos.line, pos.column, "extends",
                                               f"more than {MAX_EXTENDS} levels of extends")]
    shown_base = os.path.join(os.path.dirname(shown), ext) if not os.path.isabs(ext) else ext
    base_doc, _, base_problems = _load_doc(base, os.path.normpath(shown_base), chain + (real,), pos)
    if base_doc is None:
        return None, text, problems + base_problems
    return deep_merge(base_doc, doc), text, problems + base_problems


def _effective_text(doc) -> str:
    try:
        dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
        return yaml.dump(plain(doc), Dumper=dumper, sort_keys=False, allow_unicode=True,
                         default_flow_style=None)
    except yaml.YAMLError:  # pragma: no cover - plain() yields dumpable values only
        return ""


def _load(path, overrides: Iterable[str]) -> Scenario:
    path = Path(os.fspath(path))
    shown = str(path)
    if isinstance(overrides, str):
        overrides = [overrides]
    overrides = list(overrides)
    doc, text, problems = _load_doc(path, shown, (os.path.realpath(path),))
    if doc is None:
        raise ScenarioError(problems)
    for n, ov in enumerate(overrides, start=1):
        problems += apply_override(doc, ov, n)
    root = Field(doc, Pos(shown, 1, 1), "")
    try:
        scenario = build_scenario(doc, root, source_path=os.path.abspath(path), source_text=text,
                                  overrides=tuple(overrides), effective_text=_effective_text(doc))
    except ScenarioError as exc:
        problems += exc.problems
        if not problems:  # pragma: no cover - a validation gap, but never a silent failure
            problems = [Problem(shown, 1, 1, "", "the scenario is invalid (no details found)")]
        raise ScenarioError(problems) from None
    if problems:
        raise ScenarioError(problems)
    return scenario


def load_scenario(path, overrides: Iterable[str] = ()) -> Scenario:
    """Load, merge, override and validate the scenario at ``path``.

    ``overrides`` are ``PATH=VALUE`` strings (the CLI's ``--set``), applied in
    order after ``extends`` merging; VALUE is read as a YAML value. Returns a
    :class:`~.model.Scenario`; raises :class:`~.errors.ScenarioError` listing
    every problem, and never any other exception for bad input.
    """
    try:
        return _load(path, overrides)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - a bug must still surface as a located problem
        raise ScenarioError([Problem(str(path), 1, 1, "", "internal error while loading the scenario:"
                                     f" {type(exc).__name__}: {exc}")]) from exc


def load_or_report(path, overrides: Iterable[str], prog: str, stream=None) -> Scenario | None:
    """For command-line tools: the scenario, with its warnings printed; or None after printing
    every problem (one per line) and a closing line saying nothing was done."""
    import sys
    stream = stream or sys.stderr
    try:
        scenario = load_scenario(path, overrides)
    except ScenarioError as e:
        for p in e.problems:
            print(p, file=stream)
        print(f"{prog}: {len(e.problems)} problem(s) in the scenario; nothing was run or written.", file=stream)
        return None
    for w in scenario.warnings:
        print(f"warning: {w}", file=stream)
    return scenario
