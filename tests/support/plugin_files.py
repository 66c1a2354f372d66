"""Plug-in files written by a test: the usual imports, then a body; and the one line a bad one gives."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from ftsmc.core.plugins import PluginError, load_plugin

HEADER = "import math\nfrom numba import njit\nimport ftsmc\nfrom ftsmc import Param\n"


def write_plugin(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / name
    path.write_text(HEADER + body)
    return path


def refused(path: Path, registry: Callable[[], object]) -> str:
    """Load ``path``, which must fail with one PluginError line starting with the path and register
    nothing (``registry()`` is the same before and after); return that line."""
    before = registry()
    with pytest.raises(PluginError) as exc:
        load_plugin(path)
    text = str(exc.value)
    assert "\n" not in text and text.startswith(str(path)), text
    assert registry() == before  # a failed file registers nothing
    return text
