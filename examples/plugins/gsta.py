"""The generalized super-twisting algorithm (Moreno and Osorio 2012) as an ftsmc plug-in law (docs/plugins.md).

    s = e2 + c e1,   u_s = -k1 |s|^(1/2) sign(s) - k3 s + w,   w' = -k2 sign(s) - k4 s

Super-twisting (the built-in "sta") with linear terms added to both parts: k3 pulls a large |s| in
faster than the square root does, k4 adds a linear integral. It reads the built-in gains c, k1, k2
(``smc_c``, ``sta_k1``, ``sta_k2``) and declares two of its own.

Run it with ``ftsmc run vdp-test2 --plugin examples/plugins/gsta.py --add gsta,sta``.
"""

from numba import njit

import ftsmc
from ftsmc import Gain
from ftsmc.core.functions import sig, sign


@njit
def surface(e1, g):  # sigma(e1) = c e1 and its slope: s = e2 + c e1
    return g[0] * e1, g[0]


@njit
def reaching(s, w, g):  # s' = -r: r = k1 sig(s)^1/2 + k3 s - w
    c, k1, k2, k3, k4 = g
    return k1 * sig(s, 0.5) + k3 * s - w


@njit
def state_rate(s, w, g):  # w' = -k2 sign(s) - k4 s
    c, k1, k2, k3, k4 = g
    return -k2 * sign(s) - k4 * s


ftsmc.register_law(
    "gsta", label="GSTA", surface=surface, reaching=reaching, state_rate=state_rate,
    gains=["smc_c", "sta_k1", "sta_k2",
           Gain("gsta_k3", 2.0, symbol="k3", equation="u = … − k3 s (generalized STA)",
                meaning="linear term of the continuous part: a faster pull from a large |s|"),
           Gain("gsta_k4", 1.0, symbol="k4", equation="w' = … − k4 s (generalized STA)",
                meaning="linear term of the integral: w also integrates s")],
    equation="generalized super-twisting: s = e2 + c e1, u = eq. control − k1 |s|^½ sign(s) − k3 s + w, "
             "w' = − k2 sign(s) − k4 s",
    hint="generalized super-twisting (Moreno and Osorio 2012; not in the paper)",
)
