"""A damped pendulum driven by a motor at its pivot, as an ftsmc plug-in (docs/plugins.md).

    m l² θ'' + b θ' + m g l sin θ = u + d        (θ from the downward vertical, u the motor torque)

Run it with ``ftsmc run examples/plugins/pendulum.json --plugin examples/plugins/pendulum.py``.
"""

import math

import numpy as np
from numba import njit

import ftsmc
from ftsmc import Param


@njit
def mass(q, p):  # M(q): the inertia about the pivot, kg m²
    m, length, b, g = p
    return (m * length * length,)


@njit
def bias(q, dq, p):  # h(q, q'): friction and gravity, N m
    m, length, b, g = p
    return (b * dq[0] + m * g * length * math.sin(q[0]),)


def chain(q, params):  # pivot and bob in metres (x right, z up), for the 3D view
    theta = q[:, 0]
    bob = np.stack([params.l * np.sin(theta), np.zeros_like(theta), -params.l * np.cos(theta)], axis=-1)
    return np.stack([np.zeros_like(bob), bob], axis=1)


ftsmc.register_plant(
    "pendulum", channels=1, mass=mass, bias=bias, chain=chain,
    params=[Param("m", 1.0, "kg", "mass of the bob"), Param("l", 0.5, "m", "length of the rod"),
            Param("b", 0.1, "N m s/rad", "viscous friction at the pivot"), Param("g", 9.81, "m/s^2", "gravity")],
    label="Damped pendulum", equation="m l² θ'' + b θ' + m g l sin θ = u + d",
    coordinates=("θ",), position_unit="rad", velocity_unit="rad/s", input_unit="N m", x0=(1.0, 0.0),
)
