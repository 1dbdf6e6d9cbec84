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
* alias bombs are refused: the number of nodes visited *after alias
  expansion* is capped (:data:`MAX_NODES`), as is the nesting depth;
* duplicate keys are problems (PyYAML would silently keep the last one).

Invalid values become the :data:`BAD` marker so that later checks can skip
them without reporting the same value twice.
"""
from __future__ import annotations

from dataclasses import dataclass

import yaml
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from .errors import Problem

MAX_BYTES = 1 << 20      #: largest accepted file, bytes
MAX_NODES = 100_000      #: most nodes after alias expansion
MAX_DEPTH = 64           #: deepest nesting of mappings/sequences

_Y = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_Y + k for k in ("str", "int", "float", "bool", "null", "timestamp")}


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


class _TooBig(Exception):
    pass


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


def plain(value):
    """A deep copy of ``value`` with plain dicts/lists (e.g. for ``yaml.safe_dump``)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [plain(v) for v in value]
    return None if value is BAD else value


class _Converter:
    def __init__(self, file: str, loader, line0: int, col0: int, max_nodes: int):
        self.file, self.loader, self.line0, self.col0 = file, loader, line0, col0
        self.max_nodes, self.count = max_nodes, 0
        self.problems: list[Problem] = []

    def pos(self, node) -> Pos:
        m = node.start_mark
        return Pos(self.file, self.line0 + m.line + 1, (self.col0 if m.line == 0 else 0) + m.column + 1)

    def problem(self, node, message: str, path: str = "") -> None:
        p = self.pos(node)
        self.problems.append(Problem(p.file, p.line, p.column, path, message))

    def convert(self, node, depth: int, path: str = ""):
        self.count += 1
        if self.count > self.max_nodes:
            raise _TooBig
        if depth > MAX_DEPTH:
            self.problem(node, f"nesting is too deep (more than {MAX_DEPTH} levels)", path)
            return BAD
        if isinstance(node, ScalarNode):
            return self.scalar(node, path)
        if isinstance(node, SequenceNode):
            if node.tag != _Y + "seq":
                return self.bad_tag(node, path)
            out = PosList(self.pos(node))
            for k, item in enumerate(node.value):
                out.append(self.convert(item, depth + 1, f"{path}.{k}" if path else str(k)))
                out.item_pos.append(self.pos(item))
            return out
        if isinstance(node, MappingNode):
            return self.mapping(node, depth, path)
        return self.bad_tag(node, path)  # pragma: no cover - composer yields only these

    def mapping(self, node: MappingNode, depth: int, path: str):
        if node.tag != _Y + "map":
            return self.bad_tag(node, path)
        out = PosDict(self.pos(node))
        for knode, vnode in node.value:
            self.count += 1
            if knode.tag == _Y + "merge":
                self.problem(knode, "YAML merge keys (<<) are not supported; use `extends` instead", path)
                continue
            if not isinstance(knode, ScalarNode) or knode.tag not in _SCALAR_TAGS:
                self.problem(knode, "mapping keys must be plain strings", path)
                continue
            key = knode.value
            sub = f"{path}.{key}" if path else key
            if key in out:
                first = out.key_pos[key]
                self.problem(knode, f"duplicate key {key!r} (first given at line {first.line})", sub)
                continue
            out[key] = self.convert(vnode, depth + 1, sub)
            out.key_pos[key] = self.pos(knode)
        return out

    def scalar(self, node: ScalarNode, path: str):
        tag = node.tag
        if tag not in _SCALAR_TAGS:
            return self.bad_tag(node, path)
        if tag in (_Y + "str", _Y + "timestamp"):
            return node.value
        if tag == _Y + "null":
            return None
        try:
            return self.loader.construct_object(node, deep=True)
        except Exception:  # noqa: BLE001 - e.g. `!!int abc`
            self.problem(node, f"{node.value!r} is not a valid {_show_tag(tag)}", path)
            return BAD

    def bad_tag(self, node, path: str):
        self.problem(node, f"YAML tag {_show_tag(node.tag)} is not allowed (only plain mappings,"
                           " lists, strings, numbers, booleans and null)", path)
        return BAD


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
        node = loader.get_single_node()
        return (None if node is None else conv.convert(node, 0, path)), conv.problems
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
    except _TooBig:
        return None, [Problem(file, line0 + 1, col0 + 1, "",
                              f"document too large: more than {max_nodes} nodes after alias"
                              " expansion (an alias bomb?)")]
    except RecursionError:
        return None, [Problem(file, line0 + 1, col0 + 1, "", "YAML nesting is too deep")]
    finally:
        if loader is not None:
            loader.dispose()
