"""Every relative link in the repository's markdown files (README.md, docs/results/*.md, the READMEs
of host/ and firmware/, SPEC.md, ...) names a file that exists, and every ``#anchor`` in one names a
heading of the file it points to, by GitHub's rule: the heading's text without backticks and link
targets, lower case, anything but letters, digits, spaces, ``-`` and ``_`` dropped, spaces as ``-``;
the n-th repeat of a heading gets ``-n``. Links inside code spans and fenced code are not links.
Absolute URLs (``https:``, ``mailto:``) are not checked (no network in the tests)."""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text (without the repeat suffix)."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading.replace("`", "")).strip().lower()
    return "".join(c for c in text if c.isalnum() or c in " -_").replace(" ", "-")


def _lines(path: Path):
    """(line number, line) outside fenced code."""
    fenced = False
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
            continue
        if not fenced:
            yield n, line


@functools.lru_cache(maxsize=None)
def anchors(path: Path) -> frozenset[str]:
    seen: dict[str, int] = {}
    out = set()
    for _, line in _lines(path):
        m = _HEADING.match(line)
        if m:
            s = slug(m.group(2))
            k = seen.get(s, 0)
            seen[s] = k + 1
            out.add(s if k == 0 else f"{s}-{k}")
    return frozenset(out)


def links(path: Path):
    """(line number, target) of each link and image outside code."""
    for n, line in _lines(path):
        for m in _LINK.finditer(re.sub(r"`[^`]*`", "", line)):
            yield n, m.group(1)


def broken_links(root: Path, files: list[Path]) -> tuple[list[str], int]:
    bad, count = [], 0
    for f in files:
        for n, target in links(f):
            if re.match(r"^[a-zA-Z][a-zA-Z0-9+.-]*:", target):
                continue
            count += 1
            path, _, frag = target.partition("#")
            dest = (f.parent / path).resolve() if path else f
            where = f"{f.relative_to(root)}:{n}"
            if not dest.exists():
                bad.append(f"{where}: {target}: no such file")
            elif frag and dest.suffix == ".md" and frag not in anchors(dest):
                bad.append(f"{where}: {target}: no heading #{frag} in {dest.relative_to(root)}")
    return bad, count


def _tracked_markdown() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: the tracked markdown files are not known")
    out = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True)
    return [ROOT / p for p in out.stdout.split()]


def test_every_relative_link_and_anchor_resolves():
    files = _tracked_markdown()
    assert ROOT / "README.md" in files
    bad, count = broken_links(ROOT, files)
    assert count >= 50, f"only {count} relative links found: the link pattern no longer matches"
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_a_wrong_anchor_and_a_missing_file_are_reported(tmp_path):
    (tmp_path / "a.md").write_text("# Title\n\n## Live ground station (issue 16)\n\n## Title\n"
                                   "[ok](#live-ground-station-issue-16) [ok2](#title-1) [ok3](b.md#bs-part)\n"
                                   "[bad](#live-ground-station) [gone](c.md) `[code](nowhere.md)`\n"
                                   "```\n[fenced](nowhere.md)\n```\n", encoding="utf-8")
    (tmp_path / "b.md").write_text("# B's `part`\n", encoding="utf-8")
    bad, count = broken_links(tmp_path, [tmp_path / "a.md"])
    assert count == 5
    assert bad == ["a.md:7: #live-ground-station: no heading #live-ground-station in a.md",
                   "a.md:7: c.md: no such file"]
