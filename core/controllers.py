"""Sliding surfaces and reaching laws of the four controllers, one channel at a time.

=========  =====================================  ==============================================
name       surface                                reaching law
=========  =====================================  ==============================================
NFNTSMC    (15): alpha1 sig^kappa1 + beta1 omega  (37): alpha2 sig^kappa2 + beta2 sig^gamma2
FNTSMC     (56): alpha1 sig^kappa1 + beta1 omega0 (57): alpha2 sig^kappa2 + beta2 sig^phi2
NTSMC      (58): alpha1 sig^psi1 + beta1 omega0   (59): alpha2 sig^psi2 + beta2 sig^phi2
SMC        e2 + c e1 (linear, classical)          K sign(s)
SMC-BL     e2 + c e1                              K sat(s / eps) (boundary layer)
STA        e2 + c e1                              k1 |s|^1/2 sign(s) - w,  w' = -k2 sign(s)
=========  =====================================  ==============================================

FNTSMC is the comparison law of the paper's reference [19] (Zhang, Tang and Guo 2018), NTSMC
that of [14] (Song, Song and Zhou 2016), as Section IV introduces them.

SMC and SMC-BL are the textbook baseline, not the paper's: with the same equivalent control (the
part of u that keeps s' = 0 for the nominal model) they show chattering, the boundary layer and
invariance to a matched disturbance once K exceeds it. Theorem 2 does not cover them.

STA is Levant's super-twisting algorithm on the same surface and equivalent control: its
discontinuity sits under an integral (w' = -k2 sign(s)), so u is continuous and s, s' reach 0 in
finite time when the gains dominate |D'| <= L (k2 > L is necessary; docs/paper-notes.md,
"Super-twisting", has the sufficient conditions). w is the law's state row (X_W): the kernel
advances it once per sample with :func:`law_state_rate`.

``g`` and ``k`` are one channel's gains and patch coefficients as tuples
(:func:`ftsmc.core.layout.gains_of`, :func:`~ftsmc.core.layout.coeffs_of`), read as ``g[ALPHA1]``.

NFNTSMC-ADO is NFNTSMC with the observer's estimate fed forward (38). The Van der Pol laws
(53)/(55) print ``beta2 sig(s)^phi2`` for NFNTSMC too; ``reaching_printed`` selects that form.
"""

from __future__ import annotations

from numba import njit

from .functions import apow_slope, gamma, kappa, omega0_pair, omega_pair, sat, sig, sign
from .layout import (
    ALPHA1,
    ALPHA2,
    BETA1,
    BETA2,
    DELTA,
    FNTSMC,
    NFNTSMC,
    PHI1,
    PHI2,
    PSI1,
    PSI2,
    SIGMA,
    SIGMA0,
    SMC,
    SMC_BL,
    SMC_C,
    SMC_EPS,
    SMC_K,
    STA,
    STA_K1,
    STA_K2,
    THETA,
    VARPI,
    VARPI0,
)


@njit(cache=True, inline="always")
def surface(ctrl: int, e1: float, e2: float, g: tuple, k: tuple) -> tuple[float, float, float]:
    """Sliding variable s and the two parts of its slope ds/de1, so that s' = e2' + (n_a + n_b) e2 (35).

    n_a is the alpha1 term's slope, n_b the beta1 term's (beta1 times omega'): (35)/(36) as printed
    put an extra x2 on the beta1 term only, so the kernel needs them apart.
    """
    if ctrl == SMC or ctrl == SMC_BL or ctrl == STA:
        return e2 + g[SMC_C] * e1, g[SMC_C], 0.0
    a1, b1, psi1, phi1, delta = g[ALPHA1], g[BETA1], g[PSI1], g[PHI1], g[DELTA]
    if ctrl == NFNTSMC:
        k1 = kappa(e1, psi1)
        w, dw = omega_pair(e1, psi1, phi1, delta, g[THETA], k[VARPI], k[SIGMA])
    else:
        k1 = kappa(e1, psi1) if ctrl == FNTSMC else psi1
        w, dw = omega0_pair(e1, phi1, delta, k[VARPI0], k[SIGMA0])
    p, slope = apow_slope(abs(e1), k1)
    s = e2 + a1 * p * sign(e1) + b1 * w
    return s, a1 * k1 * slope, b1 * dw


@njit(cache=True, inline="always")
def reaching(ctrl: int, s: float, g: tuple, reaching_printed: bool, w: float) -> float:
    """The reaching law's right-hand side with the sign flipped: s' = -reaching(s).

    ``w`` is the law's state (X_W): STA's integral term; the memoryless laws ignore it.
    """
    if ctrl == SMC:
        return g[SMC_K] * sign(s)
    if ctrl == SMC_BL:
        return g[SMC_K] * sat(s / g[SMC_EPS])
    if ctrl == STA:
        return g[STA_K1] * sig(s, 0.5) - w
    a2, b2, psi2, phi2 = g[ALPHA2], g[BETA2], g[PSI2], g[PHI2]
    if ctrl == NFNTSMC:
        low = phi2 if reaching_printed else gamma(s, psi2, phi2)
        return a2 * sig(s, kappa(s, psi2)) + b2 * sig(s, low)
    high = kappa(s, psi2) if ctrl == FNTSMC else psi2
    return a2 * sig(s, high) + b2 * sig(s, phi2)


@njit(cache=True, inline="always")
def law_state_rate(ctrl: int, s: float, w: float, g: tuple) -> float:
    """w', the rate of the law's state row X_W at a sample: STA's w' = -k2 sign(s), 0 for every other law."""
    if ctrl == STA:
        return -g[STA_K2] * sign(s)
    return 0.0
