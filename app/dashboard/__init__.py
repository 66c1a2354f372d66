"""The browser dashboard: a viser server with sliders for every gain, the 3D arm, the phase plane,
time series, metrics against Theorem 2's bounds and short explanations, one independent set per tab.

``serve(host, port, preset)`` blocks; ``Dashboard`` is the same server as an object (tests, benchmark).
"""

from ftsmc.app.dashboard.server import Dashboard, serve, warm_up

__all__ = ["Dashboard", "serve", "warm_up"]
