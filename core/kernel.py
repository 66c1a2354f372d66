"""The sampled-data closed loop: one jitted, allocation-free step loop for both plants.

At each step k (t = k dt) the loop measures the state (optionally with noise on x2), evaluates the
control law once, evaluates the observer (18) and adaptive law (22)-(24) once, records the signals,
advances the observer states one Euler step and the plant one RK4 step with u held over the step.
Configuration (gains, flags, signals) arrives as packed arrays built by :mod:`ftsmc.core.simulate`.

numba's on-disk cache of this kernel is keyed on this file's time stamp only, not on the modules
it inlines (controllers, functions, observer, plants): after editing one of those, touch this file
or a stale kernel runs.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .controllers import reaching, surface
from .layout import (
    ARM, EXPLODED, F_CORIOLIS_PRINTED, F_DIST_ACCEL, F_FEEDFORWARD_PRINTED, F_GRAVITY_PRINTED,
    F_LAMBDA_DIFF, F_NOISE, F_OBSERVER, F_OMEGA_DOT_PRINTED, F_REACHING_PRINTED, NONFINITE, OK,
    S_CHI, S_D, S_D_DOT, S_D_EXT, S_D_HAT, S_E1, S_E2, S_EPS, S_LAMBDA, S_S, S_U, S_V, S_V1, S_X1,
    S_X2, S_XD1, S_XD2, STATE_LIMIT, TERM_CONST, TERM_COS, TERM_EXP, TERM_SIN, X_CHI, X_D_HAT,
    X_D_PREV, X_DQ, X_E_PREV, X_PHI, X_Q, X_V, X_V1,
)
from .observer import adaptive_rates, e_loop, estimate_rate
from .plants import arm_accel, arm_bias, arm_mass, solve2, vdp_drift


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
def true_accel(
    plant: int, q1: float, q2: float, dq1: float, dq2: float, u1: float, u2: float, t: float,
    d1: float, d2: float, p: np.ndarray, p_load: np.ndarray, t_load: float, flags: np.ndarray,
) -> tuple[float, float]:
    """Acceleration of the simulated (true) plant under held input u and disturbance d(t) = (d1, d2)."""
    if plant == ARM:
        pp = p_load if t >= t_load else p
        cor, grav = flags[F_CORIOLIS_PRINTED] != 0, flags[F_GRAVITY_PRINTED] != 0
        if flags[F_DIST_ACCEL] != 0:
            a1, a2 = arm_accel(q1, q2, dq1, dq2, u1, u2, pp, cor, grav)
            return a1 + d1, a2 + d2
        return arm_accel(q1, q2, dq1, dq2, u1 + d1, u2 + d2, pp, cor, grav)
    return vdp_drift(q1, dq1, p) + u1 + d1, 0.0


@njit(cache=True, inline="always")
def nominal_accel(
    plant: int, q1: float, q2: float, dq1: float, dq2: float, u1: float, u2: float,
    p_nom: np.ndarray, flags: np.ndarray,
) -> tuple[float, float]:
    """f(x) + b(x) u of the nominal model (the observer's and controller's view)."""
    if plant == ARM:
        return arm_accel(q1, q2, dq1, dq2, u1, u2, p_nom, flags[F_CORIOLIS_PRINTED] != 0, flags[F_GRAVITY_PRINTED] != 0)
    return vdp_drift(q1, dq1, p_nom) + u1, 0.0


@njit(cache=True, nogil=True)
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
    X: np.ndarray,
    k0: int,
    dt: float,
    n_eval: int,
    advance_last: bool,
    stride: int,
    noise: np.ndarray,
    out: np.ndarray,
    tout: np.ndarray,
) -> tuple[int, int, int]:
    """Evaluate the loop at steps k0 ... k0 + n_eval - 1, advancing the state ``X`` in place.

    ``X[row, channel]`` (rows in ftsmc.core.layout: X_Q ... X_D_PREV) is the resumable state, so a run
    can be continued chunk by chunk with new gains or flags in between (live mode). The state is
    advanced after every evaluation except the last one when ``advance_last`` is false (a whole
    run then ends with a recorded sample at t_final). ``out[row, signal, channel]`` is filled every
    ``stride`` evaluations; ``noise`` has one row per evaluation when noise is on.

    Returns (status, evaluations done, rows written); status is OK, NONFINITE or EXPLODED
    (|state| > STATE_LIMIT).
    """
    nc = G.shape[1]
    use_obs = flags[F_OBSERVER] != 0
    lam_diff = flags[F_LAMBDA_DIFF] != 0
    reach_pr = flags[F_REACHING_PRINTED] != 0
    omdot_pr = flags[F_OMEGA_DOT_PRINTED] != 0
    ff_pr = flags[F_FEEDFORWARD_PRINTED] != 0
    has_noise = flags[F_NOISE] != 0
    cor, grav = flags[F_CORIOLIS_PRINTED] != 0, flags[F_GRAVITY_PRINTED] != 0
    dist_accel = flags[F_DIST_ACCEL] != 0
    exact_model = p_true.shape == p_nom.shape  # the simulated plant is the controller's model
    for i in range(p_true.shape[0]):
        exact_model = exact_model and p_true[i] == p_nom[i]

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
    y1 = np.zeros(2)
    y2 = np.zeros(2)
    a_cmd = np.zeros(2)
    u = np.zeros(2)
    rates = np.zeros((5, 2))  # phi', D_hat', v', v1', chi'
    row = 0
    status = OK
    k = 0
    for k in range(n_eval):
        t = (k0 + k) * dt
        first = k0 + k == 0
        # every stride-th evaluation, and the last of a run, so a trace ends at t_final
        record = row < out.shape[0] and ((k0 + k) % stride == 0 or (k == n_eval - 1 and not advance_last))
        for c in range(nc):
            y1[c] = q[c]
            y2[c] = dq[c] + (noise[k, c] if has_noise else 0.0)

        # Control law, evaluated once per step on the measurement.
        for c in range(nc):
            xd, dxd, ddxd = signal(des, c, t)
            e1 = y1[c] - xd
            e2 = y2[c] - dxd
            s, n_a, n_b = surface(ctrl, e1, e2, G, K, c)
            r = reaching(ctrl, s, G, c, reach_pr)
            shaped = (n_a + n_b * (e2 if omdot_pr else 1.0)) * e2
            a_cmd[c] = (dxd if ff_pr else ddxd) - d_hat[c] - shaped - r
            if record:
                out[row, S_XD1, c] = xd
                out[row, S_XD2, c] = dxd
                out[row, S_E1, c] = e1
                out[row, S_E2, c] = e2
                out[row, S_S, c] = s
        h1 = h2 = m11 = m12 = m22 = 0.0
        if plant == ARM:
            h1, h2 = arm_bias(y1[0], y1[1], y2[0], y2[1], p_nom, cor, grav)
            m11, m12, m22 = arm_mass(y1[1], p_nom)
            u[0] = h1 + m11 * a_cmd[0] + m12 * a_cmd[1]
            u[1] = h2 + m12 * a_cmd[0] + m22 * a_cmd[1]
            # The nominal model at the measurement, from the terms just computed (as nominal_accel would).
            m1, m2 = solve2(m11, m12, m22, u[0] - h1, u[1] - h2)
        else:
            f0 = vdp_drift(y1[0], y2[0], p_nom)
            u[0] = a_cmd[0] - f0
            m1, m2 = f0 + u[0], 0.0

        # True acceleration (also RK4's first stage) and the lumped disturbance D it implies.
        d_t = (signal_value(dist, 0, t), signal_value(dist, 1, t) if nc > 1 else 0.0)
        if exact_model and not has_noise and t < t_load:
            # The plant is the nominal model at the measured state: reuse its terms (same numbers).
            if plant != ARM:
                a1, a2 = m1 + d_t[0], 0.0
            elif dist_accel:
                a1, a2 = m1 + d_t[0], m2 + d_t[1]
            else:
                a1, a2 = solve2(m11, m12, m22, (u[0] + d_t[0]) - h1, (u[1] + d_t[1]) - h2)
        else:
            a1, a2 = true_accel(plant, q[0], q[1], dq[0], dq[1], u[0], u[1], t, d_t[0], d_t[1], p_true, p_load,
                                t_load, flags)
        if has_noise:
            n1, n2 = nominal_accel(plant, q[0], q[1], dq[0], dq[1], u[0], u[1], p_nom, flags)
        else:
            n1, n2 = m1, m2  # the measurement is the state
        lumped = (a1 - n1, a2 - n2)
        measured_model = (m1, m2)
        true_acc = (a1, a2)

        for c in range(nc):
            lam = 0.0
            eps = 0.0
            if use_obs:
                e = phi[c] - y2[c]
                loop = e_loop(e, G, c)
                dphi = measured_model[c] + d_hat[c] - loop
                if lam_diff:
                    e_dot = 0.0 if first else (e - e_prev[c]) / dt
                else:
                    e_dot = dphi - true_acc[c]
                e_prev[c] = e
                lam = e_dot + loop
                dv, dv1, dchi, eps = adaptive_rates(lam, v[c], v1[c], chi[c], G, c)
                rates[0, c] = dphi
                rates[1, c] = estimate_rate(lam, v[c], G, c)
                rates[2, c] = dv
                rates[3, c] = dv1
                rates[4, c] = dchi
            if record:
                out[row, S_X1, c] = q[c]
                out[row, S_X2, c] = dq[c]
                out[row, S_U, c] = u[c]
                out[row, S_D_EXT, c] = d_t[c]
                out[row, S_D, c] = lumped[c]
                out[row, S_D_DOT, c] = 0.0 if first else (lumped[c] - d_prev[c]) / dt
                out[row, S_D_HAT, c] = d_hat[c]
                out[row, S_LAMBDA, c] = lam
                out[row, S_V, c] = v[c]
                out[row, S_V1, c] = v1[c]
                out[row, S_CHI, c] = chi[c]
                out[row, S_EPS, c] = eps
            d_prev[c] = lumped[c]
        if record:
            tout[row] = t
            row += 1
        if k == n_eval - 1 and not advance_last:
            k += 1
            break

        # Observer: one Euler step.
        if use_obs:
            for c in range(nc):
                phi[c] += dt * rates[0, c]
                d_hat[c] += dt * rates[1, c]
                v[c] += dt * rates[2, c]
                v1[c] += dt * rates[3, c]
                chi[c] += dt * rates[4, c]

        # Plant: one RK4 step with u held; stage one is the acceleration computed above.
        # Stages two and three share d(t + h).
        h = 0.5 * dt
        d_h = (signal_value(dist, 0, t + h), signal_value(dist, 1, t + h) if nc > 1 else 0.0)
        d_dt = (signal_value(dist, 0, t + dt), signal_value(dist, 1, t + dt) if nc > 1 else 0.0)
        k1q0, k1q1, k1v0, k1v1 = dq[0], dq[1], a1, a2
        k2q0, k2q1 = dq[0] + h * k1v0, dq[1] + h * k1v1
        k2v0, k2v1 = true_accel(plant, q[0] + h * k1q0, q[1] + h * k1q1, k2q0, k2q1, u[0], u[1], t + h,
                                d_h[0], d_h[1], p_true, p_load, t_load, flags)
        k3q0, k3q1 = dq[0] + h * k2v0, dq[1] + h * k2v1
        k3v0, k3v1 = true_accel(plant, q[0] + h * k2q0, q[1] + h * k2q1, k3q0, k3q1, u[0], u[1], t + h,
                                d_h[0], d_h[1], p_true, p_load, t_load, flags)
        k4q0, k4q1 = dq[0] + dt * k3v0, dq[1] + dt * k3v1
        k4v0, k4v1 = true_accel(plant, q[0] + dt * k3q0, q[1] + dt * k3q1, k4q0, k4q1, u[0], u[1], t + dt,
                                d_dt[0], d_dt[1], p_true, p_load, t_load, flags)
        w = dt / 6.0
        q[0] += w * (k1q0 + 2.0 * k2q0 + 2.0 * k3q0 + k4q0)
        dq[0] += w * (k1v0 + 2.0 * k2v0 + 2.0 * k3v0 + k4v0)
        if plant == ARM:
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
    return status, k, row

