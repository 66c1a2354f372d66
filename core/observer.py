"""The adaptive disturbance observer (18) with the two-layer adaptive gain (22)-(25), per channel."""

from __future__ import annotations

import numpy as np
from numba import njit

from .functions import fal, sig, sign
from .layout import (
    ALPHA3, ALPHA4, BETA3, BETA4, DELTA0, EPS0, ETA0, ETA1, FAL_DEN, LAM, MU, PHI3, PHI4, PSI3, PSI4, V0, VD,
)


@njit(cache=True, inline="always")
def e_loop(e: float, G: np.ndarray, c: int) -> float:
    """alpha3 sig(e)^psi3 + beta3 sig(e)^phi3, shared by phi' and Lambda in (18)."""
    return G[ALPHA3, c] * sig(e, G[PSI3, c]) + G[BETA3, c] * sig(e, G[PHI3, c])


@njit(cache=True, inline="always")
def estimate_rate(lam: float, v: float, G: np.ndarray, c: int) -> float:
    """D_hat' of (18)."""
    return -G[ALPHA4, c] * sig(lam, G[PSI4, c]) - G[BETA4, c] * sig(lam, G[PHI4, c]) - v * sign(lam)


@njit(cache=True, inline="always")
def adaptive_rates(
    lam: float, v: float, v1: float, chi: float, G: np.ndarray, K: np.ndarray, c: int
) -> tuple[float, float, float, float]:
    """(v', v1', chi', epsilon) of the adaptive law (22)-(24)."""
    eps = v - abs(chi) / G[ETA0, c] - G[ETA1, c]
    dv = -(G[V0, c] + v1) * sign(eps)
    dv1 = G[VD, c] * abs(eps) if abs(eps) > G[EPS0, c] else 0.0
    dchi = G[LAM, c] * fal(-v * sign(lam) - chi, G[MU, c], G[DELTA0, c], K[FAL_DEN, c])
    return dv, dv1, dchi, eps
