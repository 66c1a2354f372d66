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


# Where one pow can serve two powers of the same base, the quotient or the exponentials stay
# within a few units in the last place of pow's result; outside this range of the result (or
# of r) they could underflow or overflow where pow does not, so pow is used there.
_POW_SAFE_LO, _POW_SAFE_HI = 1e-280, 1e280


@njit(cache=True, inline="always")
def apow_slope(r: float, a: float) -> tuple[float, float]:
    """``(r**a, r**(a - 1))`` for r >= 0 with one pow: the second is the first divided by r.

    A power law and its slope (the surfaces' d/dx1 terms) share their base; a pow call costs
    about 24 ns here, a division about 1, and the quotient is within 2 eps of the exact power, as
    close as pow(r, a - 1) itself (whose a - 1 is rounded).
    """
    p = apow(r, a)
    if _POW_SAFE_LO < p < _POW_SAFE_HI and r > 0.0:
        return p, p / r
    return p, apow(r, a - 1.0)


@njit(cache=True, inline="always")
def apow_pair(r: float, a: float, b: float) -> tuple[float, float]:
    """``(r**a, r**b)`` for r >= 0 with one log and two exp (32 ns here) instead of two pow (48 ns).

    exp(a log r) carries log r's rounding times a: within 2 eps (1 + |a ln r|) of the exact power
    (tests/core/test_functions.py), e.g. 3e-14 relative at r = 1e-15 and a = 2.5, where pow is
    within an ulp; exponents 0 and 1 stay exact, as in :func:`apow`.
    """
    if a == 0.0 or a == 1.0 or b == 0.0 or b == 1.0 or not _POW_SAFE_LO < r < _POW_SAFE_HI:
        return apow(r, a), apow(r, b)
    lr = math.log(r)
    return math.exp(a * lr), math.exp(b * lr)


@njit(cache=True, inline="always")
def sig_pair(x: float, a: float, b: float) -> tuple[float, float]:
    """``(sig(x)^a, sig(x)^b)``, the two terms of a fast terminal law, by :func:`apow_pair`."""
    pa, pb = apow_pair(abs(x), a, b)
    sx = sign(x)
    return pa * sx, pb * sx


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
def omega0_pair(x: float, phi1: float, delta: float, varpi0: float, sigma0: float) -> tuple[float, float]:
    """(omega0(x1) of (13), d omega0 / d x1), which share their power of |x1|."""
    if abs(x) > delta:
        p, slope = apow_slope(abs(x), phi1)
        return p * sign(x), phi1 * slope
    return varpi0 * x + sigma0 * sig(x, 2.0), varpi0 + 2.0 * sigma0 * abs(x)


@njit(cache=True, inline="always")
def omega0(x: float, phi1: float, delta: float, varpi0: float, sigma0: float) -> float:
    """omega0(x1) of (13)."""
    return omega0_pair(x, phi1, delta, varpi0, sigma0)[0]


@njit(cache=True, inline="always")
def omega0_prime(x: float, phi1: float, delta: float, varpi0: float, sigma0: float) -> float:
    """d omega0 / d x1: finite everywhere, which is the point of the patch."""
    return omega0_pair(x, phi1, delta, varpi0, sigma0)[1]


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
def omega_pair(
    x: float, psi1: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float
) -> tuple[float, float]:
    """(omega(x1) of (16), d omega / d x1): sig(x1)^gamma1 outside delta, the sine patch inside;
    the slope is the factor of (36) *without* the trailing x2 (see docs/paper-notes.md)."""
    if abs(x) > delta:
        g1 = gamma(x, psi1, phi1)
        p, slope = apow_slope(abs(x), g1)
        return p * sign(x), g1 * slope
    p, slope = apow_slope(abs(x), theta)
    return varpi * math.sin(x) + sigma * p * sign(x), varpi * math.cos(x) + sigma * theta * slope


@njit(cache=True, inline="always")
def omega(x: float, psi1: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """omega(x1) of (16): sig(x1)^gamma1 outside delta, the sine patch inside."""
    return omega_pair(x, psi1, phi1, delta, theta, varpi, sigma)[0]


@njit(cache=True, inline="always")
def omega_prime(x: float, psi1: float, phi1: float, delta: float, theta: float, varpi: float, sigma: float) -> float:
    """d omega / d x1, the factor of (36) *without* the trailing x2 (see docs/paper-notes.md)."""
    return omega_pair(x, psi1, phi1, delta, theta, varpi, sigma)[1]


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
