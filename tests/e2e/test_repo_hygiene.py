"""The repository stands on its own: no path of one machine, no file that is not in it.

Scans every git-tracked text file (``git ls-files``) for

- absolute paths of one machine: the work folder the checkout was made in, root's and any
  user's home folder (``/home/<user>``, ``/Users/<user>``), the patterns spelled out below,
  ``/tmp`` (code that needs a temporary file uses :mod:`tempfile`), ``/mnt/<x>``,
  ``/var/folders/``, ``C:\\Users\\``, and any absolute path that ends in ``site-packages``.
  A path only counts where it starts one: ``/home/`` inside a URL
  (``https://host/home/x``) or a longer relative path (``a/<dir>/b``) is not one. System paths
  that are the same on every machine (``/usr/bin/env``, ``/dev/null``, ``/proc``) and
  per-user ones (``~/.cache``) are allowed;
- mentions of the private notes this project was written from (four Markdown files and a
  paper folder outside the repository, named in PRIVATE_NOTES below, assembled so that this
  file does not name them either): the model is docs/model.md;
- relative Markdown links in README.md and docs/*.md whose target is not in the repository,
  and links to a heading (``file.md#anchor``) that the target file does not have.

This file is exempt from the first two checks, though it no longer spells the names out.
"""
from __future__ import annotations

import re
import subprocess
import unicodedata
from functools import lru_cache
from pathlib import Path, PurePosixPath
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parents[2]
SELF = PurePosixPath(Path(__file__).resolve().relative_to(ROOT).as_posix())

# A path starts where none of  \w . / : ~ \\ > } ) -  precedes the slash, so URLs, longer
# relative paths and placeholders such as <checkout>/x do not count.
_START = r"(?<![\w./:~\\>})-])"
# The machine's own folder names are assembled, so this file does not carry them itself.
_WORK, _ROOT = "wo" + "rk", "ro" + "ot"
MACHINE_PATHS = [
    (re.compile(_START + "/" + _WORK + "/"), f"/{_WORK}/..."),
    (re.compile(_START + "/" + _ROOT + r"(?:/|\b)"), f"/{_ROOT}/..."),
    (re.compile(_START + r"/home/[\w.$<{-]"), "/home/<user>/..."),
    (re.compile(_START + r"/Users/[\w.$<{-]"), "/Users/<user>/..."),
    (re.compile(_START + r"/tmp(?![\w-])"), "/tmp (use tempfile)"),
    (re.compile(_START + r"/mnt/\w"), "/mnt/..."),
    (re.compile(_START + r"/(?:private/)?var/folders/"), "/var/folders/..."),
    (re.compile(r"(?<![\w])[A-Za-z]:[\\/]+Users[\\/]"), "C:\\Users\\..."),
    (re.compile(_START + r"/(?:[\w.+-]+/)+site-packages\b"), "an absolute site-packages path"),
]
_NOTES = ["EQUA" + "TIONS", "DES" + "IGN", "STACK" + "-NOTES", "STY" + "LE"]
PRIVATE_NOTES = re.compile(r"\b(?:" + "|".join(_NOTES) + r")\.md\b|\b" + "sha" + "red/paper" + r"\b")


@lru_cache(maxsize=1)
def tracked_files() -> tuple[PurePosixPath, ...]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f"not a git checkout (or no git): {exc}")
    return tuple(PurePosixPath(p) for p in out.decode("utf-8").split("\0") if p)


def read_text(rel: PurePosixPath) -> str | None:
    """The file's text; None if it is binary, not UTF-8, or absent from the working tree."""
    path = ROOT / rel
    try:
        data = path.read_bytes()
    except (FileNotFoundError, IsADirectoryError):
        return None                      # tracked but deleted or moved in this working tree
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def text_files():
    for rel in tracked_files():
        text = read_text(rel)
        if text is not None:
            yield rel, text


def findings(pattern_list, exempt=(SELF,)):
    out = []
    for rel, text in text_files():
        if rel in exempt:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for rx, what in pattern_list:
                m = rx.search(line)
                if m:
                    out.append(f"{rel}:{n}: {what}: {line.strip()[:160]}")
    return out


def test_no_absolute_path_of_a_machine():
    bad = findings(MACHINE_PATHS)
    assert not bad, ("absolute paths of one machine (write a path relative to the repository, a "
                     "placeholder such as <checkout>, or use tempfile):\n" + "\n".join(bad))


def test_no_mention_of_files_outside_the_repository():
    bad = findings([(PRIVATE_NOTES, "a file that is not in this repository")])
    assert not bad, "cite docs/model.md (with a section anchor) instead:\n" + "\n".join(bad)


# ---------------------------------------------------------------- Markdown links

_FENCE = re.compile(r"^( {0,3})(`{3,}|~{3,}).*?^\1\2[`~]*[ \t]*$", re.M | re.S)
_CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
_INLINE_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+(?:\"[^\"]*\"|'[^']*'))?\s*\)")
_REF_LINK = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.M)
_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
_HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)[ \t]*#*[ \t]*$", re.M)


def _blank(m: re.Match) -> str:
    """The match replaced by spaces, keeping its newlines (so line numbers stay right)."""
    return re.sub(r"[^\n]", " ", m.group(0))


def strip_code(text: str) -> str:
    return _CODE_SPAN.sub(_blank, _FENCE.sub(_blank, text))


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: the rendered text, lower-cased, punctuation dropped,
    spaces to hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)      # links: their text
    text = re.sub(r"<[^>]+>", "", text).replace("`", "")             # html tags, code marks
    text = text.strip().lower()
    kept = []
    for ch in text:
        cat = unicodedata.category(ch)
        if ch in " -_" or cat[0] in "LN" or cat == "Mn":
            kept.append("-" if ch == " " else ch)
    return "".join(kept)


@lru_cache(maxsize=None)
def anchors(rel: PurePosixPath) -> frozenset[str]:
    text = read_text(rel) or ""
    seen: dict[str, int] = {}
    out = set()
    for m in _HEADING.finditer(_FENCE.sub(_blank, text)):
        base = slug(m.group(2))
        k = seen.get(base, 0)
        seen[base] = k + 1
        out.add(base if k == 0 else f"{base}-{k}")
    out |= set(re.findall(r"""<a\s+(?:name|id)=["']([^"']+)["']""", text))
    return frozenset(out)


def markdown_pages() -> list[PurePosixPath]:
    return [p for p in tracked_files()
            if p == PurePosixPath("README.md") or (p.parent == PurePosixPath("docs") and p.suffix == ".md")]


def link_problems(page: PurePosixPath) -> list[str]:
    text = read_text(page)
    if text is None:
        return []
    files = set(tracked_files())
    dirs = {d for f in files for d in f.parents}
    body = strip_code(text)
    out = []
    targets = [(m.start(1), m.group(1)) for m in _INLINE_LINK.finditer(body)]
    targets += [(m.start(1), m.group(1)) for m in _REF_LINK.finditer(body)]
    for pos, target in sorted(targets):
        line = body.count("\n", 0, pos) + 1
        if _SCHEME.match(target) or target.startswith("//"):
            continue                                    # http:, https:, mailto:, ...
        path_part, _, fragment = target.partition("#")
        path_part = unquote(path_part.split("?", 1)[0])
        if path_part.startswith("/"):
            out.append(f"{page}:{line}: {target}: an absolute link (make it relative)")
            continue
        if path_part:
            resolved = PurePosixPath(*_normalise(page.parent / path_part))
        else:
            resolved = page                              # an in-page anchor
        if resolved not in files and resolved not in dirs:
            out.append(f"{page}:{line}: {target}: no such file in the repository")
            continue
        if fragment and resolved.suffix == ".md" and resolved in files:
            if unquote(fragment).lower() not in anchors(resolved):
                out.append(f"{page}:{line}: {target}: {resolved} has no heading #{fragment}")
    return out


def _normalise(p: PurePosixPath) -> tuple[str, ...]:
    parts: list[str] = []
    for part in p.parts:
        if part in ("", "."):
            continue
        if part == "..":
            if parts:
                parts.pop()
            else:
                parts.append("..")               # outside the repository: never a tracked file
            continue
        parts.append(part)
    return tuple(parts) or (".",)


def test_markdown_links_resolve_in_the_repository():
    pages = markdown_pages()
    assert PurePosixPath("README.md") in pages
    bad = [p for page in pages for p in link_problems(page)]
    assert not bad, "broken relative links:\n" + "\n".join(bad)


# ---------------------------------------------------------------- the checks themselves

@pytest.mark.parametrize("line", [
    f"see /{_WORK}/main/docs", f"export PYTHONPATH=/{_WORK}/x", f"`/{_ROOT}/.pyenv/versions/3.11.7`",
    "cd /home/alice/swarm", "/Users/bob/x", "cp a /tmp/ecos", 'open("/tmp")', "TMPDIR=/tmp",
    r"C:\Users\bob\x", "/opt/py/lib/python3.11/site-packages", "/mnt/data/x",
])
def test_machine_path_patterns_catch(line):
    assert any(rx.search(line) for rx, _ in MACHINE_PATHS), line


@pytest.mark.parametrize("line", [
    "#!/usr/bin/env bash", "https://github.com/home/x", "https://example.org/tmp/x",
    f"src/swarm_fmu/network/{_WORK}/x", "~/.cache/swarm-fmu/fmus", "the environment's site-packages",
    "`site-packages/ecospy/binaries/`", "<checkout>/.venv/lib/python3.11/site-packages", "/dev/null",
    "a/tmp/b", "tmp_path / 'x'", "proxyfmu://localhost?file=/abs/path/X.fmu",
])
def test_machine_path_patterns_spare(line):
    assert not any(rx.search(line) for rx, _ in MACHINE_PATHS), line


def test_slug_matches_github():
    assert slug("Switching gain d0") == "switching-gain-d0"
    assert slug("Figs. 1–2: Remark 7") == "figs-12-remark-7"
    assert slug("`swarm-run --check`: options") == "swarm-run---check-options"
    assert slug("Where the code departs from the paper") == "where-the-code-departs-from-the-paper"


def test_links_inside_code_are_not_links():
    body = strip_code("a `[x](missing.md)` b\n```\n[y](missing.md)\n```\n[z](README.md)\n")
    assert [m.group(1) for m in _INLINE_LINK.finditer(body)] == ["README.md"]
