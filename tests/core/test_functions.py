"""The paper's piecewise functions: values, C1 continuity at delta, exact derivatives."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftsmc.core.functions import (
    apow_pair,
    apow_slope,
    fal,
    fal_den,
    gamma,
    kappa,
    omega,
    omega0,
    omega0_coeffs,
    omega0_prime,
    omega1,
    omega1_prime,
    omega_coeffs,
    omega_prime,
    sig,
    sig_pair,
)

phi_s = st.floats(0.05, 0.95)
delta_s = st.floats(0.005, 0.9)
theta_s = st.floats(1.05, 1.95)
psi_s = st.floats(1.1, 4.0)


def test_sig_is_odd_and_never_fractional_powers_a_negative() -> None:
    for x in (-2.5, -1e-9, 0.0, 1e-9, 2.5):
        for a in (0.3, 0.6, 1.0, 2.0):
            assert sig(x, a) == -sig(-x, a)
            assert math.isfinite(sig(x, a))
    assert sig(-8.0, 1.0 / 3.0) == -(8.0 ** (1.0 / 3.0))
    assert sig(0.0, 0.5) == 0.0


EPS = 2.0**-52


def exact_power(r: float, a: float) -> float:
    """r**a to 40 digits (decimal arithmetic on the floats' exact values), rounded to a float."""
    return float(Decimal(r) ** Decimal(a))


@settings(max_examples=300, deadline=None)
@given(st.floats(-16.0, 6.0), st.floats(0.05, 4.0), st.floats(0.05, 4.0))
def test_shared_powers_stay_within_rounding_of_the_exact_powers(log_r: float, a: float, b: float) -> None:
    """Two powers of one base from one log and two exp (apow_pair): within 2 eps (1 + |a ln r|) of
    the exact value (log r's rounding, times a); a power and its slope from one pow and a division
    (apow_slope): within 2 eps, as close as pow(r, a - 1) itself (whose a - 1 is rounded)."""
    with localcontext() as ctx:
        ctx.prec = 40
        r = 10.0**log_r
        for got, e in zip(apow_pair(r, a, b), (a, b)):
            assert abs(got / exact_power(r, e) - 1.0) <= 2.0 * EPS * (1.0 + abs(e * math.log(r)))
        p, slope = apow_slope(r, a)
        assert p == r**a
        assert abs(slope / float(Decimal(r) ** (Decimal(a) - 1)) - 1.0) <= 2.0 * EPS
        for x in (r, -r):
            sx = math.copysign(1.0, x)
            assert sig_pair(x, a, b) == (apow_pair(r, a, b)[0] * sx, apow_pair(r, a, b)[1] * sx)


def test_shared_powers_are_exact_where_pow_is_cheap_or_the_range_ends() -> None:
    """Exponents 0 and 1, r = 0 and results near under- or overflow use pow itself (the switched
    exponents kappa are exactly 1 near the origin, where a run spends most of its steps)."""
    for r in (0.0, 1e-300, 0.3, 7.0, 1e100):
        for a, b in ((1.0, 0.6), (0.6, 1.0), (0.0, 2.5), (2.5, 0.0)):
            assert apow_pair(r, a, b) == (r**a, r**b)
    for r, a in ((0.0, 1.5), (0.0, 1.0), (1e-200, 1.5), (1e200, 1.5), (1e-150, 2.0)):
        assert apow_slope(r, a) == (r**a, r ** (a - 1.0))
    assert apow_pair(1e-300, 0.7, 1.3) == (1e-300**0.7, 1e-300**1.3)
    assert sig_pair(0.0, 0.7, 1.3) == (0.0, 0.0)
    assert apow_slope(0.25, 1.0) == (0.25, 1.0)


def test_switched_exponents_of_lemma3() -> None:
    close = math.isclose
    assert close(kappa(2.0, 3.0), 3.0) and close(kappa(0.5, 3.0), 1.0) and close(kappa(-2.0, 3.0), 3.0)
    assert close(gamma(2.0, 3.0, 0.6), 3.0) and close(gamma(-0.5, 3.0, 0.6), 0.6)


def _one_sided(f, x0: float, h: float = 1e-7):
    """Values and slopes of f just left and right of x0."""
    left = (f(x0 - h), (f(x0 - h) - f(x0 - 2 * h)) / h)
    right = (f(x0 + h), (f(x0 + 2 * h) - f(x0 + h)) / h)
    return left, right


@settings(max_examples=60, deadline=None)
@given(phi1=phi_s, delta=delta_s, theta=theta_s, psi1=psi_s)
def test_patches_are_c1_at_delta(phi1: float, delta: float, theta: float, psi1: float) -> None:
    w0, s0 = omega0_coeffs(phi1, delta)
    w1, s1 = omega_coeffs(phi1, delta, theta)
    fns = {
        "omega0": (lambda x: omega0(x, phi1, delta, w0, s0), lambda x: omega0_prime(x, phi1, delta, w0, s0)),
        "omega1": (lambda x: omega1(x, phi1, delta, theta, w1, s1), lambda x: omega1_prime(x, phi1, delta, theta, w1, s1)),
        "omega": (lambda x: omega(x, psi1, phi1, delta, theta, w1, s1),
                  lambda x: omega_prime(x, psi1, phi1, delta, theta, w1, s1)),
    }
    for name, (f, df) in fns.items():
        for x0 in (delta, -delta):
            inner = x0 - math.copysign(1e-12, x0)
            outer = x0 + math.copysign(1e-12, x0)
            # value and exact derivative agree across the border
            assert math.isclose(f(inner), f(outer), rel_tol=1e-8, abs_tol=1e-10), name
            assert math.isclose(df(inner), df(outer), rel_tol=1e-6, abs_tol=1e-8), name
            assert math.isclose(f(outer), math.copysign(delta**phi1, x0), rel_tol=1e-9), name


@settings(max_examples=60, deadline=None)
@given(phi1=phi_s, delta=delta_s, theta=theta_s, psi1=psi_s, u=st.floats(-3.0, 3.0))
def test_derivatives_match_central_differences(phi1, delta, theta, psi1, u) -> None:
    x = u
    if min(abs(abs(x) - delta), abs(abs(x) - 1.0), abs(x)) < 1e-3:
        return  # a breakpoint: one-sided derivatives are checked above
    w0, s0 = omega0_coeffs(phi1, delta)
    w1, s1 = omega_coeffs(phi1, delta, theta)
    h = 1e-6 * max(1.0, abs(x))
    pairs = [
        (lambda y: omega0(y, phi1, delta, w0, s0), omega0_prime(x, phi1, delta, w0, s0)),
        (lambda y: omega1(y, phi1, delta, theta, w1, s1), omega1_prime(x, phi1, delta, theta, w1, s1)),
        (lambda y: omega(y, psi1, phi1, delta, theta, w1, s1), omega_prime(x, psi1, phi1, delta, theta, w1, s1)),
    ]
    for f, exact in pairs:
        numeric = (f(x + h) - f(x - h)) / (2 * h)
        assert math.isclose(numeric, exact, rel_tol=1e-4, abs_tol=1e-5)


def test_fig1_omega1_is_steeper_than_omega0_near_zero() -> None:
    """Fig. 1 (delta = 0.1, phi1 = 0.6, theta = 1.2): omega1 lies above omega0 on (0, delta)."""
    phi1, delta, theta = 0.6, 0.1, 1.2
    w0, s0 = omega0_coeffs(phi1, delta)
    w1, s1 = omega_coeffs(phi1, delta, theta)
    xs = np.linspace(1e-6, delta, 400)[:-1]
    o0 = np.array([omega0(x, phi1, delta, w0, s0) for x in xs])
    o1 = np.array([omega1(x, phi1, delta, theta, w1, s1) for x in xs])
    assert np.all(o1 > o0)
    # the slope at the origin is what "faster" means for x1' = -beta1 omega(x1)
    assert omega1_prime(0.0, phi1, delta, theta, w1, s1) > 2.0 * omega0_prime(0.0, phi1, delta, w0, s0)


@settings(max_examples=40, deadline=None)
@given(mu=st.floats(0.05, 0.95), delta0=st.floats(1e-3, 0.9))
def test_fal_is_continuous_at_delta0(mu: float, delta0: float) -> None:
    den = fal_den(mu, delta0)
    assert den == delta0 ** (1.0 - mu)  # the kernel's pow and Python's agree to the bit
    for d in (delta0, -delta0):
        assert math.isclose(fal(d * (1 - 1e-12), mu, delta0, den), fal(d * (1 + 1e-12), mu, delta0, den), rel_tol=1e-9)
    assert fal(0.0, mu, delta0, den) == 0.0
