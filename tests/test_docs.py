"""The documentation's links hold: every cited docs/ path exists, every relative Markdown
link (and its #anchor) resolves, nothing cites a file outside the repository, the README
stays a front door, and docs/benchmarks.md is what its JSON files generate.

The files checked are the repository's tracked text files (`git ls-files`); outside a git
checkout (an unpacked sdist) the tests skip.
"""
from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
THIS = Path(__file__).resolve().relative_to(ROOT).as_posix()

#: citations of files outside the repository (or deleted from it); this file names them
#: only to look for them and is exempt from the search
OUTSIDE = ("NOTES.md", "../shared", "docs/sections")

README_MAX_LINES = 90  # the front door: what, two commands, a tour, links (emcee's is 57)


@lru_cache(maxsize=None)
def tracked_text_files() -> tuple[tuple[str, str], ...]:
    """(path relative to ROOT, text) of every tracked file that is UTF-8 text."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return ()
    files = []
    for name in out.decode().split("\0"):
        path = ROOT / name
        if not name or not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue  # binary (PNG, HDF5, ...)
        try:
            files.append((name, data.decode("utf-8")))
        except UnicodeDecodeError:
            continue
    return tuple(files)


def _require_files():
    files = tracked_text_files()
    if not files:
        pytest.skip("not a git checkout: no tracked-file list")
    return files


# --- GitHub-flavoured Markdown: headings, slugs, links ---------------------------------

_FENCE = re.compile(r"^\s*(```|~~~)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_INLINE_CODE = re.compile(r"(`+)(.+?)\1")


def _prose_lines(text: str):
    """Lines outside fenced code blocks, with their 1-based numbers."""
    fenced = False
    for no, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield no, line


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: the rendered text, lower-cased, with everything
    but letters, digits, spaces, hyphens and underscores removed, spaces -> hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # links -> their text
    text = _INLINE_CODE.sub(lambda m: m.group(2), text)  # code spans -> their content
    text = re.sub(r"<[^>]+>", "", text)  # inline HTML tags
    text = text.replace("*", "")  # emphasis markers
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def anchors_of(text: str) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for _no, line in _prose_lines(text):
        m = _HEADING.match(line)
        if not m:
            continue
        slug = github_slug(m.group(2))
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    for m in re.finditer(r"<a\s+(?:name|id)=\"([^\"]+)\"", text):
        out.add(m.group(1))
    return out


def links_of(text: str):
    """(line number, target) of every inline Markdown link or image outside code."""
    for no, line in _prose_lines(text):
        line = _INLINE_CODE.sub("", line)
        for m in _LINK.finditer(line):
            yield no, m.group(1)


def test_placeholder_paths_are_checked_up_to_their_directory(monkeypatch):
    fake = (("a.md", "see docs/benchmarks/<script>.json and docs/nowhere.md."),)
    monkeypatch.setattr(sys.modules[__name__], "tracked_text_files", lambda: fake)
    got = [p for _n, _l, p in cited_docs_paths()]
    assert got == ["docs/benchmarks/", "docs/nowhere.md"]


def test_slug_rules():
    assert github_slug("Stratonovich, not Ito") == "stratonovich-not-ito"
    assert github_slug("Two inertias: the a-coordinate mass and eq. A4") == \
        "two-inertias-the-a-coordinate-mass-and-eq-a4"
    assert github_slug("Crash safety and `--resume`") == "crash-safety-and---resume"
    assert github_slug("Fig. A1 (`configs/figA1_contact.yaml`)") == "fig-a1-configsfiga1_contactyaml"
    assert github_slug("`method: auto`") == "method-auto"
    assert anchors_of("# A\n## Methods\n```\n# not a heading\n```\n### Methods\n") == {"a", "methods", "methods-1"}


# --- (a) every docs/... path cited anywhere exists ------------------------------------

_DOCS_PATH = re.compile(r"(?<![\w./-])docs/[\w./-]*")


def cited_docs_paths():
    """(file, line, path) of every docs/... path cited.  A path that runs into a placeholder
    or a glob (docs/benchmarks/<script>.json, docs/benchmarks/*.json) is checked up to its
    directory."""
    for name, text in tracked_text_files():
        if name == THIS:
            continue  # names docs/sections only to search for it
        for no, line in enumerate(text.splitlines(), 1):
            for m in _DOCS_PATH.finditer(line):
                path = m.group(0)
                if line[m.end():m.end() + 1] in ("<", "*", "{", "["):
                    path = path[:path.rfind("/") + 1]
                yield name, no, path.rstrip(".,;:")


def test_every_cited_docs_path_exists():
    _require_files()
    missing = [f"{name}:{no}: {path}" for name, no, path in cited_docs_paths() if not (ROOT / path).exists()]
    assert not missing, "cited docs/ paths that do not exist:\n" + "\n".join(missing)


# --- (b) every relative Markdown link resolves, anchors included ----------------------

def broken_links(files) -> list[str]:
    """Every relative link of the Markdown files among `files` ((path, text) pairs) whose
    target does not exist, leaves the repository, or names an anchor its file lacks."""
    problems = []
    anchor_cache: dict[Path, set[str]] = {}
    for name, text in files:
        if not name.endswith(".md"):
            continue
        src = ROOT / name
        for no, target in links_of(text):
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):
                continue  # http:, https:, mailto:, ...
            path_part, _, anchor = target.partition("#")
            dest = (src.parent / path_part).resolve() if path_part else src
            where = f"{name}:{no}: ({target})"
            try:
                dest.relative_to(ROOT)
            except ValueError:
                problems.append(f"{where} points outside the repository")
                continue
            if not dest.exists():
                problems.append(f"{where} -> {path_part} does not exist")
                continue
            if anchor:
                if dest.suffix != ".md":
                    problems.append(f"{where}: anchor into a non-Markdown file")
                    continue
                if dest not in anchor_cache:
                    text_of = dict(files).get(dest.relative_to(ROOT).as_posix())
                    anchor_cache[dest] = anchors_of(text_of if text_of is not None
                                                    else dest.read_text(encoding="utf-8"))
                if anchor not in anchor_cache[dest]:
                    problems.append(f"{where}: no heading with anchor #{anchor} in "
                                    f"{dest.relative_to(ROOT).as_posix()}")
    return problems


def test_link_checker_catches_broken_links():
    page = ("[ok](docs/physics.md#fibrils) [gone](docs/nope.md) [bad anchor](docs/physics.md#no-such)\n"
            "[self](#here) [self bad](#there) [out](../../x.md) `[code](nope.md)` [web](https://example.org)\n"
            "## Here\n")
    problems = broken_links([("README.md", page)])
    assert len(problems) == 4, problems
    assert any("nope.md does not exist" in p for p in problems)
    assert any("#no-such" in p for p in problems)
    assert any("#there" in p for p in problems)
    assert any("outside the repository" in p for p in problems)


def test_every_relative_markdown_link_resolves():
    problems = broken_links(_require_files())
    assert not problems, "broken Markdown links:\n" + "\n".join(problems)


# --- (c) nothing cites a file outside the repository ----------------------------------

#: CI's entry script locates the workplace's SLURM test tools laid beside the clone: a
#: path to run, not a document the code or docs rely on (tests skip without them).
INFRASTRUCTURE = {".ci/run"}


def test_nothing_cites_outside_the_repository():
    files = _require_files()
    hits = []
    for name, text in files:
        if name == THIS or name in INFRASTRUCTURE:
            continue
        for no, line in enumerate(text.splitlines(), 1):
            for needle in OUTSIDE:
                if needle in line:
                    hits.append(f"{name}:{no}: cites {needle}")
    assert not hits, ("files citing documents outside the repository (cite docs/physics.md and "
                      "its section title instead):\n" + "\n".join(hits))


# --- the README is a front door --------------------------------------------------------

def test_readme_is_short_and_keeps_the_quick_start():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    n = len(text.splitlines())
    assert n < README_MAX_LINES, f"README.md has {n} lines; move detail into docs/ (limit {README_MAX_LINES})"
    assert ("python3 -m pip install -e . && noisecontact sweep configs/quickstart.yaml -o quickstart.h5 "
            "--overwrite && noisecontact info quickstart.h5") in text
    assert "python3 -m pip install -e '.[test]' && python3 -m pytest -q -n auto" in text
    ci = ROOT / ".ci" / "run"
    if ci.exists():  # CI runs the README's test command (pytest-xdist on every core)
        assert "python -m pytest -q -n auto" in ci.read_text(encoding="utf-8")


def test_methods_page_lists_every_method_and_readme_names_them():
    from noisecontact.methods import known_methods

    names = known_methods()
    assert names
    page = (ROOT / "docs" / "methods.md").read_text(encoding="utf-8")
    missing = [n for n in names if f"| `{n}` |" not in page]
    assert not missing, f"methods missing from the table in docs/methods.md: {missing}"
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    missing = [n for n in names if f"`{n}`" not in readme]
    assert not missing, f"methods the README's tour does not name: {missing}"
    assert "(docs/methods.md)" in readme


# --- docs/benchmarks.md is generated ---------------------------------------------------

def test_benchmarks_page_is_generated_from_json():
    script = ROOT / "scripts" / "make_benchmark_docs.py"
    page = ROOT / "docs" / "benchmarks.md"
    if not script.exists():
        pytest.skip("no scripts/make_benchmark_docs.py")
    spec = importlib.util.spec_from_file_location("make_benchmark_docs", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    expected = mod.render(ROOT / "docs" / "benchmarks")
    assert page.read_text(encoding="utf-8") == expected, \
        "docs/benchmarks.md is out of date: run python scripts/make_benchmark_docs.py"
