"""Layering of scenario documents: ``extends`` deep-merge and ``--set`` overrides.

Both keep the positions recorded by :mod:`.yaml_lines`, so a problem found
later points at the file (or the ``--set`` argument) the value came from.
"""
from __future__ import annotations

from .errors import Problem, show
from .positioned import BAD, Pos, PosDict, PosList
from .yaml_lines import parse_yaml

OVERRIDE_FILE = "--set"


def _named(items) -> bool:
    return isinstance(items, list) and len(items) > 0 and all(
        isinstance(x, dict) and isinstance(x.get("name"), str) for x in items)


def deep_merge(base, over):
    """``over`` merged onto ``base``.

    Mappings merge recursively; lists are replaced wholesale, except when both
    are non-empty lists of mappings that all have a string ``name`` (e.g.
    ``satellites``): those merge element-wise by name, new names appended in
    ``over``'s order. Anything else in ``over`` replaces ``base``.
    """
    if isinstance(base, PosDict) and isinstance(over, PosDict):
        out = PosDict(over.pos, base, key_pos=base.key_pos)
        for k, v in over.items():
            out[k] = deep_merge(base[k], v) if k in base else v
            out.key_pos[k] = over.key_pos[k]
        return out
    if isinstance(base, PosList) and isinstance(over, PosList) and _named(base) and _named(over):
        out = PosList(over.pos, base, base.item_pos)
        index = {item["name"]: k for k, item in enumerate(base)}
        for item, pos in zip(over, over.item_pos):
            k = index.get(item["name"])
            if k is None:
                out.append(item)
                out.item_pos.append(pos)
            else:
                out[k] = deep_merge(out[k], item)
                out.item_pos[k] = pos
        return out
    return over


def _find_item(items: PosList, segment: str):
    """The index in ``items`` addressed by ``segment``: a name first, else a 0-based index."""
    for k, item in enumerate(items):
        if isinstance(item, dict) and item.get("name") == segment:
            return k
    if segment.isdigit() and int(segment) < len(items):
        return int(segment)
    return None


def apply_override(doc: PosDict, text: str, number: int) -> list[Problem]:
    """Apply one ``PATH=VALUE`` override (the ``number``-th, 1-based) to ``doc`` in place.

    VALUE is parsed as YAML with the safe loader. Missing mappings along PATH
    are created (so any schema key can be set; unknown keys are then reported
    by validation, pointing at ``--set``); list items are addressed by name or
    index and must exist.
    """
    here = Pos(OVERRIDE_FILE, number, 1)

    def problem(message, path="", expected=None):
        return [Problem(here.file, here.line, here.column, path, f"{message} in {show(text, 80)}", expected)]

    if not isinstance(text, str) or "=" not in text:
        return problem("an override must look like PATH=VALUE", expected="e.g. simulation.t_end=20")
    path, value_text = text.split("=", 1)
    path = path.strip()
    segments = path.split(".")
    if not path or any(not s.strip() for s in segments):
        return problem("empty key in override path", path)
    segments = [s.strip() for s in segments]
    if segments[0] == "extends":
        return problem("`extends` cannot be overridden", path)
    if not value_text.strip():
        return problem("empty value (write null for none)", path)
    value, problems = parse_yaml(value_text, OVERRIDE_FILE, line0=number - 1,
                                 col0=len(text) - len(value_text), path=path)
    if problems:
        return problems
    node = doc
    for depth, seg in enumerate(segments):
        last = depth == len(segments) - 1
        so_far = ".".join(segments[:depth + 1])
        if isinstance(node, PosDict):
            if last:
                node[seg] = value
                node.key_pos[seg] = here
            else:
                if node.get(seg) is None or node.get(seg) is BAD:
                    node[seg] = PosDict(here)
                    node.key_pos[seg] = here
                node = node[seg]
        elif isinstance(node, PosList):
            k = _find_item(node, seg)
            if k is None:
                return problem(f"no list item named or numbered {show(seg)}", so_far,
                               expected=f"a name or an index below {len(node)}")
            if last:
                node[k] = value
                node.item_pos[k] = here
            else:
                node = node[k]
        else:
            parent = ".".join(segments[:depth])
            return problem(f"{parent} is a value, not a mapping or list", so_far)
    return []
