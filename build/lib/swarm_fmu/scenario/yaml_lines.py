"""Safe YAML parsing that remembers where every key and list item came from.

:func:`parse_yaml` composes the document with a safe loader
(:class:`SafeLineLoader`, a :class:`yaml.SafeLoader` subclass, or its libyaml twin
``FastSafeLineLoader`` when PyYAML has libyaml) and converts the node tree itself,
so that

* every mapping becomes a :class:`PosDict` (``key_pos[key]`` = where the key is)
  and every sequence a :class:`PosList` (``item_pos[k]`` = where item k is);
* only plain YAML values are accepted: mappings, sequences, strings, numbers,
  booleans and null. Any other tag (``!!python/...``, ``!!binary``, ``!custom``,
  merge keys ``<<``) is a problem, never constructed;
* nothing is composed by PyYAML or libyaml: the parser's events are consumed one by
  one (no recursion, so no crash on deep nesting), and parsing stops at the first
  collection nested deeper than :data:`MAX_DEPTH`, before the parser has read further;
* alias bombs are refused before anything is copied: the size of every anchored value
  (nodes, characters, nesting) is known when it is aliased, so the document's size
  *after alias expansion* is checked arithmetically (:data:`MAX_NODES`,
  :data:`MAX_EXPANDED_CHARS`);
* duplicate keys are problems (PyYAML would silently keep the last one);
* YAML 1.1 values that are neither numbers, strings, booleans nor null as a reader would
  expect (dates and timestamps such as ``2001-12-14``, base-60 numbers ``1:30``, octal
  ``010``) become :class:`Implicit` strings, refused wherever a number or an expression is
  expected.

Invalid values become the :data:`BAD` marker so that later checks can skip
them without reporting the same value twice.
"""
from __future__ import annotations

import re

import yaml
from yaml.events import (AliasEvent, CollectionEndEvent, MappingStartEvent, ScalarEvent,
                         SequenceStartEvent, StreamEndEvent)
from yaml.nodes import ScalarNode

from .errors import Problem, show
from .positioned import BAD, Implicit, Pos, PosDict, PosList, plain

__all__ = ["parse_yaml", "SafeLineLoader", "MAX_BYTES", "MAX_NODES", "MAX_DEPTH", "MAX_EXPANDED_CHARS",
           # what parse_yaml's values are made of (positioned.py), here too for its callers
           "BAD", "Implicit", "Pos", "PosDict", "PosList", "plain"]

MAX_BYTES = 1 << 20      #: largest accepted file, bytes
MAX_NODES = 100_000      #: most nodes after alias expansion
MAX_DEPTH = 64           #: deepest nesting of mappings/sequences
MAX_EXPANDED_CHARS = 8 << 20  #: most characters in scalars after alias expansion

_Y = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_Y + k for k in ("str", "int", "float", "bool", "null", "timestamp")}


class _TooBig(Exception):
    pass


class _Fatal(Exception):
    """Parsing stops here; ``problem`` says why."""

    def __init__(self, problem: Problem):
        self.problem = problem


class SafeLineLoader(yaml.SafeLoader):
    """The safe loader; used here only to scan, parse and compose nodes, and to
    construct the standard scalar types."""


if getattr(yaml, "__with_libyaml__", False):
    class FastSafeLineLoader(yaml.CSafeLoader):
        """The same, with libyaml's parser (about 10x faster); used when available."""
    LOADER = FastSafeLineLoader
else:  # pragma: no cover - PyYAML built without libyaml
    LOADER = SafeLineLoader


def _show_tag(tag: str) -> str:
    return "!!" + tag[len(_Y):] if tag.startswith(_Y) else tag


def _copy(value):
    """A copy of a converted value (for an alias: later edits of one copy leave the others)."""
    if isinstance(value, PosDict):
        return PosDict(value.pos, {k: _copy(v) for k, v in value.items()}, key_pos=value.key_pos)
    if isinstance(value, PosList):
        return PosList(value.pos, [_copy(v) for v in value], value.item_pos)
    return value


_SEXAGESIMAL = re.compile(r"[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?")
_OCTAL = re.compile(r"[-+]?0[0-7_]+")
_DATE = re.compile(r"[0-9]{4}-[0-9]{1,2}-[0-9]{1,2}")
_OPEN = object()        # an anchor whose value is still being read
_SKIP = object()        # a mapping entry whose value is dropped (its key was refused)


class _Frame:
    """A mapping or sequence being read."""

    __slots__ = ("is_map", "out", "mark", "path", "depth", "skip", "anchor", "nodes0", "chars0",
                 "height", "count", "key", "want_key", "is_key")

    def __init__(self, is_map, out, mark, path, depth, skip, anchor, nodes0, chars0, is_key):
        self.is_map, self.out, self.mark, self.path, self.depth = is_map, out, mark, path, depth
        self.skip, self.anchor, self.nodes0, self.chars0, self.is_key = skip, anchor, nodes0, chars0, is_key
        self.height, self.count, self.key, self.want_key = 0, 0, None, True


class _Converter:
    """Builds PosDict/PosList values from the parser's events, without recursion, checking
    depth, node count and size as it goes (aliases: from the anchored value's known size)."""

    def __init__(self, file: str, loader, line0: int, col0: int, max_nodes: int):
        self.file, self.loader, self.line0, self.col0 = file, loader, line0, col0
        self.max_nodes, self.nodes, self.chars = max_nodes, 0, 0
        self.anchors: dict = {}
        self.problems: list[Problem] = []

    def pos(self, mark) -> Pos:
        return Pos(self.file, self.line0 + mark.line + 1, (self.col0 if mark.line == 0 else 0) + mark.column + 1)

    def problem(self, mark, message: str, path: str = "") -> None:
        p = self.pos(mark)
        self.problems.append(Problem(p.file, p.line, p.column, path, message))

    def fatal(self, mark, message: str, path: str = ""):
        p = self.pos(mark)
        return _Fatal(Problem(p.file, p.line, p.column, path, message))

    def grow(self, nodes: int, chars: int, mark=None, path: str = "") -> None:
        self.nodes += nodes
        self.chars += chars
        what = (f"more than {self.max_nodes} nodes" if self.nodes > self.max_nodes else
                f"more than {MAX_EXPANDED_CHARS} characters" if self.chars > MAX_EXPANDED_CHARS else None)
        if what is not None:   # located where the limit was crossed
            raise self.fatal(mark, f"document too large: {what} after alias expansion (an alias bomb?)",
                             path) if mark is not None else _TooBig(what)

    # --- the document -----------------------------------------------------------------
    def document(self, path: str):
        ld = self.loader
        ld.get_event()                               # StreamStart
        if ld.check_event(StreamEndEvent):
            return None
        ld.get_event()                               # DocumentStart
        value = self.node(path)
        ld.get_event()                               # DocumentEnd
        if not ld.check_event(StreamEndEvent):
            ev = ld.get_event()
            raise self.fatal(ev.start_mark, "YAML syntax error: expected a single document in the"
                                            " stream but found another document")
        return value

    @staticmethod
    def context(top: _Frame | None, path: str):
        """(depth, path, skip, is_key) of the next node under ``top``."""
        if top is None:
            return 0, path, False, False
        if not top.is_map:
            return top.depth + 1, f"{top.path}.{top.count}" if top.path else str(top.count), top.skip, False
        if top.want_key:
            return top.depth + 1, top.path, True, True
        return top.depth + 1, top.key[2], top.skip or top.key[0] is _SKIP, False

    def node(self, path: str):
        ld, stack = self.loader, []
        while True:
            ev = ld.get_event()
            top = stack[-1] if stack else None
            if isinstance(ev, CollectionEndEvent):
                fr = stack.pop()
                value = BAD if fr.skip else fr.out
                info = (self.nodes - fr.nodes0, self.chars - fr.chars0, fr.height + 1)
                if fr.anchor is not None:
                    self.anchors[fr.anchor] = (value, info)
                done = (value, fr.mark, info, None if not fr.is_key else "collection")
                top = stack[-1] if stack else None
            elif isinstance(ev, (SequenceStartEvent, MappingStartEvent)):
                stack.append(self.start(ev, top, path))
                continue
            elif isinstance(ev, AliasEvent):
                done = self.alias(ev, top, path)
            elif isinstance(ev, ScalarEvent):
                done = self.scalar(ev, top, path)
            else:  # pragma: no cover - the parser yields nodes only here
                raise self.fatal(ev.start_mark, f"YAML syntax error: unexpected {type(ev).__name__}")
            if top is None:
                return done[0]
            self.deliver(top, done)

    def start(self, ev, top, path) -> _Frame:
        depth, path, skip, is_key = self.context(top, path)
        self.grow(1, 0, ev.start_mark, path)
        if depth > MAX_DEPTH:   # stop reading here: the parser never sees the rest
            raise self.fatal(ev.start_mark, f"nesting is too deep (more than {MAX_DEPTH} levels)", path)
        is_map = isinstance(ev, MappingStartEvent)
        want = _Y + ("map" if is_map else "seq")
        tag = want if ev.tag in (None, "!") else ev.tag
        bad = tag != want
        if bad and not skip:
            self.problem(ev.start_mark, self.bad_tag_message(tag), path)
        self.anchor_open(ev)
        skip = skip or bad
        out = None if skip else (PosDict if is_map else PosList)(self.pos(ev.start_mark))
        return _Frame(is_map, out, ev.start_mark, path, depth, skip, ev.anchor, self.nodes - 1, self.chars, is_key)

    def anchor_open(self, ev) -> None:
        if ev.anchor is None:
            return
        if ev.anchor in self.anchors:
            raise self.fatal(ev.start_mark, f"YAML syntax error: found duplicate anchor {show(ev.anchor)}")
        self.anchors[ev.anchor] = _OPEN

    def alias(self, ev, top, path):
        depth, path, skip, is_key = self.context(top, path)
        a = self.anchors.get(ev.anchor)
        if a is None:
            raise self.fatal(ev.start_mark, f"YAML syntax error: found undefined alias {show(ev.anchor)}")
        if a is _OPEN:
            self.grow(1, 0)
            if not skip:
                self.problem(ev.start_mark, f"alias *{ev.anchor} is inside the value it names"
                                            " (a recursive alias)", path)
            return BAD, ev.start_mark, (1, 0, 0), "alias" if is_key else None
        value, info = a
        self.grow(info[0], info[1], ev.start_mark, path)   # checked before anything is copied
        if is_key:
            return BAD, ev.start_mark, info, "alias"
        if skip or value is BAD:
            value = BAD
        elif depth + info[2] - 1 > MAX_DEPTH:
            self.problem(ev.start_mark, f"nesting is too deep (more than {MAX_DEPTH} levels,"
                                        f" through alias *{ev.anchor})", path)
            value = BAD
        else:
            value = _copy(value)
        return value, ev.start_mark, info, None

    def scalar(self, ev, top, path):
        depth, path, skip, is_key = self.context(top, path)
        self.grow(1, len(ev.value), ev.start_mark, path)
        info = (1, len(ev.value), 0)
        if is_key:
            done = (ev, ev.start_mark, info, "scalar")
        elif skip:
            done = (BAD, ev.start_mark, info, None)
        elif depth > MAX_DEPTH:
            self.problem(ev.start_mark, f"nesting is too deep (more than {MAX_DEPTH} levels)", path)
            done = (BAD, ev.start_mark, info, None)
        else:
            done = (self.value(ev, path), ev.start_mark, info, None)
        if ev.anchor is not None:
            self.anchor_open(ev)
            self.anchors[ev.anchor] = (BAD if is_key else done[0], info)
        return done

    def tag_of(self, ev) -> str:
        if ev.tag in (None, "!"):
            return self.loader.resolve(ScalarNode, ev.value, ev.implicit)
        return ev.tag

    def value(self, ev, path: str):
        tag, text = self.tag_of(ev), ev.value
        implicit = ev.tag in (None, "!") and ev.implicit[0]
        if tag not in _SCALAR_TAGS:
            self.problem(ev.start_mark, self.bad_tag_message(tag), path)
            return BAD
        if tag == _Y + "str":
            return text
        if tag == _Y + "null":
            return None
        if tag == _Y + "timestamp":
            return Implicit(text, "a YAML date" if _DATE.fullmatch(text.strip()) else "a YAML timestamp")
        if implicit and tag in (_Y + "int", _Y + "float") and _SEXAGESIMAL.fullmatch(text):
            return Implicit(text, "a YAML 1.1 base-60 number")
        if implicit and tag == _Y + "int" and _OCTAL.fullmatch(text):
            return Implicit(text, "a YAML 1.1 octal number")
        node = ScalarNode(tag, text, ev.start_mark, ev.end_mark, ev.style)
        try:
            return self.loader.yaml_constructors[tag](self.loader, node)
        except Exception:  # noqa: BLE001 - e.g. `!!int abc`, or an int of 10,000 digits
            self.problem(ev.start_mark, f"{show(text)} is not a valid {_show_tag(tag)}", path)
            return BAD

    def deliver(self, top: _Frame, done) -> None:
        value, mark, info, key_kind = done
        top.height = max(top.height, info[2])
        if not top.is_map:
            if not top.skip:
                top.out.append(value)
                top.out.item_pos.append(self.pos(mark))
            top.count += 1
            return
        if top.want_key:
            top.want_key = False
            top.key = self.key(top, value, mark, key_kind)
            return
        top.want_key = True
        if not top.skip and top.key[0] is not _SKIP:
            key, kpos, _ = top.key
            top.out[key] = value
            top.out.key_pos[key] = kpos
        top.key = None

    def key(self, top: _Frame, ev, mark, kind):
        """The key entry (key, pos, path); key is _SKIP after reporting why the entry is dropped."""
        quiet, skip = top.skip, (_SKIP, None, top.path)
        if kind != "scalar":
            if not quiet:
                self.problem(mark, "mapping keys must be plain strings", top.path)
            return skip
        tag = self.tag_of(ev)
        if tag == _Y + "merge":
            if not quiet:
                self.problem(mark, "YAML merge keys (<<) are not supported; use `extends` instead", top.path)
            return skip
        if tag not in _SCALAR_TAGS:
            if not quiet:
                self.problem(mark, "mapping keys must be plain strings", top.path)
            return skip
        key = ev.value
        sub = f"{top.path}.{key}" if top.path else key
        if not quiet and key in top.out:
            first = top.out.key_pos[key]
            self.problem(mark, f"duplicate key {show(key)} (first given at line {first.line})", sub)
            return _SKIP, None, sub
        return key, self.pos(mark), sub

    @staticmethod
    def bad_tag_message(tag: str) -> str:
        return (f"YAML tag {show(_show_tag(tag))[1:-1]} is not allowed (only plain mappings,"
                " lists, strings, numbers, booleans and null)")

def parse_yaml(text: str, file: str, *, line0: int = 0, col0: int = 0,
               max_nodes: int = MAX_NODES, path: str = ""):
    """Parse one YAML document safely. Returns ``(value, problems)``.

    ``value`` is None for an empty document or on a fatal problem. ``line0`` and
    ``col0`` shift reported positions (for text embedded elsewhere, e.g. ``--set``);
    ``path`` prefixes reported key paths.
    """
    if len(text) > MAX_BYTES:
        return None, [Problem(file, line0 + 1, col0 + 1, "",
                              f"too large ({len(text)} characters; at most {MAX_BYTES})")]
    loader = None
    try:
        loader = LOADER(text)  # the reader checks characters here
        conv = _Converter(file, loader, line0, col0, max_nodes)
        value = conv.document(path)
        return value, conv.problems
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = " ".join(x for x in (exc.context, exc.problem) if x) or "invalid YAML"
        line, col = (mark.line, mark.column) if mark is not None else (0, 0)
        if line > text.count("\n"):  # libyaml may point past the end of unterminated text
            line, col = text.count("\n"), len(text) - (text.rfind("\n") + 1)
        return None, [Problem(file, line0 + line + 1, (col0 if line == 0 else 0) + col + 1, "",
                              f"YAML syntax error: {what}")]
    except yaml.YAMLError as exc:  # e.g. ReaderError: a character YAML does not allow
        at = getattr(exc, "position", None)
        line = text.count("\n", 0, at) if isinstance(at, int) else 0
        col = (at - (text.rfind("\n", 0, at) + 1)) if isinstance(at, int) else 0
        return None, [Problem(file, line0 + line + 1, (col0 if line == 0 else 0) + col + 1, "",
                              f"YAML error: {exc}".replace("\n", " "))]
    except _TooBig as exc:
        return None, [Problem(file, line0 + 1, col0 + 1, "",
                              f"document too large: {exc} after alias expansion (an alias bomb?)")]
    except _Fatal as exc:
        return None, conv.problems + [exc.problem]
    except RecursionError:
        return None, [Problem(file, line0 + 1, col0 + 1, "", "YAML nesting is too deep")]
    finally:
        if loader is not None:
            loader.dispose()
