"""The browser dashboard: a viser server with sliders for every gain, the 3D arm, the phase plane,
time series, metrics against Theorem 2's bounds and short explanations, one independent set per tab.

``serve(host, port, preset)`` blocks; ``Dashboard`` is the same server as an object (tests, benchmark).
They are loaded on first use, so that importing the viser-free rooms (``views``, ``model``) for a
notebook or ``ftsmc figures`` does not import viser.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Dashboard", "serve", "warm_up"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from ftsmc.app.dashboard import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
