"""The repository carries its own specification: nothing outside docs/ points at the sibling
`shared` folder a fresh clone does not have, and every relative link in the README and docs/
reaches a file of the repository."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OUTSIDE = "../" + "shared"  # spelt in two parts so this file does not match itself

_FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)
_CODE = re.compile(r"`[^`\n]*`")
_INLINE = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REFDEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.M)


def markdown_links(text: str) -> list[str]:
    """Link targets of inline links, images and reference definitions, outside code."""
    # code spans go first: a link's text may be code ([`docs/api.md`](docs/api.md)) and leaves
    # an empty text behind, while a link written inside code is no link
    text = _CODE.sub("", _FENCE.sub("", text))
    return sorted(set(_INLINE.findall(text)) | set(_REFDEF.findall(text)))


def broken_links(md: Path) -> list[str]:
    """Relative targets of `md` that are not an existing path (fragments and queries dropped)."""
    broken = []
    for target in markdown_links(md.read_text(encoding="utf-8")):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith(("#", "//")):
            continue  # absolute URL (http:, mailto:, ...) or an anchor in the same page
        path = target.split("#", 1)[0].split("?", 1)[0]
        if not (md.parent / path).exists():
            broken.append(target)
    return broken


def tracked_files() -> list[str]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked files are unknown")
    out = subprocess.run(
        ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    return [p for p in out.decode().split("\0") if p]


def test_nothing_outside_docs_points_at_the_shared_folder():
    needle = OUTSIDE.encode()
    offenders = [
        path
        for path in tracked_files()
        if not path.startswith("docs/")
        and (ROOT / path).is_file()
        and needle in (ROOT / path).read_bytes()
    ]
    assert not offenders, f"files citing {OUTSIDE} (cite docs/specification.md): {offenders}"


def _pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


@pytest.mark.parametrize("md", _pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(md: Path):
    assert not broken_links(md), f"{md.relative_to(ROOT)}: broken links {broken_links(md)}"


def test_readme_links_the_specification():
    section = (ROOT / "README.md").read_text().split("## Specification and choices", 1)[1]
    assert "(docs/specification.md)" in section.split("\n## ", 1)[0]


def test_link_check_catches_what_it_should(tmp_path: Path):
    (tmp_path / "there.md").write_text("x")
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](there.md) [`code` in text](there.md#part) ![img](missing.png)\n"
        "[web](https://example.org/x.md) [anchor](#top) [gone](nowhere/file.md)\n"
        "[ref]: also-missing.md\n"
        "```\n[in a fence](fenced.md)\n```\n"
        "`[in code](code.md)`\n"
    )
    assert sorted(broken_links(page)) == ["also-missing.md", "missing.png", "nowhere/file.md"]
