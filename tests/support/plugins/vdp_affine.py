"""The Van der Pol circuit (50) written as a plug-in (control-affine form): its traces must be the built-in's."""

from numba import njit

import ftsmc
from ftsmc import Param


@njit
def drift(q, dq, p):
    a, b = p
    return (-a * q[0] + b * dq[0] * (1.0 - q[0] * q[0]),)


@njit
def input_gain(q, p):
    return (1.0,)


ftsmc.register_plant("vdp_affine", channels=1, drift=drift, input_gain=input_gain,
                     params=[Param("a", 2.0), Param("b", 3.0)], coordinates=("x1",), x0=(1.0, 0.0))
