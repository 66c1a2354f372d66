"""Performance metrics of a :class:`~ftsmc.core.trace.Trace`, one value per channel.

Thresholds are keyword arguments with the defaults named below. A time that a signal never
settles by returns NaN, never the end of the run: "entered and kept" means the condition holds
from that sample to the last one.
"""

from __future__ import annotations

import functools
from typing import Callable, TypeVar

import numpy as np

from .trace import Trace

#: Default |s| tolerance that counts as "on the surface".
S_TOL = 1e-3

F = TypeVar("F", bound=Callable)


def _overflow_is_inf(f: F) -> F:
    """A run that blew up (u ~ 1e300 before the kernel stopped it) has an infinite cost: say so
    with inf / NaN, without numpy printing an overflow warning on the command line's stderr."""

    @functools.wraps(f)
    def quiet(*args, **kwargs):
        with np.errstate(over="ignore", invalid="ignore"):  # a fresh context per call: thread-safe
            return f(*args, **kwargs)

    return quiet  # type: ignore[return-value]


def entered_and_kept(t: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Per channel, the first time after which ``inside`` holds to the end; NaN if it never does.

    ``inside`` has shape (n, channels). A condition that holds from the first sample gives t[0].
    """
    out = np.full(inside.shape[1], np.nan)
    for c in range(inside.shape[1]):
        col = inside[:, c]
        if not col[-1]:
            continue
        outside = np.flatnonzero(~col)
        out[c] = t[0] if outside.size == 0 else t[outside[-1] + 1]
    return out


def _kept(tr: Trace, inside: np.ndarray) -> np.ndarray:
    # A run that diverged has no "end" to keep a condition to.
    if not tr.ok:
        return np.full(tr.channels, np.nan)
    return entered_and_kept(tr.t, inside)


def reaching_time(tr: Trace, *, s_tol: float = S_TOL) -> np.ndarray:
    """Time after which |s| <= s_tol to the end of the run."""
    return _kept(tr, np.abs(tr["s"]) <= s_tol)


def settling_time(tr: Trace, *, margin: float = 1.0) -> np.ndarray:
    """Time after which the error stays in region R of Theorem 2.

    R = {|xi1| <= delta, |xi2| <= alpha1 delta + beta1 delta^phi1}; ``margin`` scales both limits.
    """
    inside = np.zeros(tr["e1"].shape, dtype=bool)
    for c in range(tr.channels):
        delta, a1, b1, phi1 = (tr.gain(n, c) for n in ("delta", "alpha1", "beta1", "phi1"))
        lim1 = margin * delta
        lim2 = margin * (a1 * delta + b1 * delta**phi1)
        inside[:, c] = (np.abs(tr["e1"][:, c]) <= lim1) & (np.abs(tr["e2"][:, c]) <= lim2)
    return _kept(tr, inside)


def _integral(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    if t.size < 2:
        return np.zeros(y.shape[1])
    return np.trapezoid(y, t, axis=0)


@_overflow_is_inf
def iae(tr: Trace) -> np.ndarray:
    """Integral of |xi1| dt."""
    return _integral(tr.t, np.abs(tr["e1"]))


@_overflow_is_inf
def ise(tr: Trace) -> np.ndarray:
    """Integral of xi1^2 dt."""
    return _integral(tr.t, tr["e1"] ** 2)


@_overflow_is_inf
def control_energy(tr: Trace) -> np.ndarray:
    """Integral of u^2 dt."""
    return _integral(tr.t, tr["u"] ** 2)


@_overflow_is_inf
def chattering(tr: Trace, *, t_start: float = 0.0) -> np.ndarray:
    """Total variation of u per second over t >= t_start (on the recorded samples)."""
    keep = tr.t >= t_start
    t, u = tr.t[keep], tr["u"][keep]
    if t.size < 2 or t[-1] <= t[0]:
        return np.full(tr.channels, np.nan)
    return np.abs(np.diff(u, axis=0)).sum(axis=0) / (t[-1] - t[0])


@_overflow_is_inf
def observer_rmse(tr: Trace, *, t_start: float = 0.0) -> np.ndarray | None:
    """RMS of D_hat - D over t >= t_start; None for a run without the observer."""
    if not tr.observer:
        return None
    keep = tr.t >= t_start
    err = tr["D_hat"][keep] - tr["D"][keep]
    if err.shape[0] == 0:
        return np.full(tr.channels, np.nan)
    return np.sqrt(np.mean(err**2, axis=0))


def gain_condition_time(tr: Trace, *, margin: float = 0.0) -> np.ndarray | None:
    """Time after which v(t) > |D_dot(t)| + margin holds to the end (Theorem 1); None without observer."""
    if not tr.observer:
        return None
    return _kept(tr, tr["v"] > np.abs(tr["D_dot"]) + margin)


def max_abs_u(tr: Trace) -> np.ndarray:
    """Largest |u|."""
    return np.abs(tr["u"]).max(axis=0)


METRICS = (
    "reaching_time", "settling_time", "iae", "ise", "control_energy", "chattering",
    "observer_rmse", "gain_condition_time", "max_abs_u",
)


def all_metrics(tr: Trace, *, s_tol: float = S_TOL) -> dict[str, np.ndarray | None]:
    """Every metric with its default thresholds (``s_tol`` for the reaching time)."""
    return {
        "reaching_time": reaching_time(tr, s_tol=s_tol),
        "settling_time": settling_time(tr),
        "iae": iae(tr),
        "ise": ise(tr),
        "control_energy": control_energy(tr),
        "chattering": chattering(tr),
        "observer_rmse": observer_rmse(tr),
        "gain_condition_time": gain_condition_time(tr),
        "max_abs_u": max_abs_u(tr),
    }
