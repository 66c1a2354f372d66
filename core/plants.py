"""The two plants of Section IV as jitted functions on packed parameter arrays.

Van der Pol circuit (50): ``x2' = -a x1 + b x2 (1 - x1^2) + u + d``.

Two-link manipulator (60): ``M(q) q'' + C(q, q') q' + G(q) = u + d``. The printed ``C`` and ``G``
are not the Lagrange equations of the printed ``M`` (energy is not conserved with u = d = 0, see
docs/paper-notes.md); the default here is the energy-consistent form

    h1 = -m2 l1 l2 sin(q2) (2 q1' q2' + q2'^2) + (m1 + m2) g l1 cos(q1) + m2 g l2 cos(q1 + q2)
    h2 =  m2 l1 l2 sin(q2) q1'^2                + m2 g l2 cos(q1 + q2)

with the potential ``V = (m1 + m2) g l1 sin(q1) + m2 g l2 sin(q1 + q2)`` (angles from the
horizontal). Flags select the printed C (velocity indices swapped) and the printed G1 (cos(q2)).
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numba import njit

from . import layout
from .jitcache import key_cache_on_sources
from .layout import P_G, P_J1, P_J2, P_L1, P_L2, P_M1, P_M2, P_VDP_A, P_VDP_B
from .model import ArmParams
from .plant_types import pack_params


@njit(cache=True, inline="always")
def param_tuple(p: np.ndarray) -> tuple:
    """A packed vector (N_PLANT_PARAMS entries) as a tuple of floats, which the functions below
    read as they read the array (the kernel's step loop passes tuples: see
    :func:`ftsmc.core.layout.gains_of`)."""
    return p[0], p[1], p[2], p[3], p[4], p[5], p[6]


@njit(cache=True, inline="always")
def vdp_drift(x1: float, x2: float, p: np.ndarray | tuple) -> float:
    """F(x) of (50); B(x) = 1."""
    return -p[P_VDP_A] * x1 + p[P_VDP_B] * x2 * (1.0 - x1 * x1)


@njit(cache=True, inline="always")
def arm_mass(q2: float, p: np.ndarray | tuple) -> tuple[float, float, float]:
    """Entries (M11, M12, M22) of the symmetric inertia matrix M(q) of (60)."""
    m1, m2, l1, l2 = p[P_M1], p[P_M2], p[P_L1], p[P_L2]
    c2 = math.cos(q2)
    m22 = m2 * l2 * l2
    m11 = (m1 + m2) * l1 * l1 + m22 + 2.0 * m2 * l1 * l2 * c2 + p[P_J1]
    m12 = m22 + m2 * l1 * l2 * c2
    return m11, m12, m22 + p[P_J2]


@njit(cache=True, inline="always")
def arm_bias(
    q1: float, q2: float, dq1: float, dq2: float, p: np.ndarray | tuple, coriolis_printed: bool, gravity_printed: bool
) -> tuple[float, float]:
    """h = C(q, q') q' + G(q) of (60)."""
    m1, m2, l1, l2, g = p[P_M1], p[P_M2], p[P_L1], p[P_L2], p[P_G]
    # cos(q1 + q2) from the sines and cosines of q1 and q2 (two sincos calls instead of a sincos
    # and two cos: 13 % of an arm step)
    sn1, cs1, sn2, cs2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    h = m2 * l1 * l2 * sn2
    if coriolis_printed:
        c1 = -h * dq1 * dq1 - 2.0 * h * dq1 * dq2
        c2 = h * dq2 * dq2
    else:
        c1 = -h * (2.0 * dq1 * dq2 + dq2 * dq2)
        c2 = h * dq1 * dq1
    g12 = m2 * g * l2 * (cs1 * cs2 - sn1 * sn2)
    g1 = (m1 + m2) * g * l1 * (cs2 if gravity_printed else cs1) + g12
    return c1 + g1, c2 + g12


@njit(cache=True, inline="always")
def solve2(m11: float, m12: float, m22: float, b1: float, b2: float) -> tuple[float, float]:
    """Solve the symmetric 2x2 system M a = b."""
    det = m11 * m22 - m12 * m12
    return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det


@njit(cache=True, inline="always")
def arm_accel(
    q1: float, q2: float, dq1: float, dq2: float, tau1: float, tau2: float,
    p: np.ndarray | tuple, coriolis_printed: bool, gravity_printed: bool,
) -> tuple[float, float]:
    """q'' = M^-1 (tau - C q' - G) of (60)."""
    m11, m12, m22 = arm_mass(q2, p)
    h1, h2 = arm_bias(q1, q2, dq1, dq2, p, coriolis_printed, gravity_printed)
    return solve2(m11, m12, m22, tau1 - h1, tau2 - h2)


@njit(cache=True)
def arm_energy(q1: float, q2: float, dq1: float, dq2: float, p: np.ndarray | tuple) -> float:
    """Kinetic plus potential energy of the arm, in J; constant along free motion of the default model."""
    m11, m12, m22 = arm_mass(q2, p)
    kinetic = 0.5 * (m11 * dq1 * dq1 + 2.0 * m12 * dq1 * dq2 + m22 * dq2 * dq2)
    potential = (p[P_M1] + p[P_M2]) * p[P_G] * p[P_L1] * math.sin(q1) + p[P_M2] * p[P_G] * p[P_L2] * math.sin(q1 + q2)
    return kinetic + potential


# The parameter rows are layout's constants, frozen into each compiled function: key the caches on both texts.
for _fn in (vdp_drift, arm_mass, arm_bias, solve2, arm_accel, arm_energy):
    key_cache_on_sources(_fn, sys.modules[__name__], layout)
del _fn


def arm_points(q1: np.ndarray, q2: np.ndarray, p: ArmParams) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and end-effector positions (x right, y up, metres) for joint angles from the horizontal."""
    elbow = np.stack([p.l1 * np.cos(q1), p.l1 * np.sin(q1)], axis=-1)
    tip = elbow + np.stack([p.l2 * np.cos(q1 + q2), p.l2 * np.sin(q1 + q2)], axis=-1)
    return elbow, tip


def free_swing_energy_drift(
    coriolis_printed: bool, gravity_printed: bool, t_end: float = 3.0, dt: float = 1e-3
) -> float:
    """Largest relative energy change of the default arm swinging freely (u = d = 0) under RK4.

    From q = (0.3, -0.7), q' = (1.5, -2): the energy-consistent C and G keep the energy to
    rounding; the printed C or G of (60) change it (docs/paper-notes.md).
    """
    p = pack_params(ArmParams())
    x = np.array([0.3, -0.7, 1.5, -2.0])

    def f(z: np.ndarray) -> np.ndarray:
        a1, a2 = arm_accel(z[0], z[1], z[2], z[3], 0.0, 0.0, p, coriolis_printed, gravity_printed)
        return np.array([z[2], z[3], a1, a2])

    e0 = arm_energy(x[0], x[1], x[2], x[3], p)
    worst = 0.0
    for _ in range(int(round(t_end / dt))):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, abs(arm_energy(x[0], x[1], x[2], x[3], p) - e0))
    return worst / abs(e0)
