"""Index layout shared by the Python configuration and the jitted kernel: every packed array's rows.

Numba treats module-level integers as compile-time constants, so the kernel reads gains as
``G[ALPHA1, c]`` at no cost. Each array has its own prefix, so a row cannot be read from the wrong
array by a slip of the name: gains (no prefix, the gain's own name), coefficients (no prefix),
``FLAG_`` option flags, ``ACT_`` actuator parameters, ``P_`` plant parameters, ``SIG_`` recorded
signals, ``X_`` resumable state, ``ACC_`` metric accumulators, ``LIM_`` metric limits, ``TERM_``
signal-term kinds.

The gain rows follow :data:`ftsmc.core.model.GAIN_NAMES` and the signal rows :data:`SIGNALS`:
:func:`check_rows` checks every position at import, so a reordered or swapped row cannot load.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numba import njit

from . import laws
from .laws import LAWS
from .model import GAIN_NAMES
from .plant_types import KERNEL_ARM, KERNEL_VDP


class LayoutError(RuntimeError):
    """A row constant that does not match its name's position (a programming error: fails the import)."""


def check_rows(what: str, names: Sequence[str], rows: Mapping[str, int]) -> None:
    """Raise :class:`LayoutError` unless ``rows`` maps exactly ``names``, in order, to 0, 1, 2, ...

    Checked without ``assert`` so that ``python -O`` checks it too.
    """
    if tuple(rows) != tuple(names):
        raise LayoutError(f"the {what} rows name {tuple(rows)}, not the {what}s {tuple(names)}")
    wrong = [f"{name} is row {rows[name]}, not {i}" for i, name in enumerate(names) if rows[name] != i]
    if wrong:
        raise LayoutError(f"{what} rows out of order: " + "; ".join(wrong))


# Gains G[gain, channel]: the constant of gain "name" is NAME (name.upper()).
(ALPHA1, ALPHA2, ALPHA3, ALPHA4,
 BETA1, BETA2, BETA3, BETA4,
 PSI1, PSI2, PSI3, PSI4,
 PHI1, PHI2, PHI3, PHI4,
 THETA, DELTA, DELTA0, V0, VD, EPS0, ETA0, ETA1, LAM, MU,
 SMC_C, SMC_K, SMC_EPS, STA_K1, STA_K2) = range(31)
N_GAINS = 31
check_rows("gain", GAIN_NAMES, {name: globals().get(name.upper(), -1) for name in GAIN_NAMES})
if len(GAIN_NAMES) != N_GAINS:
    raise LayoutError(f"N_GAINS is {N_GAINS}, but there are {len(GAIN_NAMES)} gains")

# Derived per-channel coefficients, computed once per run: the patched functions' (30)/(31) and
# fal's linear-zone denominator delta0^(1 - mu) (25), a pow the observer would otherwise repeat.
VARPI, SIGMA, VARPI0, SIGMA0, FAL_DEN = range(5)
N_COEFFS = 5


# The step loop hands one channel's gains to the controller and observer as tuples of floats, read
# as g[ALPHA1]: an array passed to an inlined helper costs an atomic reference-count increment and
# decrement per call, which numba cannot prune across the helpers' branches. The entries are
# spelled out: numba's to_fixed_tuple of a column view loops, and took twice the step's time.
# tests/core/test_layout.py checks that each tuple has every row.
@njit(cache=True, inline="always")
def gains_of(G: np.ndarray, c: int) -> tuple:
    """Channel ``c`` of the gain matrix G[gain, channel] as a tuple indexed by ALPHA1 ... STA_K2."""
    return (G[0, c], G[1, c], G[2, c], G[3, c], G[4, c], G[5, c], G[6, c], G[7, c], G[8, c], G[9, c],
            G[10, c], G[11, c], G[12, c], G[13, c], G[14, c], G[15, c], G[16, c], G[17, c], G[18, c],
            G[19, c], G[20, c], G[21, c], G[22, c], G[23, c], G[24, c], G[25, c], G[26, c], G[27, c],
            G[28, c], G[29, c], G[30, c])


@njit(cache=True, inline="always")
def coeffs_of(K: np.ndarray, c: int) -> tuple:
    """Channel ``c`` of the coefficients K[coeff, channel] as a tuple indexed by VARPI ... FAL_DEN."""
    return (K[0, c], K[1, c], K[2, c], K[3, c], K[4, c])


# Controllers and plants.
# The kernel branches on these constants; their values are the registry's ids (core/laws.py), checked
# here constant by constant (each named as its law's label) so that a renumbered law fails at import.
NFNTSMC, FNTSMC, NTSMC, SMC, SMC_BL, STA = 0, 1, 2, 3, 4, 5
#: Every registered law's id by name (core/laws.py's IDS itself: a plug-in law registered later is in it).
CONTROLLER_IDS = laws.IDS
assert all(globals()[x.label.replace("-", "_")] == x.id for x in LAWS), "core/laws.py ids and layout constants differ"
#: The laws with internal state (Law.state), as a bit mask of their ids: the kernel evaluates and
#: integrates the law-state rate only for these (the memoryless laws' steps stay as they were).
STATEFUL_LAWS = sum(1 << x.id for x in LAWS if x.state)
assert all(len(x.state) <= 1 for x in LAWS), "the kernel keeps one law-state row (X_W); a law with more needs more"
# The kernel's plant branches are the plant registry's (core/plant_types.py: PlantType.kernel_id).
VDP, ARM = KERNEL_VDP, KERNEL_ARM

# Signal terms, packed as (kind, amp, rate_or_angular_frequency, phase).
TERM_NONE, TERM_SIN, TERM_COS, TERM_EXP, TERM_CONST = range(5)
TERM_IDS = {"sin": TERM_SIN, "cos": TERM_COS, "exp": TERM_EXP, "const": TERM_CONST}

# Option flags flags[row] (int64).
(FLAG_OBSERVER, FLAG_LAMBDA_DIFF, FLAG_REACHING_PRINTED, FLAG_OMEGA_DOT_PRINTED, FLAG_FEEDFORWARD_PRINTED,
 FLAG_CORIOLIS_PRINTED, FLAG_GRAVITY_PRINTED, FLAG_DIST_ACCEL, FLAG_NOISE) = range(9)
# The real loop (ftsmc.core.model.RealLoop): integers, not only switches. FLAG_NS is the number
# of plant steps h per controller sample Ts (1: the controller runs every step, as the paper's
# continuous law does in the limit); FLAG_DELAY the input delay in controller samples.
(FLAG_NS, FLAG_DELAY, FLAG_ACTUATOR, FLAG_SENSOR, FLAG_POS_NOISE, FLAG_VEL_DIFF, FLAG_OBS_COMMANDED) = range(9, 16)
N_FLAGS = 16

# Actuator and sensor parameters A[row, channel] (inf / 0 when a limit is off).
# Rows: the |u| limit, the |du/dt| limit (per s), 1 - exp(-h/tau_a), the encoder step.
ACT_U_MAX, ACT_RATE_MAX, ACT_LAG, ACT_QUANTUM = range(4)
N_ACT = 4

# Plant parameters p[row] (ftsmc.core.plant_types.pack_params): the arm's (60), or the circuit's a, b (50).
P_M1, P_M2, P_L1, P_L2, P_J1, P_J2, P_G = range(7)
P_VDP_A, P_VDP_B = 0, 1
N_PLANT_PARAMS = 7

# Recorded signals out[signal, row, channel], per channel. Order matters only here and in
# ftsmc.core.trace; SIGNALS is this mapping's order, checked against the constants.
(SIG_X1, SIG_X2, SIG_XD1, SIG_XD2, SIG_E1, SIG_E2, SIG_S, SIG_U, SIG_D_EXT, SIG_D, SIG_D_DOT,
 SIG_D_HAT, SIG_LAMBDA, SIG_V, SIG_V1, SIG_CHI, SIG_EPS, SIG_U_CMD) = range(18)
SIGNAL_ROWS = {
    "x1": SIG_X1, "x2": SIG_X2, "xd1": SIG_XD1, "xd2": SIG_XD2, "e1": SIG_E1, "e2": SIG_E2, "s": SIG_S,
    "u": SIG_U, "d": SIG_D_EXT, "D": SIG_D, "D_dot": SIG_D_DOT, "D_hat": SIG_D_HAT, "Lambda": SIG_LAMBDA,
    "v": SIG_V, "v1": SIG_V1, "chi": SIG_CHI, "eps": SIG_EPS, "u_cmd": SIG_U_CMD,
}
SIGNALS: tuple[str, ...] = tuple(SIGNAL_ROWS)
check_rows("signal", SIGNALS, SIGNAL_ROWS)
N_SIGNALS = len(SIGNALS)

# Rows of the resumable state X[row, channel] the kernel reads and updates in place.
# Rows X_U_CMD ... X_EPS hold what the controller computed at its last sample (the zero-order hold),
# so a run resumed between two samples records and applies the same values; X_N_SAT / X_N_RATE
# count the plant steps in which the saturation / rate limit cut the actuator's output. Rows from
# N_STATE on are the input delay line (FLAG_DELAY rows, a ring indexed by the sample number).
# X_W is the law's internal state (core/laws.py's Law.state: STA's w), 0 for a memoryless law;
# appended last so that every other row keeps its number.
(X_Q, X_DQ, X_PHI, X_D_HAT, X_V, X_V1, X_CHI, X_E_PREV, X_D_PREV,
 X_U_CMD, X_U_TGT, X_U_APP, X_Y1_PREV, X_E1, X_E2, X_S, X_LAM, X_EPS, X_N_SAT, X_N_RATE, X_W) = range(21)
N_STATE = 21

# Kernel exit status.
OK, NONFINITE, EXPLODED = 0, 1, 2
#: |state| above this counts as divergence (rad, rad/s or circuit units).
STATE_LIMIT = 1e6

# Metric accumulators acc[row, channel] (ftsmc.core.metrics.fold_sample).
(ACC_N, ACC_T0, ACC_T_PREV, ACC_AE1, ACC_Q1, ACC_UU, ACC_IAE, ACC_ISE, ACC_ENERGY, ACC_UMAX, ACC_LP1, ACC_LP2,
 ACC_H, ACC_ALPHA, ACC_HF_SUM, ACC_HF_N, ACC_REACH, ACC_SETTLE, ACC_GAIN, ACC_V0, ACC_OBS_SUM, ACC_S_PREV,
 ACC_TOL_SEEN, ACC_ZERO) = range(24)
N_ACC = 24
# Metric limits lim[row, channel] (ftsmc.core.metrics.limits).
LIM_S_TOL, LIM_R1, LIM_R2, LIM_GAIN, LIM_CHATTER_FROM, LIM_TAU, LIM_A2, LIM_B2, LIM_PHI2 = range(9)
N_LIM = 9
