"""The documentation holds together: every relative link in the README, the docs pages and the
renders' and benchmarks' READMEs resolves to a file that exists (and an ``#anchor`` into a
markdown file to one of its headings), and the README stays a front door of at most 300 lines."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README_MAX_LINES = 300

#: ``[text](target)`` and ``![alt](target)``, the target up to the first space or closing parenthesis
#: (an optional ``"title"`` after a space is ignored); ``<target>`` form included.
_INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")
#: ``[label]: target`` reference definitions.
_REFERENCE = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$", re.MULTILINE)
_FENCE = re.compile(r"^(```|~~~)")
_CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1")
_HEADING = re.compile(r"^\s{0,3}(#{1,6})\s+(.*?)\s*#*\s*$")


def doc_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "renders" / "README.md", ROOT / "benchmarks" / "README.md"]
    files += sorted((ROOT / "docs").rglob("*.md"))
    return [f for f in files if f.is_file()]


def _prose_lines(text: str, code_spans: bool = False) -> list[str]:
    """The lines outside fenced code blocks (those inside are blank), with inline code spans blanked
    out unless ``code_spans``."""
    out, fence = [], False
    for line in text.splitlines():
        if _FENCE.match(line.lstrip()):
            fence = not fence
            out.append("")
            continue
        out.append("" if fence else line if code_spans else _CODE_SPAN.sub("", line))
    return out


def links(text: str) -> list[str]:
    """Every link target written in ``text`` (markdown inline links, images, reference definitions),
    leaving out what code blocks and code spans show."""
    prose = "\n".join(_prose_lines(text))
    return _INLINE.findall(prose) + _REFERENCE.findall(prose)


def slug(heading: str) -> str:
    """The anchor GitHub gives a heading: its text without markup, lower case, punctuation other
    than hyphens and underscores removed, spaces as hyphens."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)   # a link: its text
    text = text.replace("`", "").lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """The anchors of a markdown file's headings (a repeated heading gets -1, -2, ... as on GitHub)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose_lines(path.read_text(encoding="utf-8"), code_spans=True):
        m = _HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """``'<file>: <target> (why)'`` (the file relative to ``root``) for each relative link of
    ``path`` that does not resolve."""
    problems = []
    for target in links(path.read_text(encoding="utf-8")):
        if not target or re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("//"):
            continue                                   # absolute URLs, mailto: and the like
        file_part, _, anchor = target.partition("#")
        dest = (path.parent / file_part).resolve() if file_part else path
        where = f"{path.relative_to(root)}: {target}"
        if not dest.exists():
            problems.append(f"{where} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            problems.append(f"{where} (no heading with that anchor in {dest.name})")
    return problems


def test_the_documents_exist():
    names = {str(p.relative_to(ROOT)) for p in doc_files()}
    assert {"README.md", "docs/API.md", "docs/glossary.md"} <= names


@pytest.mark.parametrize("path", doc_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(path):
    assert broken_links(path) == []


def test_readme_is_a_front_door():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"


def test_the_link_checker_sees_what_it_checks(tmp_path):
    """The checker's own parts, on a page written here: links in code are not links, an anchor
    must name a heading, a missing file is reported."""
    (tmp_path / "other.md").write_text("# A heading: `with code`, (and) punctuation\n## Twice\n## Twice\n")
    page = tmp_path / "page.md"
    page.write_text("[ok](other.md#a-heading-with-code-and-punctuation) [dup](other.md#twice-1)\n"
                    "![img](other.md) [web](https://example.org/x) [self](#top)\n"
                    "`[in code](missing.md)`\n```\n[in a block](missing.md)\n```\n"
                    "[gone](missing.md) [bad anchor](other.md#nowhere)\n# Top\n")
    assert broken_links(page, root=tmp_path) == [
        "page.md: missing.md (no such file)",
        "page.md: other.md#nowhere (no heading with that anchor in other.md)"]
