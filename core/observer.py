"""The adaptive disturbance observer (18) with the two-layer adaptive gain (22)-(25), per channel.

``g`` and ``k`` are one channel's gains and coefficients as tuples (see :mod:`ftsmc.core.controllers`).
"""

from __future__ import annotations

from numba import njit

from .functions import fal, sig_pair, sign
from .layout import (
    ALPHA3,
    ALPHA4,
    BETA3,
    BETA4,
    DELTA0,
    EPS0,
    ETA0,
    ETA1,
    FAL_DEN,
    LAM,
    MU,
    PHI3,
    PHI4,
    PSI3,
    PSI4,
    V0,
    VD,
)


@njit(cache=True, inline="always")
def e_loop(e: float, g: tuple) -> float:
    """alpha3 sig(e)^psi3 + beta3 sig(e)^phi3, shared by phi' and Lambda in (18)."""
    high, low = sig_pair(e, g[PSI3], g[PHI3])
    return g[ALPHA3] * high + g[BETA3] * low


@njit(cache=True, inline="always")
def estimate_rate(lam: float, v: float, g: tuple) -> float:
    """D_hat' of (18)."""
    high, low = sig_pair(lam, g[PSI4], g[PHI4])
    return -g[ALPHA4] * high - g[BETA4] * low - v * sign(lam)


@njit(cache=True, inline="always")
def adaptive_rates(
    lam: float, v: float, v1: float, chi: float, g: tuple, k: tuple
) -> tuple[float, float, float, float]:
    """(v', v1', chi', epsilon) of the adaptive law (22)-(24)."""
    eps = v - abs(chi) / g[ETA0] - g[ETA1]
    dv = -(g[V0] + v1) * sign(eps)
    dv1 = g[VD] * abs(eps) if abs(eps) > g[EPS0] else 0.0
    dchi = g[LAM] * fal(-v * sign(lam) - chi, g[MU], g[DELTA0], k[FAL_DEN])
    return dv, dv1, dchi, eps
