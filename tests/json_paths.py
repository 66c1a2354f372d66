"""Every path into a parsed JSON value, for tests that mutate presets one value at a time."""

from __future__ import annotations

from typing import Any, Iterator


def json_paths(d: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Yield the key/index path of every nested value of ``d``, parents before children."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from json_paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from json_paths(v, prefix + (i,))
