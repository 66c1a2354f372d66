"""Downsampling for the browser and the surface curves of the controllers, evaluated with core's own functions."""

from __future__ import annotations

import numpy as np

from ftsmc.core.laws import law
from ftsmc.core.model import Scenario
from ftsmc.core.plugin_laws import Evaluator
from ftsmc.core.simulate import pack_gains


def stride_indices(n: int, max_points: int) -> np.ndarray:
    """Evenly strided sample indices, at most ``max_points`` of them, first and last included."""
    if n <= max_points:
        return np.arange(n)
    idx = np.linspace(0, n - 1, max_points).round().astype(np.int64)
    return np.unique(idx)


def surface_x2(sc: Scenario, controller: str, x1: np.ndarray, channel: int = 0) -> np.ndarray:
    """x2 on the controller's surface s(x1, x2) = 0: s is x2 plus a function of x1, so x2 = -s(x1, 0).

    Evaluated with the kernel's own :func:`ftsmc.core.controllers.surface` (a plug-in law's with its
    own function), so the drawn curve is the one the controller uses ((15), (56) or (58)).
    """
    G, K = pack_gains(sc)
    ev = Evaluator(law(controller), G, K, channel)  # a plug-in law's own surface too
    return np.array([-ev.surface(float(x), 0.0)[0] for x in x1])
