"""The sampled-data closed loop: one jitted, allocation-free step loop for both plants.

At each plant step k (t = k h, h = dt) the loop, when k is a controller sample (every Ts = n h),
measures the state (noise on positions and velocities, encoder quantization, velocities from
finite differences: all optional), evaluates the control law, the observer (18) and the adaptive
law (22)-(24) once and holds them; at every plant step it passes the command through the actuator
(input delay, first-order lag, rate limit, saturation: all optional), folds the step into the
metrics (:func:`ftsmc.core.metrics.fold_sample`), records the trace's samples, advances the
observer (and the law's state row, STA's w) one Euler step of Ts at a sample and the plant one RK4
step of h with the applied u held.
With every option off (n = 1) it is the loop of the paper, sampled at h.
Configuration (gains, flags, signals) arrives as packed arrays built by :mod:`ftsmc.core.simulate`.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import types
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from numba import njit
from numba.np.unsafe.ndarray import to_fixed_tuple

from . import controllers, functions, laws, layout, metrics, observer, plant_types, plants, plugin_dynamics
from .controllers import law_state_rate, reaching, surface
from .jitcache import key_cache_on_sources
from .layout import (
    ACT_LAG,
    ACT_QUANTUM,
    ACT_RATE_MAX,
    ACT_U_MAX,
    ARM,
    EXPLODED,
    FLAG_ACTUATOR,
    FLAG_CORIOLIS_PRINTED,
    FLAG_DELAY,
    FLAG_DIST_ACCEL,
    FLAG_FEEDFORWARD_PRINTED,
    FLAG_GRAVITY_PRINTED,
    FLAG_LAMBDA_DIFF,
    FLAG_NOISE,
    FLAG_NS,
    FLAG_OBS_COMMANDED,
    FLAG_OBSERVER,
    FLAG_OMEGA_DOT_PRINTED,
    FLAG_POS_NOISE,
    FLAG_REACHING_PRINTED,
    FLAG_SENSOR,
    FLAG_VEL_DIFF,
    N_STATE,
    NONFINITE,
    OK,
    SIG_CHI,
    SIG_D,
    SIG_D_DOT,
    SIG_D_EXT,
    SIG_D_HAT,
    SIG_E1,
    SIG_E2,
    SIG_EPS,
    SIG_LAMBDA,
    SIG_S,
    SIG_U,
    SIG_U_CMD,
    SIG_V,
    SIG_V1,
    SIG_X1,
    SIG_X2,
    SIG_XD1,
    SIG_XD2,
    STATE_LIMIT,
    STATEFUL_LAWS,
    TERM_CONST,
    TERM_COS,
    TERM_EXP,
    TERM_SIN,
    X_CHI,
    X_D_HAT,
    X_D_PREV,
    X_DQ,
    X_E1,
    X_E2,
    X_E_PREV,
    X_EPS,
    X_LAM,
    X_N_RATE,
    X_N_SAT,
    X_PHI,
    X_Q,
    X_S,
    X_U_APP,
    X_U_CMD,
    X_U_TGT,
    X_V,
    X_V1,
    X_W,
    X_Y1_PREV,
    coeffs_of,
    gains_of,
)
from .metrics import fold_sample, limits_of
from .observer import adaptive_rates, e_loop, estimate_rate
from .plant_types import PlantType
from .plants import arm_accel, arm_bias, arm_mass, param_tuple, solve2, vdp_drift


@njit(cache=True, inline="always")
def signal(terms: np.ndarray, c: int, t: float) -> tuple[float, float, float]:
    """Value and first two time derivatives of a sum of sin/cos/exp/const terms."""
    y = 0.0
    dy = 0.0
    ddy = 0.0
    for k in range(terms.shape[1]):
        kind = terms[c, k, 0]
        amp = terms[c, k, 1]
        w = terms[c, k, 2]
        ph = terms[c, k, 3]
        if kind == TERM_SIN:
            sn = math.sin(w * t + ph)
            cs = math.cos(w * t + ph)
            y += amp * sn
            dy += amp * w * cs
            ddy -= amp * w * w * sn
        elif kind == TERM_COS:
            sn = math.sin(w * t + ph)
            cs = math.cos(w * t + ph)
            y += amp * cs
            dy -= amp * w * sn
            ddy -= amp * w * w * cs
        elif kind == TERM_EXP:
            ex = amp * math.exp(-w * t)
            y += ex
            dy -= w * ex
            ddy += w * w * ex
        elif kind == TERM_CONST:
            y += amp
    return y, dy, ddy


@njit(cache=True, inline="always")
def signal_value(terms: np.ndarray, c: int, t: float) -> float:
    """The value of :func:`signal` alone (the same operations, so the same number), at half the cost."""
    y = 0.0
    for k in range(terms.shape[1]):
        kind = terms[c, k, 0]
        amp = terms[c, k, 1]
        if kind == TERM_SIN:
            y += amp * math.sin(terms[c, k, 2] * t + terms[c, k, 3])
        elif kind == TERM_COS:
            y += amp * math.cos(terms[c, k, 2] * t + terms[c, k, 3])
        elif kind == TERM_EXP:
            y += amp * math.exp(-terms[c, k, 2] * t)
        elif kind == TERM_CONST:
            y += amp
    return y


@njit(cache=True, inline="always")
def params_at(t: float, t_load: float, p: tuple, p_load: tuple) -> tuple:
    """The simulated plant's parameters at time t: the load change acts from t_load on."""
    return p_load if t >= t_load else p


#: True only in a plug-in plant's copy of the kernel (:func:`kernel_for`), whose globals also bind
#: ``_plug_accel`` and ``_plug_control`` to the plant's adapters (core/plugin_dynamics.py). numba
#: reads a global as a constant and prunes the branch it decides before typing: the built-in
#: kernel never types the plug-in's calls, a plug-in's copy never types the built-ins' formulas
#: (whose parameter tuples are not its own).
PLUGIN_KERNEL = False
# Declared for the type checker only: no such global exists in this module (see above).
_plug_accel: Any
_plug_control: Any


@njit(cache=True, inline="always")
def true_accel(
    plant: int, q1: float, q2: float, dq1: float, dq2: float, u1: float, u2: float,
    d1: float, d2: float, p: tuple, cor: bool, grav: bool, dist_accel: bool,
) -> tuple[float, float]:
    """Acceleration of the simulated (true) plant under held input u and disturbance d(t) = (d1, d2);
    ``p`` is the plant's parameter tuple (:func:`~ftsmc.core.plants.param_tuple`) in effect then."""
    if PLUGIN_KERNEL:
        if dist_accel:
            a1, a2 = _plug_accel(q1, q2, dq1, dq2, u1, u2, p)  # noqa: F821 - kernel_for binds it
            return a1 + d1, a2 + d2
        return _plug_accel(q1, q2, dq1, dq2, u1 + d1, u2 + d2, p)  # noqa: F821 - kernel_for binds it
    if plant == ARM:
        if dist_accel:
            a1, a2 = arm_accel(q1, q2, dq1, dq2, u1, u2, p, cor, grav)
            return a1 + d1, a2 + d2
        return arm_accel(q1, q2, dq1, dq2, u1 + d1, u2 + d2, p, cor, grav)
    return vdp_drift(q1, dq1, p) + u1 + d1, 0.0


@njit(cache=True, inline="always")
def nominal_accel(
    plant: int, q1: float, q2: float, dq1: float, dq2: float, u1: float, u2: float,
    p_nom: tuple, cor: bool, grav: bool,
) -> tuple[float, float]:
    """f(x) + b(x) u of the nominal model (the observer's and controller's view)."""
    if PLUGIN_KERNEL:
        return _plug_accel(q1, q2, dq1, dq2, u1, u2, p_nom)  # noqa: F821 - kernel_for binds it
    if plant == ARM:
        return arm_accel(q1, q2, dq1, dq2, u1, u2, p_nom, cor, grav)
    return vdp_drift(q1, dq1, p_nom) + u1, 0.0


def _rebound(fn: Any, namespace: dict[str, Any], qualname: str | None = None) -> Any:
    """A copy of the plain function ``fn`` whose globals are ``namespace`` (same code, same source lines)."""
    copy = types.FunctionType(fn.__code__, namespace, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = qualname or fn.__qualname__
    copy.__doc__ = fn.__doc__
    return copy


#: helper dispatcher's id -> its LLVM-inlined copy: a leaf called by several helpers is compiled once.
_LLVM_COPIES: dict[int, Any] = {}


def _llvm_inlined(helper: Any) -> Any:
    """The helper of an ``inline="always"`` dispatcher compiled on its own and inlined by LLVM.

    numba's IR inlining types and lowers a helper's body again at every call site: with the
    control law, the plant, the observer, the signals and the metrics inlined so, a cold compile
    of the kernel took 27 s of CPU (numba's inlining, typing and SSA passes; LLVM about 4 s). Each
    helper here is compiled once (0.2-0.9 s) and marked alwaysinline for LLVM (forceinline), so
    the step loop is the same code as before (same speed, same traces to the bit); left to LLVM's
    own cost model, RK4's four calls of the plant stayed calls and a step took 11-18 % longer.
    The ``inline="always"`` dispatchers the helper calls (the functions of (13)-(16), the plant's
    M(q), ...) are copied the same way, through the helper's globals, so that each is typed once
    for the kernel rather than inside every helper that calls it (a cold compile 1.5 s shorter).
    error_model="numpy" is the kernel's: a division by zero gives inf or NaN inside the helper
    too, as it did inlined. Not cached: the copies compile only with the kernel, whose cache entry
    holds their code. Other callers (``metrics.fold``, the views, the tests) keep the cached,
    numba-inlined originals.
    """
    copy = _LLVM_COPIES.get(id(helper))
    if copy is None:
        fn = helper.py_func
        # A snapshot, so that the copies' rebinding leaves the module's own names alone; every
        # name a helper calls is defined before this module makes its copies.
        namespace = dict(fn.__globals__)
        for name in fn.__code__.co_names:
            callee = namespace.get(name)
            if getattr(callee, "targetoptions", {}).get("inline") == "always":
                namespace[name] = _llvm_inlined(callee)
        copy = njit(error_model="numpy", forceinline=True)(_rebound(fn, namespace))
        _LLVM_COPIES[id(helper)] = copy
    return copy


_surface = _llvm_inlined(surface)
_reaching = _llvm_inlined(reaching)
_law_state_rate = _llvm_inlined(law_state_rate)
_true_accel = _llvm_inlined(true_accel)
_nominal_accel = _llvm_inlined(nominal_accel)
_e_loop = _llvm_inlined(e_loop)
_adaptive_rates = _llvm_inlined(adaptive_rates)
_estimate_rate = _llvm_inlined(estimate_rate)
_signal = _llvm_inlined(signal)
_signal_value = _llvm_inlined(signal_value)
_fold_sample = _llvm_inlined(fold_sample)
_params_at = _llvm_inlined(params_at)
_arm_bias = _llvm_inlined(arm_bias)
_arm_mass = _llvm_inlined(arm_mass)
_solve2 = _llvm_inlined(solve2)
_vdp_drift = _llvm_inlined(vdp_drift)


# error_model="numpy": a division by zero gives inf or NaN (which the loop reports as NONFINITE)
# instead of raising; without the raising branches numba can prune the metric accumulator's
# reference counting inside the step loop.
@njit(cache=True, nogil=True, error_model="numpy")
def run_kernel(
    plant: int,
    ctrl: int,
    flags: np.ndarray,
    G: np.ndarray,
    K: np.ndarray,
    p_true: np.ndarray,
    p_load: np.ndarray,
    t_load: float,
    p_nom: np.ndarray,
    dist: np.ndarray,
    des: np.ndarray,
    A: np.ndarray,
    X: np.ndarray,
    k0: int,
    dt: float,
    n_eval: int,
    advance_last: bool,
    stride: int,
    noise: np.ndarray,
    out: np.ndarray,
    tout: np.ndarray,
    row0: int,
    acc: np.ndarray,
    lim: np.ndarray,
) -> tuple[int, int, int]:
    """Evaluate the loop at plant steps k0 ... k0 + n_eval - 1, advancing the state ``X`` in place.

    Arrays (float64 unless said; rows named in :mod:`ftsmc.core.layout`; nc = G.shape[1], the
    channels, 1 or 2; the run-independent ones come from :func:`ftsmc.core.simulate.pack`):

    - ``flags`` (N_FLAGS,) int64, rows FLAG_*; ``G`` (N_GAINS, nc) gains; ``K`` (N_COEFFS, nc)
      derived coefficients (VARPI ... FAL_DEN);
    - ``p_true``, ``p_load``, ``p_nom`` (N_PLANT_PARAMS,), rows P_*: the simulated plant before
      and from ``t_load`` on, and the controller's and observer's nominal model;
    - ``dist``, ``des`` (nc, terms, 4): the disturbance d(t) and the desired x_d(t) as terms
      (TERM_* kind, amplitude, rate or angular frequency, phase);
    - ``A`` (N_ACT, 2), rows ACT_*; ``X`` (N_STATE + delay, 2), rows X_* then the delay line;
    - ``noise`` (steps, 2, nc) from step k0 on, or (1, 2, nc) when there is none;
    - ``out`` (N_SIGNALS, rows, nc), rows SIG_*; ``tout`` (rows,);
    - ``acc`` (N_ACC, nc), rows ACC_*, and ``lim`` (N_LIM, nc), rows LIM_*; (0, 0) for no metrics.

    ``X[row, channel]`` (rows in ftsmc.core.layout: X_Q ... X_N_RATE, then the delay line) is the
    resumable state, so a run can be continued chunk by chunk with new gains or flags in between
    (live mode). The state is advanced after every evaluation except the last one when
    ``advance_last`` is false (a whole run then ends with a recorded sample at t_final).
    ``out[signal, row, channel]`` and ``tout[row]`` are filled from row ``row0`` on every ``stride``
    evaluations (signal-major, so that each signal of a trace is a contiguous view); ``noise[step, kind,
    channel]`` holds the velocity (kind 0) and position (kind 1) noise of each step when it is on.
    Every evaluation is folded into the metric accumulators ``acc`` (limits ``lim``, see
    :func:`ftsmc.core.metrics.fold_sample`) whatever the stride, so the metrics come from every
    step without a buffer of every step; an ``acc`` with no columns folds nothing (live windows).

    The controller, observer and adaptive law run at the plant steps that are multiples of
    ``flags[FLAG_NS]`` (Ts = FLAG_NS dt) and are held in between; the actuator (delay line, lag, rate
    limit, saturation: ``A``) acts at every plant step, and RK4 integrates the plant with the
    applied input held over each step.

    Returns (status, evaluations done, rows written); status is OK, NONFINITE or EXPLODED
    (|state| > STATE_LIMIT).
    """
    nc = G.shape[1]
    do_fold = acc.shape[1] > 0
    use_obs = flags[FLAG_OBSERVER] != 0
    lam_diff = flags[FLAG_LAMBDA_DIFF] != 0
    reach_pr = flags[FLAG_REACHING_PRINTED] != 0
    omdot_pr = flags[FLAG_OMEGA_DOT_PRINTED] != 0
    ff_pr = flags[FLAG_FEEDFORWARD_PRINTED] != 0
    has_noise = flags[FLAG_NOISE] != 0
    cor, grav = flags[FLAG_CORIOLIS_PRINTED] != 0, flags[FLAG_GRAVITY_PRINTED] != 0
    dist_accel = flags[FLAG_DIST_ACCEL] != 0
    ns = max(1, flags[FLAG_NS])
    delay = flags[FLAG_DELAY]
    has_act = flags[FLAG_ACTUATOR] != 0
    has_sens = flags[FLAG_SENSOR] != 0
    pos_noise = flags[FLAG_POS_NOISE] != 0
    vel_diff = flags[FLAG_VEL_DIFF] != 0
    obs_cmd = flags[FLAG_OBS_COMMANDED] != 0
    # The observer's input differs from the u just computed: re-evaluate its model with it.
    shaped_input = has_act or delay > 0 or obs_cmd
    dtc = ns * dt  # the controller's sample time Ts (exactly dt when ns = 1)
    # Only a law with internal state (core/laws.py's Law.state) evaluates and integrates its rate:
    # a memoryless law's step does no extra work, and its X_W row stays 0.
    law_state = (STATEFUL_LAWS >> ctrl) & 1 != 0
    exact_model = p_true.shape == p_nom.shape  # the simulated plant is the controller's model
    for i in range(p_true.shape[0]):
        exact_model = exact_model and p_true[i] == p_nom[i]
    # The loop reads the parameters as tuples of floats: an array handed to an inlined helper
    # costs an atomic reference-count increment and decrement per call (a quarter of an arm
    # step's time when the four RK4 stages each took three arrays).
    pt, pl, pn = param_tuple(p_true), param_tuple(p_load), param_tuple(p_nom)

    # Views into the resumable state; channel 2 stays zero for the circuit.
    q = X[X_Q]
    dq = X[X_DQ]
    phi = X[X_PHI]
    d_hat = X[X_D_HAT]
    v = X[X_V]
    v1 = X[X_V1]
    chi = X[X_CHI]
    e_prev = X[X_E_PREV]
    d_prev = X[X_D_PREV]
    u_cmd = X[X_U_CMD]
    u_tgt = X[X_U_TGT]
    u = X[X_U_APP]
    y1_prev = X[X_Y1_PREV]
    w_law = X[X_W]  # the law's state (STA's w); stays 0 for a memoryless law
    y1 = np.zeros(2)
    y2 = np.zeros(2)
    a_cmd = np.zeros(2)
    rates = np.zeros((5, 2))  # phi', D_hat', v', v1', chi'
    w_rate = np.zeros(2)  # the law state's rate, from the sample's s
    row = row0
    status = OK
    k = 0
    m1 = m2 = 0.0
    # The next multiple of the stride: counted, as a 64-bit kk % stride costs tens of cycles a step.
    next_record = -(-k0 // stride) * stride
    t_next = -1.0  # the time of d_next, the disturbance already evaluated (none yet: t >= 0)
    d_next = (0.0, 0.0)
    for k in range(n_eval):
        kk = k0 + k
        t = kk * dt
        first = kk == 0
        sample = ns == 1 or kk % ns == 0
        # every stride-th evaluation, and the last of a run, so a trace ends at t_final
        on_stride = kk == next_record
        if on_stride:
            next_record += stride
        record = row < tout.shape[0] and (on_stride or (k == n_eval - 1 and not advance_last))
        h1 = h2 = m11 = m12 = m22 = 0.0
        if sample:
            for c in range(nc):
                if has_sens:
                    yq = q[c] + (noise[k, 1, c] if pos_noise else 0.0)
                    if A[ACT_QUANTUM, c] > 0.0:
                        yq = A[ACT_QUANTUM, c] * math.floor(yq / A[ACT_QUANTUM, c] + 0.5)
                    y1[c] = yq
                    if vel_diff:
                        # The first sample has no predecessor: it reads the initial velocity.
                        y2[c] = dq[c] if first else (yq - y1_prev[c]) / dtc
                    else:
                        y2[c] = dq[c] + (noise[k, 0, c] if has_noise else 0.0)
                    y1_prev[c] = yq
                else:
                    y1[c] = q[c]
                    y2[c] = dq[c] + (noise[k, 0, c] if has_noise else 0.0)

            # Control law, evaluated once per sample on the measurement.
            for c in range(nc):
                xd, dxd, ddxd = _signal(des, c, t)
                e1 = y1[c] - xd
                e2 = y2[c] - dxd
                g, kc = gains_of(G, c), coeffs_of(K, c)
                s, n_a, n_b = _surface(ctrl, e1, e2, g, kc)
                r = _reaching(ctrl, s, g, reach_pr, w_law[c])
                if law_state:
                    w_rate[c] = _law_state_rate(ctrl, s, w_law[c], g)
                shaped = (n_a + n_b * (e2 if omdot_pr else 1.0)) * e2
                a_cmd[c] = (dxd if ff_pr else ddxd) - d_hat[c] - shaped - r
                X[X_E1, c] = e1
                X[X_E2, c] = e2
                X[X_S, c] = s
                if record:
                    out[SIG_XD1, row, c] = xd
                    out[SIG_XD2, row, c] = dxd
            if PLUGIN_KERNEL:
                u_cmd[0], u_cmd[1] = _plug_control(y1[0], y1[1], y2[0], y2[1], a_cmd[0], a_cmd[1], pn)  # noqa: F821 - kernel_for binds it
                m1, m2 = _plug_accel(y1[0], y1[1], y2[0], y2[1], u_cmd[0], u_cmd[1], pn)  # noqa: F821 - kernel_for binds it
            elif plant == ARM:
                h1, h2 = _arm_bias(y1[0], y1[1], y2[0], y2[1], pn, cor, grav)
                m11, m12, m22 = _arm_mass(y1[1], pn)
                u_cmd[0] = h1 + m11 * a_cmd[0] + m12 * a_cmd[1]
                u_cmd[1] = h2 + m12 * a_cmd[0] + m22 * a_cmd[1]
                # The nominal model at the measurement, from the terms just computed (as nominal_accel would).
                m1, m2 = _solve2(m11, m12, m22, u_cmd[0] - h1, u_cmd[1] - h2)
            else:
                f0 = _vdp_drift(y1[0], y2[0], pn)
                u_cmd[0] = a_cmd[0] - f0
                m1, m2 = f0 + u_cmd[0], 0.0
            # The input delay line: the actuator receives the command of `delay` samples ago
            # (zero before the first one arrives).
            if delay > 0:
                slot = N_STATE + (kk // ns) % delay
                for c in range(nc):
                    u_tgt[c] = X[slot, c]
                    X[slot, c] = u_cmd[c]
            else:
                for c in range(nc):
                    u_tgt[c] = u_cmd[c]
            if not has_act:
                for c in range(nc):
                    u[c] = u_tgt[c]
        elif record:
            for c in range(nc):
                xd, dxd = _signal(des, c, t)[:2]
                out[SIG_XD1, row, c] = xd
                out[SIG_XD2, row, c] = dxd

        # The actuator, at every plant step: first-order lag, then rate limit, then saturation.
        # The output stays within u_max and moves at most rate_max dt per step.
        if has_act:
            for c in range(nc):
                x = u[c] + A[ACT_LAG, c] * (u_tgt[c] - u[c])
                step = A[ACT_RATE_MAX, c] * dt
                if x - u[c] > step:
                    x = u[c] + step
                    X[X_N_RATE, c] += 1.0
                elif u[c] - x > step:
                    x = u[c] - step
                    X[X_N_RATE, c] += 1.0
                u_max = A[ACT_U_MAX, c]
                if x > u_max:
                    x = u_max
                    X[X_N_SAT, c] += 1.0
                elif x < -u_max:
                    x = -u_max
                    X[X_N_SAT, c] += 1.0
                u[c] = x

        if sample and shaped_input:
            # The observer sees the applied input (default), or the command (to show windup).
            w0 = u_cmd[0] if obs_cmd else u[0]
            w1 = u_cmd[1] if obs_cmd else u[1]
            if PLUGIN_KERNEL:
                m1, m2 = _plug_accel(y1[0], y1[1], y2[0], y2[1], w0, w1, pn)  # noqa: F821 - kernel_for binds it
            elif plant == ARM:
                m1, m2 = _solve2(m11, m12, m22, w0 - h1, w1 - h2)
            else:
                m1 = _vdp_drift(y1[0], y2[0], pn) + w0

        # True acceleration (also RK4's first stage) and the lumped disturbance D it implies.
        if t != t_next:
            d_next = (_signal_value(dist, 0, t), _signal_value(dist, 1, t) if nc > 1 else 0.0)
        d_t = d_next
        # The measurement is the state and u the command: the nominal model's terms are reusable.
        ideal = sample and not has_noise and not has_sens and not shaped_input
        if PLUGIN_KERNEL:
            a1, a2 = _true_accel(plant, q[0], q[1], dq[0], dq[1], u[0], u[1], d_t[0], d_t[1],
                                _params_at(t, t_load, pt, pl), cor, grav, dist_accel)
        elif ideal and exact_model and t < t_load:
            # The plant is the nominal model at the measured state: reuse its terms (same numbers).
            if plant != ARM:
                a1, a2 = m1 + d_t[0], 0.0
            elif dist_accel:
                a1, a2 = m1 + d_t[0], m2 + d_t[1]
            else:
                a1, a2 = _solve2(m11, m12, m22, (u[0] + d_t[0]) - h1, (u[1] + d_t[1]) - h2)
        else:
            a1, a2 = _true_accel(plant, q[0], q[1], dq[0], dq[1], u[0], u[1], d_t[0], d_t[1],
                                _params_at(t, t_load, pt, pl), cor, grav, dist_accel)
        if ideal:
            n1, n2 = m1, m2  # the measurement is the state
        else:
            n1, n2 = _nominal_accel(plant, q[0], q[1], dq[0], dq[1], u[0], u[1], pn, cor, grav)
        lumped = (a1 - n1, a2 - n2)
        measured_model = (m1, m2)
        true_acc = (a1, a2)

        for c in range(nc):
            if sample:
                lam = 0.0
                eps = 0.0
                if use_obs:
                    g, kc = gains_of(G, c), coeffs_of(K, c)
                    e = phi[c] - y2[c]
                    loop = _e_loop(e, g)
                    dphi = measured_model[c] + d_hat[c] - loop
                    if lam_diff:
                        e_dot = 0.0 if first else (e - e_prev[c]) / dtc
                    else:
                        e_dot = dphi - true_acc[c]
                    e_prev[c] = e
                    lam = e_dot + loop
                    dv, dv1, dchi, eps = _adaptive_rates(lam, v[c], v1[c], chi[c], g, kc)
                    rates[0, c] = dphi
                    rates[1, c] = _estimate_rate(lam, v[c], g)
                    rates[2, c] = dv
                    rates[3, c] = dv1
                    rates[4, c] = dchi
                X[X_LAM, c] = lam
                X[X_EPS, c] = eps
            d_dot = 0.0 if first else (lumped[c] - d_prev[c]) / dt
            if record:
                out[SIG_X1, row, c] = q[c]
                out[SIG_X2, row, c] = dq[c]
                out[SIG_E1, row, c] = X[X_E1, c]
                out[SIG_E2, row, c] = X[X_E2, c]
                out[SIG_S, row, c] = X[X_S, c]
                out[SIG_U, row, c] = u[c]
                out[SIG_U_CMD, row, c] = u_cmd[c]
                out[SIG_D_EXT, row, c] = d_t[c]
                out[SIG_D, row, c] = lumped[c]
                out[SIG_D_DOT, row, c] = d_dot
                out[SIG_D_HAT, row, c] = d_hat[c]
                out[SIG_LAMBDA, row, c] = X[X_LAM, c]
                out[SIG_V, row, c] = v[c]
                out[SIG_V1, row, c] = v1[c]
                out[SIG_CHI, row, c] = chi[c]
                out[SIG_EPS, row, c] = X[X_EPS, c]
            if do_fold:
                _fold_sample(acc, limits_of(lim, c), c, t, X[X_E1, c], X[X_E2, c], u[c], v[c], X[X_S, c], d_hat[c],
                            lumped[c], d_dot)
            d_prev[c] = lumped[c]
        if record:
            tout[row] = t
            row += 1
        if k == n_eval - 1 and not advance_last:
            k += 1
            break

        # Observer: one Euler step over the sample time.
        if use_obs and sample:
            for c in range(nc):
                phi[c] += dtc * rates[0, c]
                d_hat[c] += dtc * rates[1, c]
                v[c] += dtc * rates[2, c]
                v1[c] += dtc * rates[3, c]
                chi[c] += dtc * rates[4, c]
        # The law's state, like the observer's: one Euler step over the sample time.
        if law_state and sample:
            for c in range(nc):
                w_law[c] += dtc * w_rate[c]

        # Plant: one RK4 step with u held; stage one is the acceleration computed above.
        # Stages two and three share d(t + h).
        h = 0.5 * dt
        p_h = _params_at(t + h, t_load, pt, pl)  # each stage sees the load of its own time
        d_h = (_signal_value(dist, 0, t + h), _signal_value(dist, 1, t + h) if nc > 1 else 0.0)
        # RK4's last stage is at t + dt, most often exactly the next step's k dt: then the next
        # step reuses it (the same argument, so the same number).
        t_next = t + dt
        d_next = (_signal_value(dist, 0, t_next), _signal_value(dist, 1, t_next) if nc > 1 else 0.0)
        d_dt = d_next
        k1q0, k1q1, k1v0, k1v1 = dq[0], dq[1], a1, a2
        k2q0, k2q1 = dq[0] + h * k1v0, dq[1] + h * k1v1
        k2v0, k2v1 = _true_accel(plant, q[0] + h * k1q0, q[1] + h * k1q1, k2q0, k2q1, u[0], u[1],
                                d_h[0], d_h[1], p_h, cor, grav, dist_accel)
        k3q0, k3q1 = dq[0] + h * k2v0, dq[1] + h * k2v1
        k3v0, k3v1 = _true_accel(plant, q[0] + h * k2q0, q[1] + h * k2q1, k3q0, k3q1, u[0], u[1],
                                d_h[0], d_h[1], p_h, cor, grav, dist_accel)
        k4q0, k4q1 = dq[0] + dt * k3v0, dq[1] + dt * k3v1
        k4v0, k4v1 = _true_accel(plant, q[0] + dt * k3q0, q[1] + dt * k3q1, k4q0, k4q1, u[0], u[1],
                                d_dt[0], d_dt[1], _params_at(t_next, t_load, pt, pl), cor, grav,
                                dist_accel)
        w = dt / 6.0
        q[0] += w * (k1q0 + 2.0 * k2q0 + 2.0 * k3q0 + k4q0)
        dq[0] += w * (k1v0 + 2.0 * k2v0 + 2.0 * k3v0 + k4v0)
        if nc > 1:
            q[1] += w * (k1q1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1)
            dq[1] += w * (k1v1 + 2.0 * k2v1 + 2.0 * k3v1 + k4v1)

        worst = 0.0
        finite = True
        for c in range(nc):
            for z in (q[c], dq[c], u[c], d_hat[c], v[c]):
                if not math.isfinite(z):
                    finite = False
            worst = max(worst, abs(q[c]), abs(dq[c]))
        if not finite:
            status = NONFINITE
            break
        if worst > STATE_LIMIT:
            status = EXPLODED
            break
    else:
        k = n_eval
    return status, k, row - row0


# laws: the kernel freezes layout.STATEFUL_LAWS, which the registry's Law.state decides.
#: The modules whose text the kernel inlines or freezes (its cache key); a plug-in's copy adds its own.
INLINED = (sys.modules[__name__], controllers, functions, laws, layout, metrics, observer, plants)
key_cache_on_sources(run_kernel, *INLINED)


# --- a plug-in plant's kernel ---------------------------------------------------------------------

#: One kernel per plant declaration and plug-in law (a reloaded, edited plug-in is a new
#: declaration, with a kernel of its own).
_PLUGIN_KERNELS: dict[tuple[int, int], tuple[PlantType, Any, Any]] = {}


def _fixed_tuple(n: int) -> Any:
    """``p -> (p[0], ..., p[n - 1])`` for the plug-in's n parameters (read once per kernel call)."""
    size = n

    def param_tuple_n(p: np.ndarray) -> tuple:
        return to_fixed_tuple(p, size)  # type: ignore[call-arg]

    return njit(inline="always")(param_tuple_n)


def _modules_of(functions: Any) -> list[ModuleType] | None:
    """The modules of a plug-in's functions, or None when one has no readable file (a notebook's
    cell): then its kernel is compiled for this process only, never cached."""
    out: list[ModuleType] = []
    for _, fn in functions:
        mod = sys.modules.get(getattr(fn, "__module__", "") or "")
        path = getattr(mod, "__file__", None)
        if mod is None or not path or not os.path.isfile(path):
            return None
        if mod not in out:
            out.append(mod)
    return out


def kernel_for(t: PlantType, ctrl: int = 0) -> Any:
    """The kernel that simulates plant ``t`` under the law whose id is ``ctrl``: :func:`run_kernel`
    for the two built-in plants under the built-in laws; otherwise a copy of it (same code) whose
    globals bind the plug-in plant's adapters (core/plugin_dynamics.py) and the plug-in law's
    helpers (core/plugin_laws.py), compiled on first use and cached on disk, keyed on every
    source it inlines (the plug-ins' files included)."""
    x = laws.by_id(ctrl) if ctrl >= len(laws.LAWS) else None
    own_law = x is not None and not x.builtin
    if t.builtin and not own_law:
        return run_kernel
    # by identity: step_kernel asks at every chunk, and a frozen dataclass hashes all its fields
    key = (-1 if t.builtin else id(t), ctrl if own_law else -1)  # one copy serves both built-in plants
    got = _PLUGIN_KERNELS.get(key)
    if got is not None and (t.builtin or got[0] is t) and got[1] is (x if own_law else None):
        return got[2]
    namespace = dict(globals())
    # numba names a cache entry by the function's file and qualname: the plant's kind, the law's
    # name and gain rows, and a digest of the plug-ins' texts keep two plug-ins (or two versions of one)
    # apart, while the same text loaded from another place (a Dask worker's copy) finds the entry
    # compiled here.
    digest = hashlib.sha256()
    parts: list[str] = []
    functions: list[Any] = []
    if not t.builtin:
        assert t.dynamics is not None
        namespace.update(PLUGIN_KERNEL=True, _plug_accel=t.dynamics.accel, _plug_control=t.dynamics.control,
                         param_tuple=_fixed_tuple(t.dynamics.n_params))
        for name, helper in (("_true_accel", true_accel), ("_nominal_accel", nominal_accel)):
            namespace[name] = njit(error_model="numpy", forceinline=True)(_rebound(helper.py_func, namespace))
        parts.append(t.kind)
        functions += t.dynamics.functions
    if own_law:
        assert x is not None
        from .plugin_laws import kernel_helpers  # noqa: PLC0415 - it imports this module's neighbours

        namespace.update(kernel_helpers(x))
        parts.append(x.name)
        digest.update(f"law {x.name} {x.functions.rows}".encode())  # not its id: the copy's code ignores it
        functions += x.functions.functions
    digest.update(" ".join(parts).encode())
    own = _modules_of(functions)
    for mod in own or ():
        # the module's name too: the cached code imports it by name when it loads
        digest.update(mod.__name__.encode() + b"\0" + Path(str(mod.__file__)).read_bytes())
    if own is None:
        digest.update(f"{id(t)} {id(x)}".encode())
    py = _rebound(run_kernel.py_func, namespace, qualname=f"run_kernel__{'_'.join(parts)}_{digest.hexdigest()[:12]}")
    kernel = njit(cache=own is not None, nogil=True, error_model="numpy")(py)
    if own is not None:
        from . import plugin_laws  # noqa: PLC0415

        key_cache_on_sources(kernel, *INLINED, plant_types, plugin_dynamics, plugin_laws, *own)
    # the declarations kept alive: their ids are not reused meanwhile
    _PLUGIN_KERNELS[key] = (t, x if own_law else None, kernel)
    return kernel
