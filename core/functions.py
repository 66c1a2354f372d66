"""The paper's scalar functions, jitted so the simulation kernel can inline them.

Every function here works on one scalar channel. Equation numbers refer to the paper
(`shared/paper.md`). The convention ``sig(x)^a = |x|^a sign(x)`` is used throughout, so a
negative number is never raised to a fractional power.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def sign(x: float) -> float:
    """sign(x) with sign(0) = 0, as in the paper's switched exponents."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, inline="always")
def apow(r: float, a: float) -> float:
    """``r ** a`` for r >= 0, with the exponents 1 and 0 taken exactly and without a pow call.

    The switched exponents kappa are exactly 1 near the origin, where a run spends most of its
    steps; pow(r, 1) = r and pow(r, 0) = 1 exactly, so the shortcut changes no result.
    """
    if a == 1.0:
        return r
    if a == 0.0:
        return 1.0
    return r**a


@njit(cache=True, inline="always")
def sig(x: float, a: float) -> float:
    """``sig(x)^a = |x|^a sign(x)``."""
    return apow(abs(x), a) * sign(x)


@njit(cache=True, inline="always")
def sat(x: float) -> float:
    """sat(x): x inside [-1, 1], sign(x) outside (the boundary layer's replacement for sign)."""
    if x > 1.0:
        return 1.0
    if x < -1.0:
        return -1.0
    return x


@njit(cache=True, inline="always")
def kappa(y: float, psi: float) -> float:
    """Switched exponent of Lemma 3: psi for |y| > 1, 1 for |y| < 1."""
    return 0.5 * (psi + 1.0) + 0.5 * (psi - 1.0) * sign(abs(y) - 1.0)


@njit(cache=True, inline="always")
def gamma(y: float, psi: float, phi: float) -> float:
    """Switched exponent of Lemma 3: psi for |y| > 1, phi for |y| < 1."""
    return 0.5 * (psi + phi) + 0.5 * (psi - phi) * sign(abs(y) - 1.0)


@njit(cache=True)
def omega0_coeffs(phi1: float, delta: float) -> tuple[float, float]:
    """(varpi0, sigma0) of (13): the quadratic patch of [37] that is C1 at |x1| = delta."""
    varpi0 = (2.0 - phi1) * delta ** (phi1 - 1.0)
    sigma0 = (phi1 - 1.0) * delta ** (phi1 - 2.0)
    return varpi0, sigma0


@njit(cache=True)
def omega_coeffs(phi1: float, delta: float, theta: float) -> tuple[float, float]:
    """(varpi, sigma) of (14) and (16): the sine patch that is C1 at |x1| = delta."""
    d_phi = delta**phi1
    varpi = (phi1 * d_phi - theta * d_phi) / (delta * math.cos(delta) - theta * math.sin(delta))
    sigma = (phi1 * delta ** (phi1 - 1.0) - varpi * math.cos(delta)) / (theta * delta ** (theta - 1.0))
    return varpi, sigma


@njit(cache=True, inline="always")
def omega0(x: float, phi1: float, delta: float, varpi0: float, sigma0: float) -> float:
    """omega0(x1) of (13)."""
    if abs(x) > delta:
        return sig(x, phi1)
    return varpi0 * x + sigma0 * sig(x, 2.0)


@njit(cache=True, inline="always")
def omega0_prime(x: float, phi1: float, delta: float, varpi0: float, sigma0: float) -> float:
    """d omega0 / d x1: finite everywhere, which is the point of the patch."""
    if abs(x) > delta:
        return phi1 * abs(x) ** (phi1 - 1.0)
    return varpi0 + 2.0 * sigma0 * abs(x)


@njit(cache=True, inline="always")
def omega1(x: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """omega1(x1) of (14)."""
    if abs(x) > delta:
        return sig(x, phi1)
    return varpi * math.sin(x) + sigma * sig(x, theta)


@njit(cache=True, inline="always")
def omega1_prime(x: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """d omega1 / d x1."""
    if abs(x) > delta:
        return phi1 * abs(x) ** (phi1 - 1.0)
    return varpi * math.cos(x) + sigma * theta * abs(x) ** (theta - 1.0)


@njit(cache=True, inline="always")
def omega(x: float, psi1: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """omega(x1) of (16): sig(x1)^gamma1 outside delta, the sine patch inside."""
    if abs(x) > delta:
        return sig(x, gamma(x, psi1, phi1))
    return varpi * math.sin(x) + sigma * sig(x, theta)


@njit(cache=True, inline="always")
def omega_prime(x: float, psi1: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """d omega / d x1, the factor of (36) *without* the trailing x2 (see docs/paper-notes.md)."""
    if abs(x) > delta:
        g1 = gamma(x, psi1, phi1)
        return g1 * abs(x) ** (g1 - 1.0)
    return varpi * math.cos(x) + sigma * theta * abs(x) ** (theta - 1.0)


@njit(cache=True)
def fal_den(mu: float, delta0: float) -> float:
    """delta0^(1 - mu): fal's slope in its linear zone is 1 / fal_den (jitted, so that it is the
    same pow, to the bit, as the kernel's)."""
    return delta0 ** (1.0 - mu)


@njit(cache=True, inline="always")
def fal(a: float, mu: float, delta0: float, den: float) -> float:
    """fal(a, mu, delta0) of (25): a power law outside delta0, linear inside, continuous at delta0;
    ``den`` is :func:`fal_den` (mu, delta0), computed once per run."""
    if abs(a) > delta0:
        return sig(a, mu)
    return a / den
