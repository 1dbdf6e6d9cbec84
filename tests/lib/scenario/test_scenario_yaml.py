"""The YAML layer: safe tags only, alias bombs, size, syntax errors, positions."""
import time

import pytest

from swarm_fmu.scenario import ScenarioError, load_scenario
from swarm_fmu.scenario import yaml_lines
from swarm_fmu.scenario.yaml_lines import MAX_BYTES, BAD, PosDict, PosList, parse_yaml, plain

LOADERS = [yaml_lines.SafeLineLoader] + ([yaml_lines.FastSafeLineLoader]
                                         if hasattr(yaml_lines, "FastSafeLineLoader") else [])


@pytest.fixture(autouse=True, params=LOADERS, ids=lambda c: c.__name__)
def loader(request, monkeypatch):
    """Every test here runs with the pure-Python SafeLoader and with libyaml's parser."""
    monkeypatch.setattr(yaml_lines, "LOADER", request.param)
    return request.param


def test_loaders_are_safe_loaders():
    import yaml
    assert issubclass(yaml_lines.SafeLineLoader, yaml.SafeLoader)
    for cls in LOADERS:
        assert issubclass(cls, yaml.constructor.SafeConstructor)
        assert not issubclass(cls, (yaml.constructor.FullConstructor, yaml.constructor.UnsafeConstructor))


def test_positions_of_keys_and_items():
    doc, problems = parse_yaml("a: 1\nb:\n  - x\n  - {c: 2}\n", "f.yaml")
    assert problems == [] and isinstance(doc, PosDict)
    assert (doc.key_pos["a"].line, doc.key_pos["a"].column) == (1, 1)
    assert (doc.key_pos["b"].line, doc.key_pos["b"].column) == (2, 1)
    items = doc["b"]
    assert isinstance(items, PosList) and [(p.line, p.column) for p in items.item_pos] == [(3, 5), (4, 5)]
    assert (items[1].key_pos["c"].line, items[1].key_pos["c"].column) == (4, 6)
    assert plain(doc) == {"a": 1, "b": ["x", {"c": 2}]}


def test_scalars_keep_yaml_types_and_keys_are_strings():
    doc, problems = parse_yaml("1: a\ntrue: b\nx: 1e3\ny: 1.0e+3\nz: 5/7\nd: 2024-01-02\nn: null\nyes: on\n", "f")
    assert problems == []
    assert doc == {"1": "a", "true": "b", "x": "1e3", "y": 1000.0, "z": "5/7", "d": "2024-01-02",
                   "n": None, "yes": True}


@pytest.mark.parametrize("text, tag", [
    ("a: !!python/object/apply:os.system ['echo pwned']", "!!python/object/apply:os.system"),
    ("a: !!python/name:os.system ''", "!!python/name:os.system"),
    ("a: !!python/object:argparse.Namespace {x: 1}", "!!python/object:argparse.Namespace"),
    ("a: !!binary aGVsbG8=", "!!binary"),
    ("a: !!set {x, y}", "!!set"),
    ("a: !!omap [{x: 1}]", "!!omap"),
    ("a: !custom 3", "!custom"),
    ("a: !!python/tuple [1, 2]", "!!python/tuple"),
])
def test_unsafe_and_unknown_tags_are_refused(text, tag, tmp_path):
    doc, problems = parse_yaml(text, "f.yaml")
    assert len(problems) == 1 and tag in problems[0].message and "not allowed" in problems[0].message
    assert doc["a"] is BAD
    assert (tmp_path / "pwned").exists() is False


def test_unsafe_tag_in_a_scenario_is_one_clean_problem(paper_text, write, only_problem):
    text = paper_text.replace("seed: 0", "seed: !!python/object/apply:os.system ['echo pwned']")
    p = only_problem(write(text))
    assert (p.line, p.column, p.key_path) == (103, 9, "simulation.seed")
    assert "YAML tag !!python/object/apply:os.system is not allowed" in p.message


def test_bad_explicit_scalar_is_a_problem():
    doc, problems = parse_yaml("a: !!int abc\nb: !!float x\nc: !!bool maybe\n", "f")
    assert [p.line for p in problems] == [1, 2, 3] and all("is not a valid" in p.message for p in problems)


def test_merge_keys_and_complex_keys_are_refused():
    _, problems = parse_yaml("base: &b {x: 1}\nd:\n  <<: *b\n  y: 2\n", "f")
    assert len(problems) == 1 and "merge keys" in problems[0].message and problems[0].line == 3
    _, problems = parse_yaml("? [a, b]\n: 1\n", "f")
    assert "keys must be plain strings" in problems[0].message


def test_duplicate_keys_are_problems():
    doc, problems = parse_yaml("a: 1\nb: 2\na: 3\n", "f")
    assert doc == {"a": 1, "b": 2}
    assert len(problems) == 1 and problems[0].line == 3 and "first given at line 1" in problems[0].message


def test_plain_aliases_still_work():
    doc, problems = parse_yaml("m: &m [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nn: *m\n", "f")
    assert problems == [] and doc["n"] == doc["m"]


def test_alias_bomb_is_refused_quickly():
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, 10):
        refs = ", ".join([f"*a{k - 1}"] * 9)
        lines.append(f"a{k}: &a{k} [{refs}]")
    t0 = time.perf_counter()
    doc, problems = parse_yaml("\n".join(lines), "bomb.yaml")
    assert time.perf_counter() - t0 < 2.0
    assert doc is None and "alias expansion" in problems[0].message


def test_recursive_alias_is_refused():
    doc, problems = parse_yaml("a: &a [*a, 1]\n", "f")
    assert problems and ("nesting is too deep" in problems[0].message or "alias" in problems[0].message)


def test_deep_nesting_is_refused_without_recursion_error():
    for text in ("[" * 5000 + "]" * 5000, "a: " + "[" * 70 + "]" * 70):
        doc, problems = parse_yaml(text, "f")
        assert problems and "deep" in problems[0].message


def test_syntax_error_has_line_and_column():
    doc, problems = parse_yaml("a: 1\nb: [1, 2\nc: 3\n", "f.yaml")
    assert doc is None and len(problems) == 1
    p = problems[0]
    assert p.file == "f.yaml" and p.line == 3 and p.column == 2 and "YAML syntax error" in p.message
    _, problems = parse_yaml("a: 1\n\tb: 2\n", "f.yaml")
    assert problems[0].line == 2 and "syntax error" in problems[0].message


def test_yaml_syntax_error_in_a_scenario(write, only_problem):
    p = only_problem(write("name: x\nsatellites: [\n", "broken.yaml"))
    assert p.file.endswith("broken.yaml") and p.line == 3 and "YAML syntax error" in p.message


def test_reader_error_for_disallowed_characters():
    doc, problems = parse_yaml("a: \x07bell\n", "f")
    assert doc is None and "YAML error" in problems[0].message


def test_multiple_documents_refused():
    doc, problems = parse_yaml("a: 1\n---\nb: 2\n", "f")
    assert doc is None and "single document" in problems[0].message and problems[0].line == 2


def test_file_too_large_refused_before_parsing(write, only_problem):
    path = write("a: 1\n" + "#" * MAX_BYTES)
    t0 = time.perf_counter()
    p = only_problem(path)
    assert "larger than" in p.message and time.perf_counter() - t0 < 1.0


@pytest.mark.parametrize("content, fragment", [
    (b"", "is an empty file"), (b"# just a comment\n", "is an empty file"),
    (b"- a\n- b\n", "is not a mapping"), (b"hello", "is not a mapping"),
    (b"name: x\na: \xff\xfe\n", "not UTF-8"),
])
def test_top_level_must_be_a_mapping_of_utf8(tmp_path, only_problem, content, fragment):
    path = tmp_path / "s.yaml"
    path.write_bytes(content)
    p = only_problem(path)
    # a bad byte is located: line 2, column 4 (1-based, in characters)
    assert fragment in p.message and (p.line, p.column) == ((2, 4) if b"\xff" in content else (1, 1))


def test_bom_is_accepted(paper_text, tmp_path):
    path = tmp_path / "bom.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + paper_text.encode())
    assert load_scenario(path).name == "paper"


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "nope.yaml")
    assert "cannot read" in str(info.value) and "nope.yaml" in str(info.value)


def test_directory_instead_of_file(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path)
