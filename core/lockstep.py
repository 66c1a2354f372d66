"""The lockstep batch kernel: many runs of one scenario advanced together, step by step.

A gain map simulates hundreds of runs that differ only in their gains (and initial state): the
same plant, disturbance, desired trajectory, time step and length. :func:`run_lockstep` advances
all of them one plant step at a time, its state in structure-of-arrays form (every array is
``A[row, c * R + r]`` for channel c of run r of R: a row is contiguous over the runs), so that

- what every run shares is computed once per step for all of them: the desired x_d(t) and the
  disturbance d(t) at the step and at RK4's half and full steps (sin/cos/exp calls), the plant's
  parameters in effect;
- the loop over runs is a stream of independent chains, which the core overlaps, and whose
  branch-free parts the compiler vectorizes.

The step of each run is the single-run kernel's (:func:`ftsmc.core.kernel.run_kernel`, the
reference) in its ideal loop, spelled with the same helpers (the sliding surface and reaching law
of core/controllers.py, the observer (18) and adaptive law (22)-(24) of core/observer.py, the
plants of core/plants.py, the metric fold of core/metrics.py) on the same arguments in the same
order: no formula is restated here, and every number equals the reference's to the bit (the
helpers' pow, exp and sin are the same scalar libm calls; tests/core/test_lockstep.py checks the
accumulators of both plants and every law, with and without the observer, exactly).

Scope (:func:`covers`): the ideal loop of the paper, i.e. the controller at every plant step
(ns = 1), no actuator, no sensor model, no input delay, no measurement noise, the observer fed the
applied input. Everything else (the real loop's options) goes to the per-run kernel: the batch
engine (:func:`ftsmc.core.batch.run_batch`) sends a variant here only when its run is covered and
enough variants share the rest of the scenario (:func:`group_key`), and simulates the others one by
one as before. No trace is recorded: a map reads only the metric accumulators.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import kernel
from .jitcache import key_cache_on_sources
from .kernel import (
    _adaptive_rates,
    _e_loop,
    _estimate_rate,
    _fold_sample,
    _law_state_rate,
    _reaching,
    _signal,
    _signal_value,
    _surface,
    _true_accel,
    params_at,
)
from .laws import law
from .layout import (
    ACC_ALPHA,
    ACC_H,
    ACC_T_PREV,
    ARM,
    CONTROLLER_IDS,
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
    LIM_TAU,
    N_ACC,
    N_COEFFS,
    N_GAINS,
    N_LIM,
    N_STATE,
    NONFINITE,
    OK,
    STATE_LIMIT,
    STATEFUL_LAWS,
    X_CHI,
    X_D_HAT,
    X_D_PREV,
    X_DQ,
    X_E1,
    X_E2,
    X_E_PREV,
    X_EPS,
    X_LAM,
    X_PHI,
    X_Q,
    X_S,
    X_U_APP,
    X_U_CMD,
    X_U_TGT,
    X_V,
    X_V1,
    X_W,
    coeffs_of,
    gains_of,
)
from .metrics import MetricSettings, StepMetrics, filter_alpha, limits, limits_of, new_accumulator
from .model import Run, Scenario
from .plant_types import plant_type
from .plants import arm_bias, arm_mass, param_tuple, solve2, vdp_drift
from .simulate import CANCEL_CHUNK, Cancelled, Packed, initial_state, pack_flags

__all__ = ["LockstepResult", "covers", "group_key", "run_lockstep", "simulate_lockstep"]

#: The flags the lockstep kernel requires to be 0 (FLAG_NS to be 1): the real loop's options.
_REAL_LOOP_FLAGS = (FLAG_DELAY, FLAG_ACTUATOR, FLAG_SENSOR, FLAG_NOISE, FLAG_POS_NOISE, FLAG_OBS_COMMANDED)


# error_model="numpy" as the reference kernel's: a division by zero gives inf or NaN (reported as
# NONFINITE) instead of raising.
@njit(cache=True, nogil=True, error_model="numpy")
def run_lockstep(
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
    X: np.ndarray,
    k0: int,
    dt: float,
    n_eval: int,
    advance_last: bool,
    acc: np.ndarray,
    lim: np.ndarray,
    live: np.ndarray,
    n_live: int,
    status: np.ndarray,
    steps: np.ndarray,
) -> int:
    """Evaluate the ideal loop of every live run at plant steps k0 ... k0 + n_eval - 1, in place.

    R runs (``live.shape[0]``), nc channels (dist.shape[0]); column ``c * R + r`` is channel c of
    run r in every per-run array: ``G`` (N_GAINS, >= nc R), ``K`` (N_COEFFS, >= nc R), ``X``
    (N_STATE, >= 2 R: the circuit's channel 1 stays 0, as in the reference), ``acc`` (N_ACC, >= nc R),
    ``lim`` (N_LIM, >= nc R); the rows may be longer (:func:`_width`).
    The run-independent ones are the reference kernel's (:func:`~ftsmc.core.kernel.run_kernel`):
    ``flags``, the plant parameters, ``dist`` and ``des``.

    ``live[:n_live]`` lists the runs still going; a run whose state becomes non-finite or exceeds
    STATE_LIMIT gets ``status[r]`` (NONFINITE, EXPLODED) and ``steps[r]`` (the evaluations done,
    counted from step 0 as the reference counts them) and leaves the list. Returns the new n_live.
    The state is advanced after every evaluation except the last one when ``advance_last`` is
    false. The caller checks :func:`covers` (the kernel assumes the ideal loop: ns = 1 and none of
    the real loop's options).
    """
    R = live.shape[0]
    nc = dist.shape[0]
    use_obs = flags[FLAG_OBSERVER] != 0
    lam_diff = flags[FLAG_LAMBDA_DIFF] != 0
    reach_pr = flags[FLAG_REACHING_PRINTED] != 0
    omdot_pr = flags[FLAG_OMEGA_DOT_PRINTED] != 0
    ff_pr = flags[FLAG_FEEDFORWARD_PRINTED] != 0
    cor, grav = flags[FLAG_CORIOLIS_PRINTED] != 0, flags[FLAG_GRAVITY_PRINTED] != 0
    dist_accel = flags[FLAG_DIST_ACCEL] != 0
    ns = 1
    dtc = ns * dt  # the reference's Ts: the same product, so the same number
    law_state = (STATEFUL_LAWS >> ctrl) & 1 != 0
    exact_model = p_true.shape == p_nom.shape
    for i in range(p_true.shape[0]):
        exact_model = exact_model and p_true[i] == p_nom[i]
    pt, pl, pn = param_tuple(p_true), param_tuple(p_load), param_tuple(p_nom)

    # The per-step values every run shares, per channel: x_d and its derivatives, d(t).
    xd = np.zeros(2)
    dxd = np.zeros(2)
    ddxd = np.zeros(2)
    # One run's scratch, per channel: the command's acceleration, the law state's and the
    # observer's rates (phi', D_hat', v', v1', chi').
    a_cmd = np.zeros(2)
    w_rate = np.zeros(2)
    rates = np.zeros((5, 2))
    t_next = -1.0
    d_next = (0.0, 0.0)
    for k in range(n_eval):
        if n_live == 0:
            break
        kk = k0 + k
        t = kk * dt
        first = kk == 0
        last = k == n_eval - 1 and not advance_last
        for c in range(nc):
            xd[c], dxd[c], ddxd[c] = _signal(des, c, t)
        if t != t_next:
            d_next = (_signal_value(dist, 0, t), _signal_value(dist, 1, t) if nc > 1 else 0.0)
        d_t = d_next
        h = 0.5 * dt
        p_t = params_at(t, t_load, pt, pl)
        p_h = params_at(t + h, t_load, pt, pl)
        t_next = t + dt
        p_dt = params_at(t_next, t_load, pt, pl)
        d_h = (_signal_value(dist, 0, t + h), _signal_value(dist, 1, t + h) if nc > 1 else 0.0)
        d_dt = (_signal_value(dist, 0, t_next), _signal_value(dist, 1, t_next) if nc > 1 else 0.0)
        nominal_now = exact_model and t < t_load
        # The metric filter's factor for this step's spacing, which every run shares (the same t
        # before): set here once, fold_sample finds its spacing unchanged and reads it.
        shared_h = 0.0
        shared_alpha = 0.0
        if not first:
            shared_h = t - acc[ACC_T_PREV, live[0]]
            shared_alpha = filter_alpha(shared_h, lim[LIM_TAU, live[0]])
        dropped = 0
        for j in range(n_live):
            r = live[j]
            # Control law on the measurement (the state itself: y = (q, dq + 0.0) as the reference has it).
            for c in range(nc):
                col = c * R + r
                e1 = X[X_Q, col] - xd[c]
                e2 = (X[X_DQ, col] + 0.0) - dxd[c]
                g, kc = gains_of(G, col), coeffs_of(K, col)
                s, n_a, n_b = _surface(ctrl, e1, e2, g, kc)
                rr = _reaching(ctrl, s, g, reach_pr, X[X_W, col])
                if law_state:
                    w_rate[c] = _law_state_rate(ctrl, s, X[X_W, col], g)
                shaped = (n_a + n_b * (e2 if omdot_pr else 1.0)) * e2
                a_cmd[c] = (dxd[c] if ff_pr else ddxd[c]) - X[X_D_HAT, col] - shaped - rr
                X[X_E1, col] = e1
                X[X_E2, col] = e2
                X[X_S, col] = s
            c0, c1 = r, R + r
            q0, q1 = X[X_Q, c0], X[X_Q, c1]
            dq0, dq1 = X[X_DQ, c0], X[X_DQ, c1]
            y20, y21 = dq0 + 0.0, dq1 + 0.0
            h1 = h2 = m11 = m12 = m22 = 0.0
            if plant == ARM:
                h1, h2 = arm_bias(q0, q1, y20, y21, pn, cor, grav)
                m11, m12, m22 = arm_mass(q1, pn)
                u0 = h1 + m11 * a_cmd[0] + m12 * a_cmd[1]
                u1 = h2 + m12 * a_cmd[0] + m22 * a_cmd[1]
                m1, m2 = solve2(m11, m12, m22, u0 - h1, u1 - h2)
            else:
                f0 = vdp_drift(q0, y20, pn)
                u0 = a_cmd[0] - f0
                u1 = X[X_U_CMD, c1]
                m1, m2 = f0 + u0, 0.0
            X[X_U_CMD, c0], X[X_U_CMD, c1] = u0, u1
            X[X_U_TGT, c0], X[X_U_TGT, c1] = u0, u1
            X[X_U_APP, c0], X[X_U_APP, c1] = u0, u1
            if nominal_now:
                # The plant is the nominal model at the measured state: the reference reuses its terms.
                if plant != ARM:
                    a1, a2 = m1 + d_t[0], 0.0
                elif dist_accel:
                    a1, a2 = m1 + d_t[0], m2 + d_t[1]
                else:
                    a1, a2 = solve2(m11, m12, m22, (u0 + d_t[0]) - h1, (u1 + d_t[1]) - h2)
            else:
                a1, a2 = _true_accel(plant, q0, q1, dq0, dq1, u0, u1, d_t[0], d_t[1], p_t, cor, grav, dist_accel)
            lumped = (a1 - m1, a2 - m2)
            measured_model = (m1, m2)
            true_acc = (a1, a2)
            y2 = (y20, y21)
            u_app = (u0, u1)
            for c in range(nc):
                col = c * R + r
                lam = 0.0
                eps = 0.0
                if use_obs:
                    g, kc = gains_of(G, col), coeffs_of(K, col)
                    e = X[X_PHI, col] - y2[c]
                    loop = _e_loop(e, g)
                    dphi = measured_model[c] + X[X_D_HAT, col] - loop
                    if lam_diff:
                        e_dot = 0.0 if first else (e - X[X_E_PREV, col]) / dtc
                    else:
                        e_dot = dphi - true_acc[c]
                    X[X_E_PREV, col] = e
                    lam = e_dot + loop
                    dv, dv1, dchi, eps = _adaptive_rates(lam, X[X_V, col], X[X_V1, col], X[X_CHI, col], g, kc)
                    rates[0, c] = dphi
                    rates[1, c] = _estimate_rate(lam, X[X_V, col], g)
                    rates[2, c] = dv
                    rates[3, c] = dv1
                    rates[4, c] = dchi
                X[X_LAM, col] = lam
                X[X_EPS, col] = eps
                d_dot = 0.0 if first else (lumped[c] - X[X_D_PREV, col]) / dt
                if not first:
                    acc[ACC_H, col] = shared_h
                    acc[ACC_ALPHA, col] = shared_alpha
                _fold_sample(acc, limits_of(lim, col), col, t, X[X_E1, col], X[X_E2, col], u_app[c], X[X_V, col],
                             X[X_S, col], X[X_D_HAT, col], lumped[c], d_dot)
                X[X_D_PREV, col] = lumped[c]
            if last:
                continue

            for c in range(nc):
                col = c * R + r
                if use_obs:
                    X[X_PHI, col] += dtc * rates[0, c]
                    X[X_D_HAT, col] += dtc * rates[1, c]
                    X[X_V, col] += dtc * rates[2, c]
                    X[X_V1, col] += dtc * rates[3, c]
                    X[X_CHI, col] += dtc * rates[4, c]
                if law_state:
                    X[X_W, col] += dtc * w_rate[c]

            # RK4 with u held, stage one the acceleration above (the reference's stages, in its order).
            k1q0, k1q1, k1v0, k1v1 = dq0, dq1, a1, a2
            k2q0, k2q1 = dq0 + h * k1v0, dq1 + h * k1v1
            k2v0, k2v1 = _true_accel(plant, q0 + h * k1q0, q1 + h * k1q1, k2q0, k2q1, u0, u1,
                                     d_h[0], d_h[1], p_h, cor, grav, dist_accel)
            k3q0, k3q1 = dq0 + h * k2v0, dq1 + h * k2v1
            k3v0, k3v1 = _true_accel(plant, q0 + h * k2q0, q1 + h * k2q1, k3q0, k3q1, u0, u1,
                                     d_h[0], d_h[1], p_h, cor, grav, dist_accel)
            k4q0, k4q1 = dq0 + dt * k3v0, dq1 + dt * k3v1
            k4v0, k4v1 = _true_accel(plant, q0 + dt * k3q0, q1 + dt * k3q1, k4q0, k4q1, u0, u1,
                                     d_dt[0], d_dt[1], p_dt, cor, grav, dist_accel)
            w = dt / 6.0
            X[X_Q, c0] = q0 + w * (k1q0 + 2.0 * k2q0 + 2.0 * k3q0 + k4q0)
            X[X_DQ, c0] = dq0 + w * (k1v0 + 2.0 * k2v0 + 2.0 * k3v0 + k4v0)
            if plant == ARM:
                X[X_Q, c1] = q1 + w * (k1q1 + 2.0 * k2q1 + 2.0 * k3q1 + k4q1)
                X[X_DQ, c1] = dq1 + w * (k1v1 + 2.0 * k2v1 + 2.0 * k3v1 + k4v1)

            worst = 0.0
            finite = True
            for c in range(nc):
                col = c * R + r
                for z in (X[X_Q, col], X[X_DQ, col], X[X_U_APP, col], X[X_D_HAT, col], X[X_V, col]):
                    if not math.isfinite(z):
                        finite = False
                worst = max(worst, abs(X[X_Q, col]), abs(X[X_DQ, col]))
            if not finite or worst > STATE_LIMIT:
                status[r] = NONFINITE if not finite else EXPLODED
                steps[r] = kk  # the reference's count: the evaluations before the failing one's advance
                live[j] = -1
                dropped += 1
        if dropped:
            n = 0
            for j in range(n_live):
                if live[j] >= 0:
                    live[n] = live[j]
                    n += 1
            n_live = n
        if last:
            break
        d_next = d_dt
    return n_live


# this module, then every source the kernel inlines (kernel.INLINED, kernel.py among them), by name
key_cache_on_sources(run_lockstep, sys.modules[__name__], *sorted(kernel.INLINED, key=lambda m: m.__name__))


def warm_lockstep() -> float:
    """Compile (or load from numba's cache) the lockstep kernel on a short run of the first warm
    preset (core/dask.py's :data:`~ftsmc.core.dask.WARM_PRESETS`): one signature serves every plant
    and law. Returns the seconds spent."""
    from .dask import warm_scenarios  # noqa: PLC0415 - the one list of warm-up scenarios
    from .simulate import pack  # noqa: PLC0415

    t0 = time.perf_counter()
    sc = warm_scenarios()[0]
    run = next(r for r in sc.runs if covers(sc, r))
    simulate_lockstep([(sc, run, pack(sc))] * 2)
    return time.perf_counter() - t0


def covers(sc: Scenario, run: Run) -> bool:
    """Whether the lockstep kernel simulates ``run`` of ``sc``: a built-in plant and law (it has no
    plug-in plant's or law's branch: core/kernel.py's ``kernel_for``) and the ideal loop (ns = 1
    and none of the real loop's options: actuator, sensor, delay, noise, the observer fed the command)."""
    if not plant_type(sc.plant.kind).builtin or not law(run.controller).builtin:
        return False
    flags = pack_flags(sc, run)
    return bool(flags[FLAG_NS] == 1 and not any(flags[f] for f in _REAL_LOOP_FLAGS))


def group_key(sc: Scenario, run: Run, pk: Packed) -> tuple:
    """What runs must share to go through one lockstep call: everything but the gains and x0."""
    return (pk.plant, CONTROLLER_IDS[run.controller], pack_flags(sc, run).tobytes(), sc.dt, sc.n_steps, sc.t_final,
            sc.channels, pk.p_true.tobytes(), pk.p_load.tobytes(), pk.t_load, pk.p_nom.tobytes(), pk.dist.shape,
            pk.dist.tobytes(), pk.des.shape, pk.des.tobytes())


def _width(columns: int) -> int:
    """A row length of at least ``columns`` floats and an odd number of 64-byte lines: a step reads
    one column of every row, and rows a power of two of lines apart (R = 64, 256, ...) would all
    fall into the same few sets of the L1 cache and evict one another (R = 256, vdp-test2's
    NFNTSMC-ADO, six alternating pairs at load 5-6: 0.75 µs per run-step unpadded, 0.63 padded)."""
    lines = -(-columns // 8)
    return 8 * (lines + 1 - lines % 2)


@dataclass(frozen=True)
class LockstepResult:
    """What the lockstep kernel gives back per run: status (OK, NONFINITE, EXPLODED), the
    evaluations done (the reference's count) and the run's metrics from every step."""

    status: int
    steps: int
    metrics: StepMetrics


def simulate_lockstep(
    items: Sequence[tuple[Scenario, Run, Packed]], cancel: Callable[[], bool] | None = None,
    chunk: int | None = None,
) -> list[LockstepResult]:
    """Simulate runs that share a :func:`group_key` and are each :func:`covers`-ed, in lockstep.

    Each run's metrics equal those :func:`ftsmc.core.simulate.simulate` folds for it, to the bit.
    With ``cancel``, the work goes in chunks of ``chunk`` steps and raises
    :class:`~ftsmc.core.simulate.Cancelled` as soon as ``cancel()`` is true between two; the
    default chunk takes as many run-steps as :data:`~ftsmc.core.simulate.CANCEL_CHUNK` steps of 8
    runs, so a cancel waits about as long as in a batch of single runs on a few threads.
    """
    if not items:
        return []
    sc0, run0, pk0 = items[0]
    key = group_key(sc0, run0, pk0)
    for sc, run, pk in items:
        if not covers(sc, run) or group_key(sc, run, pk) != key:
            raise ValueError("simulate_lockstep: the runs must share a group_key and be covered")
    R = len(items)
    nc = sc0.channels
    G = np.zeros((N_GAINS, _width(nc * R)))
    K = np.zeros((N_COEFFS, _width(nc * R)))
    X = np.zeros((N_STATE, _width(2 * R)))
    acc = np.zeros((N_ACC, _width(nc * R)))
    lim = np.zeros((N_LIM, _width(nc * R)))
    settings = MetricSettings()
    for r, (sc, run, pk) in enumerate(items):
        cols = [c * R + r for c in range(nc)]
        G[:, cols] = pk.G[:N_GAINS]  # the built-in laws read the built-in rows only
        K[:, cols] = pk.K
        X[:, [r, R + r]] = initial_state(run, pk)[:N_STATE]
        acc[:, cols] = new_accumulator(nc)
        lim[:, cols] = limits(settings, sc.gains, nc, sc.t_final)
    if np.any(lim[LIM_TAU, :nc * R] != lim[LIM_TAU, 0]):
        raise ValueError("simulate_lockstep: the runs' metric settings differ")
    flags = pack_flags(sc0, run0)
    ctrl = CONTROLLER_IDS[run0.controller]
    live = np.arange(R, dtype=np.int64)
    n_live = R
    status = np.full(R, OK, dtype=np.int64)
    n_eval = sc0.n_steps + 1
    steps = np.full(R, n_eval, dtype=np.int64)
    if chunk is None:
        chunk = max(100, CANCEL_CHUNK * 8 // R)
    step = n_eval if cancel is None else chunk
    done = 0
    while done < n_eval and n_live > 0:
        n = min(step, n_eval - done)
        is_last = done + n == n_eval
        n_live = run_lockstep(pk0.plant, ctrl, flags, G, K, pk0.p_true, pk0.p_load, pk0.t_load, pk0.p_nom,
                              pk0.dist, pk0.des, X, done, sc0.dt, n, not is_last, acc, lim, live, n_live, status,
                              steps)
        done += n
        if not is_last and n_live > 0 and cancel is not None and cancel():
            raise Cancelled("lockstep batch")
    out = []
    for r in range(R):
        cols = [c * R + r for c in range(nc)]
        out.append(LockstepResult(int(status[r]), int(steps[r]),
                                  StepMetrics.from_accumulator(acc[:, cols], lim[:, cols], settings)))
    return out
