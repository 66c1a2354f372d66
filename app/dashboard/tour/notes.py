"""The sections of docs/paper-notes.md a tour step explains, for the browser.

The notes are the one place where each finding about the paper is written down; the tour shows the
sections a step names instead of repeating them.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

__all__ = ["notes_path", "section", "sections"]

_NAME = "paper-notes.md"


def notes_path() -> Path | None:
    """docs/paper-notes.md of a source checkout, else the copy an install puts in share/ftsmc."""
    here = Path(__file__).resolve()
    for p in (here.parents[3] / "docs" / _NAME, Path(sys.prefix) / "share" / "ftsmc" / _NAME):
        if p.is_file():
            return p
    return None


@functools.lru_cache(maxsize=1)
def _lines() -> tuple[str, ...]:
    p = notes_path()
    return tuple(p.read_text(encoding="utf-8").splitlines()) if p is not None else ()


def section(prefix: str) -> str:
    """The section whose heading starts with ``prefix`` ("### 1." or a heading's text), up to the next
    heading of the same or a higher level; "" if there is none."""
    lines = _lines()
    for i, line in enumerate(lines):
        if not line.startswith("#"):
            continue
        level = len(line) - len(line.lstrip("#"))
        title = line[level:].strip()
        if line.startswith(prefix) or title.startswith(prefix):
            out = [line]
            for nxt in lines[i + 1:]:
                if nxt.startswith("#") and len(nxt) - len(nxt.lstrip("#")) <= level:
                    break
                out.append(nxt)
            return "\n".join(out).strip()
    return ""


def sections(prefixes: tuple[str, ...]) -> str:
    """The named sections, one after the other (headings demoted so they sit inside a panel)."""
    parts = [section(p) for p in prefixes]
    text = "\n\n".join(p for p in parts if p)
    return "\n".join(("####" + ln.lstrip("#")) if ln.startswith("#") else ln for ln in text.splitlines())
