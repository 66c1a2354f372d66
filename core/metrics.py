"""Performance metrics of a run, one value per channel, from every integration step.

The kernel folds every integration step into the streaming accumulators of :func:`fold_sample`
while it records only the trace's samples, so the metrics of a
:class:`~ftsmc.core.trace.Trace` do not depend on ``options.max_samples``. A trace without them (a
live window, a synthetic test trace) or a call with other thresholds is folded from its samples:
at the trace's resolution, which is every step only when the trace kept every step.

Rules, stated once:

* **Times** (reaching, settling, gain condition): the *last entry* is the first sample after
  which the condition holds to the end of the run. It counts as the time only when the run then
  goes on for at least ``dwell`` seconds (default :data:`DWELL`); otherwise the time is NaN,
  written "never" (``null`` in JSON), and :func:`reaching_entry` / :func:`settling_entry` give the
  last entry apart. An entry at 9.9 s of a 10 s run proves nothing: python-control's
  ``step_info`` has the same trap (its settling time is the last entry into the band, however
  close to the end of the simulated horizon).
* **Chattering**: the RMS of the high-frequency part of u, ``u - smooth(u)``, where the smooth
  part is removed by a second-order high-pass (two cascaded first-order sections with corner
  ``f_cut``, default :data:`F_CUT` Hz) run from t = 0 with its state started on u(0); taken over
  the second half of the run (t >= :data:`CHATTER_FROM` x t_final) unless ``t_start`` says
  otherwise. A smooth u that only cancels a slow disturbance scores ~0; a u that switches scores
  about the switching amplitude. Units: those of u.
* **s = 0 itself** (:func:`zero_time`), at the integrator's resolution: after |s| has last come
  within ``s_tol`` (an arrival followed by an exit does not count: a clipped u, a kick, noise),
  the first sample at which s is 0 or has changed sign, or after which |s| falls by less
  than half of what the reaching law's near-surface terms alpha2 |s| + beta2 |s|^phi2 would take
  off in that step: the descent has met the floor the discrete loop can hold (the quasi-sliding
  band of the zero-order hold, or round-off), which is where s = 0 is reached as far as a run can
  tell. The reaching time counts |s| <= ``s_tol`` instead; T_r (42) bounds the arrival at s = 0.
* **A diverged run is never scored**: every metric is NaN and the trace's ``message`` says why.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from . import layout
from .jitcache import key_cache_on_sources
from .layout import (
    ACC_AE1,
    ACC_ALPHA,
    ACC_ENERGY,
    ACC_GAIN,
    ACC_H,
    ACC_HF_N,
    ACC_HF_SUM,
    ACC_IAE,
    ACC_ISE,
    ACC_LP1,
    ACC_LP2,
    ACC_N,
    ACC_OBS_SUM,
    ACC_Q1,
    ACC_REACH,
    ACC_S_PREV,
    ACC_SETTLE,
    ACC_T0,
    ACC_T_PREV,
    ACC_TOL_SEEN,
    ACC_UMAX,
    ACC_UU,
    ACC_V0,
    ACC_ZERO,
    LIM_A2,
    LIM_B2,
    LIM_CHATTER_FROM,
    LIM_GAIN,
    LIM_PHI2,
    LIM_R1,
    LIM_R2,
    LIM_S_TOL,
    LIM_TAU,
    N_ACC,
    N_LIM,
    N_SIGNALS,
    SIG_D,
    SIG_D_DOT,
    SIG_D_HAT,
    SIG_E1,
    SIG_E2,
    SIG_S,
    SIG_U,
    SIG_V,
    SIGNALS,
)
from .trace import Trace

__all__ = [
    "CHATTER_FROM", "DWELL", "F_CUT", "METRICS", "S_TOL", "MetricSettings", "StepMetrics", "all_metrics",
    "chattering", "control_energy", "entered_and_kept", "fold", "gain_condition_time", "iae", "ise",
    "max_abs_u", "observer_rmse", "reaching_entry", "reaching_time", "settling_entry", "settling_time",
    "step_metrics",
]

#: Default |s| tolerance that counts as "on the surface".
S_TOL = 1e-3
#: Default dwell (s): a reaching / settling time counts only if the run goes on this long after it.
DWELL = 1.0
#: Default corner frequency (Hz) above which u's content counts as chattering. The paper's
#: disturbances are at most 1 Hz (their residual above 20 Hz is under 5e-4 of their RMS). The
#: measure needs the step's Nyquist frequency 1 / (2 dt) well above it: 500 Hz at dt = 1e-3 s,
#: 5 kHz at the presets' 1e-4 s (with dt near 1 / (2 f_cut) = 25 ms it means little).
F_CUT = 20.0
#: Chattering is measured from this fraction of t_final on: the same window for every run of a
#: scenario, so controllers are compared over the same time, after the transient.
CHATTER_FROM = 0.5


@dataclass(frozen=True)
class MetricSettings:
    """The thresholds that must be known before a run is folded (the dwell is applied after)."""

    s_tol: float = S_TOL  # |s| <= s_tol: reached
    margin: float = 1.0  # scales both limits of region R (settling)
    gain_margin: float = 0.0  # v > |D_dot| + gain_margin (Theorem 1)
    f_cut: float = F_CUT  # Hz
    t_start: float | None = None  # chattering from; None: CHATTER_FROM x t_final

    def chatter_from(self, t_final: float) -> float:
        return CHATTER_FROM * t_final if self.t_start is None else self.t_start


def new_accumulator(channels: int) -> np.ndarray:
    """acc[row, channel] of shape (N_ACC, channels), rows ACC_* of :mod:`ftsmc.core.layout`, before any sample."""
    acc = np.zeros((N_ACC, channels))
    acc[[ACC_REACH, ACC_SETTLE, ACC_GAIN, ACC_H, ACC_ZERO]] = np.nan  # outside until seen inside; no step size yet
    return acc


def limits(settings: MetricSettings, gains: Mapping[str, Sequence[float]], channels: int, t_final: float) -> np.ndarray:
    """lim[row, channel] of shape (N_LIM, channels), rows LIM_* of :mod:`ftsmc.core.layout`, for
    :func:`fold` from the run's gains (region R of Theorem 2)."""
    lim = np.zeros((N_LIM, channels))
    for c in range(channels):
        delta, a1, b1, phi1 = (float(gains[n][c]) for n in ("delta", "alpha1", "beta1", "phi1"))
        lim[LIM_S_TOL, c] = settings.s_tol
        lim[LIM_R1, c] = settings.margin * delta
        lim[LIM_R2, c] = settings.margin * (a1 * delta + b1 * delta**phi1)
        lim[LIM_GAIN, c] = settings.gain_margin
        lim[LIM_CHATTER_FROM, c] = settings.chatter_from(t_final)
        lim[LIM_TAU, c] = 1.0 / (2.0 * math.pi * settings.f_cut)
        # The reaching law's near-surface terms, the yardstick of zero_time's descent.
        lim[LIM_A2, c], lim[LIM_B2, c], lim[LIM_PHI2, c] = (float(gains[n][c]) for n in ("alpha2", "beta2", "phi2"))
    return lim


@njit(cache=True, nogil=True, inline="always")
def limits_of(lim: np.ndarray, c: int) -> tuple:
    """Channel ``c`` of lim[row, channel] as a tuple indexed by LIM_S_TOL ... LIM_PHI2 (N_LIM entries;
    see :func:`ftsmc.core.layout.gains_of` for why tuples)."""
    return (lim[0, c], lim[1, c], lim[2, c], lim[3, c], lim[4, c], lim[5, c], lim[6, c], lim[7, c], lim[8, c])


@njit(cache=True, nogil=True, inline="always")
def _entry(last: float, inside: bool, t: float) -> float:
    """The last entry time after a sample at ``t``: NaN outside, kept while inside."""
    if not inside:
        return np.nan
    if math.isnan(last):
        return t
    return last


@njit(cache=True, nogil=True, inline="always")
def filter_alpha(h: float, tau: float) -> float:
    """The high-pass sections' smoothing factor for a sample spacing ``h`` and time constant ``tau``:
    the exact discretization of a first-order section (the lockstep kernel computes it once per
    step for every run, as every run has the same spacing)."""
    return -math.expm1(-h / tau)


@njit(cache=True, nogil=True, inline="always")
def fold_sample(
    acc: np.ndarray, lim: tuple, c: int, ti: float, e1: float, e2: float, u: float, v: float, s: float,
    d_hat: float, d: float, d_dot_raw: float,
) -> None:
    """Fold one sample of channel ``c`` at time ``ti`` into ``acc``: the one definition of every
    metric's update, inlined into the kernel (every step) and used by :func:`fold` (a trace).
    ``lim`` is the channel's limits, :func:`limits_of`.

    Integrals use the trapezoid rule between consecutive samples; the high-pass runs sample by
    sample with the exact discretization of a first-order section for the sample spacing.
    """
    ae1 = abs(e1)
    q1 = e1 * e1
    uu = u * u
    n = acc[ACC_N, c]
    hf = 0.0
    if n == 0:
        acc[ACC_T0, c] = ti
        acc[ACC_LP1, c] = u  # the filter starts in steady state on u(0)
        acc[ACC_LP2, c] = 0.0
        acc[ACC_V0, c] = v
    else:
        h = ti - acc[ACC_T_PREV, c]
        acc[ACC_IAE, c] += 0.5 * h * (ae1 + acc[ACC_AE1, c])
        acc[ACC_ISE, c] += 0.5 * h * (q1 + acc[ACC_Q1, c])
        acc[ACC_ENERGY, c] += 0.5 * h * (uu + acc[ACC_UU, c])
        if h != acc[ACC_H, c]:
            acc[ACC_H, c] = h
            acc[ACC_ALPHA, c] = filter_alpha(h, lim[LIM_TAU])
        a = acc[ACC_ALPHA, c]
        acc[ACC_LP1, c] += a * (u - acc[ACC_LP1, c])
        h1 = u - acc[ACC_LP1, c]
        acc[ACC_LP2, c] += a * (h1 - acc[ACC_LP2, c])
        hf = h1 - acc[ACC_LP2, c]
    if ti >= lim[LIM_CHATTER_FROM]:
        acc[ACC_HF_SUM, c] += hf * hf
        acc[ACC_HF_N, c] += 1.0
    if abs(u) > acc[ACC_UMAX, c] or math.isnan(u):
        acc[ACC_UMAX, c] = abs(u)
    acc[ACC_REACH, c] = _entry(acc[ACC_REACH, c], abs(s) <= lim[LIM_S_TOL], ti)
    acc[ACC_SETTLE, c] = _entry(acc[ACC_SETTLE, c], ae1 <= lim[LIM_R1] and abs(e2) <= lim[LIM_R2], ti)
    if abs(s) > lim[LIM_S_TOL]:
        acc[ACC_ZERO, c] = np.nan  # out of the tolerance again: only an arrival after the last entry counts
        acc[ACC_TOL_SEEN, c] = 0.0
    else:
        if math.isnan(acc[ACC_ZERO, c]):
            prev = acc[ACC_S_PREV, c]
            seen = n > 0 and acc[ACC_TOL_SEEN, c] > 0.0
            if s == 0.0 or (seen and s * prev < 0.0):
                acc[ACC_ZERO, c] = ti  # on s = 0, or crossed it during the step just taken
            elif seen:
                a = abs(prev)
                law = lim[LIM_A2] * a + lim[LIM_B2] * a ** lim[LIM_PHI2]
                if a - abs(s) < 0.5 * (ti - acc[ACC_T_PREV, c]) * law:
                    acc[ACC_ZERO, c] = acc[ACC_T_PREV, c]  # the descent stopped at the previous sample
        acc[ACC_TOL_SEEN, c] = 1.0
    acc[ACC_S_PREV, c] = s
    err = d_hat - d
    acc[ACC_OBS_SUM, c] += err * err  # over every sample: ACC_N of them
    # No backward difference D_dot exists at the first sample: it takes the second's.
    d_dot = abs(d_dot_raw) + lim[LIM_GAIN]
    if n == 1:
        acc[ACC_GAIN, c] = _entry(acc[ACC_GAIN, c], acc[ACC_V0, c] > d_dot, acc[ACC_T0, c])
    if n >= 1:
        acc[ACC_GAIN, c] = _entry(acc[ACC_GAIN, c], v > d_dot, ti)
    acc[ACC_N, c] = n + 1.0
    acc[ACC_T_PREV, c] = ti
    acc[ACC_AE1, c] = ae1
    acc[ACC_Q1, c] = q1
    acc[ACC_UU, c] = uu


@njit(cache=True, nogil=True)
def fold(acc: np.ndarray, lim: np.ndarray, t: np.ndarray, sig: np.ndarray, rows: int) -> None:
    """Fold ``rows`` consecutive samples ``sig[row, signal, channel]`` at times ``t`` into ``acc``.

    Chunks folded one after another give the same numbers as one fold of the whole run, and a
    trace that kept every step gives the same numbers as the kernel's own fold (:func:`fold_sample`).
    """
    nc = acc.shape[1]
    for i in range(rows):
        for c in range(nc):
            fold_sample(acc, limits_of(lim, c), c, t[i], sig[i, SIG_E1, c], sig[i, SIG_E2, c], sig[i, SIG_U, c],
                        sig[i, SIG_V, c], sig[i, SIG_S, c], sig[i, SIG_D_HAT, c], sig[i, SIG_D, c],
                        sig[i, SIG_D_DOT, c])


key_cache_on_sources(fold, sys.modules[__name__], layout)


@dataclass(frozen=True, eq=False)
class StepMetrics:
    """What :func:`fold` accumulated over a run, per channel, with the settings it used.

    The ``*_entry`` arrays are last entries kept to the end of the run (NaN when the run ends
    outside), before the dwell rule; ``t_end`` is the time of the last sample folded.
    """

    settings: MetricSettings
    samples: int
    t_end: float
    iae: np.ndarray
    ise: np.ndarray
    control_energy: np.ndarray
    max_abs_u: np.ndarray
    chattering: np.ndarray
    chattering_from: float
    reaching_entry: np.ndarray
    settling_entry: np.ndarray
    gain_entry: np.ndarray
    observer_rmse: np.ndarray
    #: The first time s was 0 or had changed sign (NaN: never), see :func:`zero_time`.
    zero: np.ndarray

    @classmethod
    def from_accumulator(cls, acc: np.ndarray, lim: np.ndarray, settings: MetricSettings) -> StepMetrics:
        n = int(acc[ACC_N, 0])
        gain = acc[ACC_GAIN].copy()
        if n == 1:  # a single sample: D_dot = 0 there
            gain = np.where(acc[ACC_V0] > lim[LIM_GAIN], acc[ACC_T0], np.nan)
        with np.errstate(invalid="ignore", divide="ignore"):
            chatter = np.where(acc[ACC_HF_N] > 0, np.sqrt(acc[ACC_HF_SUM] / np.maximum(acc[ACC_HF_N], 1.0)), np.nan)
            obs = np.where(acc[ACC_N] > 0, np.sqrt(acc[ACC_OBS_SUM] / np.maximum(acc[ACC_N], 1.0)), np.nan)
        return cls(
            settings=settings, samples=n, t_end=float(acc[ACC_T_PREV, 0]),
            iae=acc[ACC_IAE].copy(), ise=acc[ACC_ISE].copy(), control_energy=acc[ACC_ENERGY].copy(),
            max_abs_u=acc[ACC_UMAX].copy(), chattering=chatter, chattering_from=float(lim[LIM_CHATTER_FROM, 0]),
            reaching_entry=acc[ACC_REACH].copy(), settling_entry=acc[ACC_SETTLE].copy(), gain_entry=gain,
            observer_rmse=obs, zero=acc[ACC_ZERO].copy(),
        )


def _fold_trace(tr: Trace, settings: MetricSettings) -> StepMetrics:
    nc = tr.channels
    sig = np.zeros((tr.t.size, N_SIGNALS, nc))
    for i, name in enumerate(SIGNALS):
        sig[:, i, :] = tr[name]
    acc = new_accumulator(nc)
    lim = limits(settings, dict(tr.gains), nc, float(tr.t[-1]) if tr.t.size else 0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        fold(acc, lim, np.ascontiguousarray(tr.t, dtype=np.float64), sig, tr.t.size)
    return StepMetrics.from_accumulator(acc, lim, settings)


def step_metrics(tr: Trace, settings: MetricSettings | None = None) -> StepMetrics:
    """The run's metrics from every step when the trace carries them for these settings, else
    folded from the trace's samples."""
    settings = settings or MetricSettings()
    sm = tr.step_metrics
    if isinstance(sm, StepMetrics):
        same_start = settings.t_start is None or settings.t_start == sm.chattering_from
        if same_start and replace(sm.settings, t_start=settings.t_start) == settings or sm.settings == settings:
            return sm
    return _fold_trace(tr, settings)


def _nan(tr: Trace) -> np.ndarray:
    return np.full(tr.channels, np.nan)


def _dwelled(entry: np.ndarray, t_end: float, dwell: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return np.where(t_end - entry >= dwell, entry, np.nan)


def entered_and_kept(t: np.ndarray, inside: np.ndarray, *, dwell: float = 0.0) -> np.ndarray:
    """Per channel, the first time after which ``inside`` holds to the end; NaN if it never does,
    or if fewer than ``dwell`` seconds of the run follow it.

    ``inside`` has shape (n, channels). A condition that holds from the first sample gives t[0].
    """
    out = np.full(inside.shape[1], np.nan)
    for c in range(inside.shape[1]):
        col = inside[:, c]
        if not col[-1]:
            continue
        outside = np.flatnonzero(~col)
        out[c] = t[0] if outside.size == 0 else t[outside[-1] + 1]
    return _dwelled(out, float(t[-1]), dwell)


def reaching_entry(tr: Trace, *, s_tol: float = S_TOL) -> np.ndarray:
    """Last entry into |s| <= s_tol kept to the end, whatever time follows it (NaN: ends outside)."""
    return _nan(tr) if not tr.ok else step_metrics(tr, MetricSettings(s_tol=s_tol)).reaching_entry


def reaching_time(tr: Trace, *, s_tol: float = S_TOL, dwell: float = DWELL) -> np.ndarray:
    """Time after which |s| <= s_tol to the end of the run, if at least ``dwell`` s follow it; else NaN."""
    if not tr.ok:
        return _nan(tr)
    sm = step_metrics(tr, MetricSettings(s_tol=s_tol))
    return _dwelled(sm.reaching_entry, sm.t_end, dwell)


def zero_time(tr: Trace) -> np.ndarray:
    """Per channel, when s reaches 0 at the integrator's resolution (module docstring; NaN: never,
    or diverged).

    From every step when the trace carries the kernel's metrics, else at the trace's resolution.
    The reaching time (:func:`reaching_time`) is the tolerance |s| <= s_tol entered and kept, which
    a run passes before it is on the surface; this is the arrival that T_r (42) bounds.
    """
    return _nan(tr) if not tr.ok else step_metrics(tr).zero


def settling_entry(tr: Trace, *, margin: float = 1.0) -> np.ndarray:
    """Last entry into region R kept to the end, whatever time follows it (NaN: ends outside)."""
    return _nan(tr) if not tr.ok else step_metrics(tr, MetricSettings(margin=margin)).settling_entry


def settling_time(tr: Trace, *, margin: float = 1.0, dwell: float = DWELL) -> np.ndarray:
    """Time after which the error stays in region R of Theorem 2, if at least ``dwell`` s follow it.

    R = {|xi1| <= delta, |xi2| <= alpha1 delta + beta1 delta^phi1}; ``margin`` scales both limits.
    Unlike python-control's ``step_info`` (the last entry into the band, however close to the
    end of the horizon), an entry followed by less than ``dwell`` s of the run is not a time:
    :func:`settling_entry` gives it apart.
    """
    if not tr.ok:
        return _nan(tr)
    sm = step_metrics(tr, MetricSettings(margin=margin))
    return _dwelled(sm.settling_entry, sm.t_end, dwell)


def iae(tr: Trace) -> np.ndarray:
    """Integral of |xi1| dt (trapezoid over every step)."""
    return _nan(tr) if not tr.ok else step_metrics(tr).iae


def ise(tr: Trace) -> np.ndarray:
    """Integral of xi1^2 dt."""
    return _nan(tr) if not tr.ok else step_metrics(tr).ise


def control_energy(tr: Trace) -> np.ndarray:
    """Integral of u^2 dt."""
    return _nan(tr) if not tr.ok else step_metrics(tr).control_energy


def chattering(tr: Trace, *, f_cut: float = F_CUT, t_start: float | None = None) -> np.ndarray:
    """RMS of u above ``f_cut`` Hz over t >= t_start (default: the second half of the run).

    See the module docstring for the filter; units are those of u.
    """
    if not tr.ok:
        return _nan(tr)
    return step_metrics(tr, MetricSettings(f_cut=f_cut, t_start=t_start)).chattering


def observer_rmse(tr: Trace, *, t_start: float = 0.0) -> np.ndarray | None:
    """RMS of D_hat - D over t >= t_start; None for a run without the observer."""
    if not tr.observer:
        return None
    if not tr.ok:
        return _nan(tr)
    if t_start <= (tr.t[0] if tr.t.size else 0.0):
        return step_metrics(tr).observer_rmse
    keep = tr.t >= t_start  # a window: at the trace's resolution
    err = tr["D_hat"][keep] - tr["D"][keep]
    if err.shape[0] == 0:
        return _nan(tr)
    return np.sqrt(np.mean(err**2, axis=0))


def gain_condition_time(tr: Trace, *, margin: float = 0.0, dwell: float = DWELL) -> np.ndarray | None:
    """Time after which v(t) > |D_dot(t)| + margin holds to the end (Theorem 1), with the dwell
    rule of :func:`reaching_time`; None without the observer."""
    if not tr.observer:
        return None
    if not tr.ok:
        return _nan(tr)
    sm = step_metrics(tr, MetricSettings(gain_margin=margin))
    return _dwelled(sm.gain_entry, sm.t_end, dwell)


def max_abs_u(tr: Trace) -> np.ndarray:
    """Largest |u| over every step."""
    return _nan(tr) if not tr.ok else step_metrics(tr).max_abs_u


METRICS = (
    "reaching_time", "settling_time", "iae", "ise", "control_energy", "chattering",
    "observer_rmse", "gain_condition_time", "max_abs_u",
)


def all_metrics(
    tr: Trace, *, s_tol: float = S_TOL, dwell: float = DWELL
) -> dict[str, np.ndarray | None]:
    """Every metric with its default thresholds (``s_tol`` and ``dwell`` for the times), plus
    ``reaching_last_entry`` / ``settling_last_entry`` (the entries before the dwell rule).

    A diverged run gets NaN everywhere (None for the observer's metrics of a run without it).

    Parameters
    ----------
    tr : Trace
        A simulated run.
    s_tol : float, optional
        The band ``|s| <= s_tol`` that counts as reached (docs/metrics.md).
    dwell : float, optional
        Seconds a signal must stay in its band to count as reached or settled.

    Returns
    -------
    dict of str to ndarray or None
        One array of shape (channels,) per metric (reaching_time, settling_time, iae, ise,
        control_energy, chattering, observer_rmse, gain_condition_time, max_abs_u, ...); NaN is "never".

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> m = ftsmc.all_metrics(ftsmc.simulate(sc, sc.runs[0]))
    >>> m["reaching_time"].round(3), m["observer_rmse"]
    (array([0.683]), None)
    """
    settings = MetricSettings(s_tol=s_tol)
    if not tr.ok:
        nan = _nan(tr)
        obs = nan if tr.observer else None
        return {"reaching_time": nan, "settling_time": nan, "iae": nan, "ise": nan, "control_energy": nan,
                "chattering": nan, "observer_rmse": obs, "gain_condition_time": obs, "max_abs_u": nan,
                "reaching_last_entry": nan, "settling_last_entry": nan}
    sm = step_metrics(tr, settings)
    if s_tol != S_TOL:
        default = step_metrics(tr)
    else:
        default = sm
    return {
        "reaching_time": _dwelled(sm.reaching_entry, sm.t_end, dwell),
        "settling_time": _dwelled(default.settling_entry, sm.t_end, dwell),
        "iae": default.iae,
        "ise": default.ise,
        "control_energy": default.control_energy,
        "chattering": default.chattering,
        "observer_rmse": default.observer_rmse if tr.observer else None,
        "gain_condition_time": _dwelled(default.gain_entry, sm.t_end, dwell) if tr.observer else None,
        "max_abs_u": default.max_abs_u,
        "reaching_last_entry": sm.reaching_entry,
        "settling_last_entry": default.settling_entry,
    }
