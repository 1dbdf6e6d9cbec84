"""Load a scenario file: read, ``extends``, ``--set`` overrides, validation.

>>> sc = load_scenario("scenarios/paper.yaml", ["simulation.t_end=20"])  # doctest: +SKIP

For bad input the loader raises :class:`~.errors.ScenarioError` and nothing
else, listing every problem found (file:line:col: key.path: message).
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Iterable

import yaml

from .errors import Problem, ScenarioError
from .fields import Field
from .merge import apply_override, deep_merge
from .model import Scenario
from .validate import build_scenario
from .positioned import BAD, Pos, PosDict, plain
from .yaml_lines import MAX_BYTES, parse_yaml

MAX_EXTENDS = 16  #: longest chain of `extends`


def _utf8_error_at(data: bytes, start: int) -> tuple[int, int]:
    """1-based (line, column in characters) of the byte ``start`` of ``data``."""
    line_start = data.rfind(b"\n", 0, start) + 1
    column = len(data[line_start:start].decode("utf-8", "replace"))
    if data.startswith(b"\xef\xbb\xbf") and line_start == 0:
        column -= 1                     # the BOM is not a column
    return data.count(b"\n", 0, start) + 1, column + 1


def _read(path: Path, shown: str) -> tuple[str | None, Problem | None]:
    """The text of ``path``, or None and the problem (located in ``path`` where it has a place)."""
    def fail(message, line=1, column=1):
        return None, Problem(shown, line, column, "", message)

    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        return fail(f"cannot read {shown}: {exc.strerror or exc}")
    if len(data) > MAX_BYTES:
        return fail(f"{shown} is larger than {MAX_BYTES} bytes")
    try:
        return data.decode("utf-8-sig"), None
    except UnicodeDecodeError as exc:
        line, column = _utf8_error_at(data, exc.start)
        return fail(f"{shown} is not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line},"
                    f" column {column})", line, column)


def _not_a_scenario(doc) -> str | None:
    """Why a parsed ``extends`` target is not a scenario at all (None if it may be one)."""
    if doc is None:
        return "it is empty"
    if not isinstance(doc, PosDict):
        return "it is not a YAML mapping"
    from .model import TOP_KEYS
    if doc and not any(k in TOP_KEYS for k in doc):
        return "none of its keys is a scenario key"
    return None


def _load_doc(path: Path, shown: str, chain: tuple, where: Pos | None = None, read: list | None = None):
    """``(document, text, problems)`` for ``path`` with its ``extends`` chain merged in.

    ``where`` is the `extends` line that named ``path`` (None for the file given). A target
    that cannot be read or is not a scenario at all (e.g. /etc/passwd) is reported there, in
    one problem that says why and where in the target, without echoing the target's text.
    ``read``: if given, the realpath of every file read is appended to it.
    """
    text, failure = _read(path, shown)
    if read is not None and failure is None:
        read.append(os.path.realpath(path))

    def at_extends(why):
        return None, None, [Problem(where.file, where.line, where.column, "extends",
                                    f"{shown} is not a scenario: {why}",
                                    "a scenario file (a YAML mapping of scenario keys)")]

    if failure is not None:
        if where is None:
            return None, None, [failure]
        if failure.message.startswith("cannot read"):
            return None, None, [Problem(where.file, where.line, where.column, "extends", failure.message)]
        return at_extends(failure.message.replace(f"{shown} is ", "it is ", 1))
    doc, problems = parse_yaml(text, shown)
    if where is not None:
        fatal = doc is None and problems
        why = _not_a_scenario(doc) if not fatal else None
        if fatal or why:
            if fatal:   # messages of the YAML layer quote no text of the file
                p = problems[-1]
                why = f"at {p.file}:{p.line}:{p.column}: {p.message}"
            return at_extends(why)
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
    base_doc, _, base_problems = _load_doc(base, os.path.normpath(shown_base), chain + (real,), pos, read)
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
    read = []
    doc, text, problems = _load_doc(path, shown, (os.path.realpath(path),), read=read)
    if doc is None:
        raise ScenarioError(problems)
    for n, ov in enumerate(overrides, start=1):
        problems += apply_override(doc, ov, n)
    root = Field(doc, Pos(shown, 1, 1), "")
    try:
        scenario = build_scenario(doc, root, source_path=os.path.abspath(path), source_text=text,
                                  overrides=tuple(overrides))
    except ScenarioError as exc:
        problems += exc.problems
        if not problems:  # pragma: no cover - a validation gap, but never a silent failure
            problems = [Problem(shown, 1, 1, "", "the scenario is invalid (no details found)")]
        raise ScenarioError(problems) from None
    if problems:
        raise ScenarioError(problems)
    # only now, for a valid document (whose size after alias expansion was checked)
    return dataclasses.replace(scenario, effective_text=_effective_text(doc), input_files=tuple(read))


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
    except (MemoryError, RecursionError) as exc:  # a limit this loader lacks: say so, not "internal error"
        what = "memory" if isinstance(exc, MemoryError) else "stack"
        raise ScenarioError([Problem(str(path), 1, 1, "", f"the scenario is too large to check (out of {what}"
                                     " while loading); see the limits in docs/scenario-format.md")]) from None
    except Exception as exc:  # noqa: BLE001 - a bug must still surface as a located problem
        raise ScenarioError([Problem(str(path), 1, 1, "", "internal error while loading the scenario:"
                                     f" {type(exc).__name__}: {exc}")]) from exc


def merged_text(path) -> str:
    """The file at ``path`` with its ``extends`` chain merged in, before any ``--set``, as YAML
    text: ``load_scenario(file holding it, overrides)`` then gives what ``load_scenario(path,
    overrides)`` gives, without reading ``path`` or its bases (a sweep ships it to its
    workers). Raises ScenarioError if the file or a base cannot be read or parsed."""
    path = Path(os.fspath(path))
    doc, _, problems = _load_doc(path, str(path), (os.path.realpath(path),))
    if doc is None or problems:
        raise ScenarioError(problems or [Problem(str(path), 1, 1, "", "cannot merge the scenario")])
    return _effective_text(doc)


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
