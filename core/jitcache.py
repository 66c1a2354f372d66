"""Keep numba's on-disk caches fresh when a jitted function inlines code from other modules.

numba keys a cached function on its own file's time stamp and size. The kernel inlines the
controllers, functions, observer, plants and metrics modules and freezes the constants of the
layout module, so an edit there would leave a stale kernel in the cache that still loads. Here the
key becomes a digest of every source the function is built from.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType


def key_cache_on_sources(dispatcher: object, *modules: ModuleType) -> None:
    """Make ``dispatcher``'s cache entry valid only for the current text of ``modules``.

    Relies on numba's cache internals (``_cache._cache_file._source_stamp``, numba 0.5x-0.6x);
    where they are missing (no cache, another numba) it does nothing and numba's own key applies.
    """
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is None or not hasattr(cache_file, "_source_stamp"):
        return
    digest = hashlib.sha256()
    try:
        for module in modules:
            digest.update(Path(module.__file__).read_bytes())
    except (AttributeError, TypeError, OSError):  # a module without a readable source file
        return
    cache_file._source_stamp = ("sources", digest.hexdigest())
