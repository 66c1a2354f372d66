"""The built-in super-twisting law (core/controllers.py's STA branches) written as a plug-in law:
its traces must be the built-in's (tests/core/test_plugin_laws.py)."""

from numba import njit

import ftsmc
from ftsmc.core.functions import sig, sign


@njit
def surface(e1, g):  # s = e2 + c e1
    return g[0] * e1, g[0]


@njit
def reaching(s, w, g):  # k1 |s|^1/2 sign(s) - w
    return g[1] * sig(s, 0.5) - w


@njit
def state_rate(s, w, g):  # w' = -k2 sign(s)
    return -g[2] * sign(s)


ftsmc.register_law("sta_clone", gains=["smc_c", "sta_k1", "sta_k2"], surface=surface, reaching=reaching,
                   state_rate=state_rate, label="STA-CLONE", equation="super-twisting, as a plug-in")
