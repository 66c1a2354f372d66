"""The two-link arm (60) (the energy-consistent C and G) written as a two-channel plug-in (mechanism form)."""

import math

from numba import njit

import ftsmc
from ftsmc import Param


@njit
def mass(q, p):
    m1, m2, l1, l2, j1, j2, g = p
    c2 = math.cos(q[1])
    m22 = m2 * l2 * l2
    m11 = (m1 + m2) * l1 * l1 + m22 + 2.0 * m2 * l1 * l2 * c2 + j1
    m12 = m22 + m2 * l1 * l2 * c2
    return (m11, m12, m12, m22 + j2)


@njit
def bias(q, dq, p):
    m1, m2, l1, l2, j1, j2, g = p
    h = m2 * l1 * l2 * math.sin(q[1])
    g12 = m2 * g * l2 * math.cos(q[0] + q[1])
    return (-h * (2.0 * dq[0] * dq[1] + dq[1] * dq[1]) + (m1 + m2) * g * l1 * math.cos(q[0]) + g12,
            h * dq[0] * dq[0] + g12)


ftsmc.register_plant("arm_mechanism", channels=2, mass=mass, bias=bias, x0=(0.5, -0.5, 0.0, 0.0),
                     params=[Param(n, v) for n, v in (("m1", 0.5), ("m2", 1.5), ("l1", 1.0), ("l2", 0.8),
                                                      ("J1", 5.0), ("J2", 5.0), ("g", 9.8))],
                     position_unit="rad", velocity_unit="rad/s", input_unit="N m")
