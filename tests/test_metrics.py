"""Metrics on synthetic traces with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from ftsmc.core.layout import SIGNALS
from ftsmc.core.metrics import (
    all_metrics, chattering, control_energy, entered_and_kept, gain_condition_time, iae, ise,
    max_abs_u, observer_rmse, reaching_time, settling_time,
)
from ftsmc.core.scenario import GAIN_NAMES
from ftsmc.core.trace import Trace

GAINS = {name: (0.5,) for name in GAIN_NAMES} | {"delta": (0.01,), "alpha1": (2.0,), "beta1": (2.0,), "phi1": (0.6,)}


def make(t: np.ndarray, status: str = "ok", observer: bool = True, **cols: np.ndarray) -> Trace:
    signals = {name: np.zeros((t.size, 1)) for name in SIGNALS}
    for k, v in cols.items():
        signals[k] = np.asarray(v, dtype=float).reshape(t.size, 1)
    return Trace(label="x", controller="nfntsmc", observer=observer, x0=(0.0, 0.0), t=t, signals=signals,
                 gains=GAINS, dt=float(t[1] - t[0]), status=status)


t = np.linspace(0.0, 2.0, 2001)


def test_entered_and_kept_ignores_early_visits() -> None:
    inside = np.ones((t.size, 1), dtype=bool)
    inside[500] = False  # a brief excursion at t = 1.0
    assert entered_and_kept(t, inside)[0] == pytest.approx(t[501])
    inside[-1] = False
    assert np.isnan(entered_and_kept(t, inside)[0])


def test_reaching_time_threshold_is_a_keyword() -> None:
    tr = make(t, s=np.exp(-5 * t))
    assert reaching_time(tr, s_tol=np.exp(-5.0))[0] == pytest.approx(1.0, abs=2e-3)
    assert np.isnan(reaching_time(tr, s_tol=1e-9)[0])


def test_settling_time_uses_region_r_of_theorem2() -> None:
    e1 = np.where(t < 1.0, 0.5, 0.005)
    e2 = np.where(t < 1.5, 1.0, 0.0)  # |x2| limit is 2*0.01 + 2*0.01^0.6 = 0.146
    tr = make(t, e1=e1, e2=e2)
    assert settling_time(tr)[0] == pytest.approx(1.5, abs=1e-3)


def test_integrals_and_extremes() -> None:
    tr = make(t, e1=np.ones(t.size) * 0.5, u=np.sin(np.pi * t))
    assert iae(tr)[0] == pytest.approx(1.0)
    assert ise(tr)[0] == pytest.approx(0.5)
    assert control_energy(tr)[0] == pytest.approx(1.0, rel=1e-5)
    assert max_abs_u(tr)[0] == pytest.approx(1.0, rel=1e-5)


def test_chattering_is_total_variation_per_second() -> None:
    square = np.where((np.arange(t.size) // 10) % 2 == 0, 1.0, -1.0)  # flips every 10 samples
    tr = make(t, u=square)
    flips = np.count_nonzero(np.diff(square))
    assert chattering(tr)[0] == pytest.approx(2.0 * flips / 2.0)


def test_observer_metrics_and_none_without_observer() -> None:
    tr = make(t, D=np.sin(t), D_hat=np.sin(t) + 0.1, v=np.full(t.size, 2.0), D_dot=np.cos(t))
    assert observer_rmse(tr)[0] == pytest.approx(0.1)
    assert gain_condition_time(tr)[0] == 0.0
    plain = make(t, observer=False)
    assert observer_rmse(plain) is None and gain_condition_time(plain) is None
    assert all_metrics(plain)["observer_rmse"] is None


def test_a_diverged_trace_never_reports_a_settling_time() -> None:
    tr = make(t, status="diverged")
    assert np.isnan(reaching_time(tr)[0]) and np.isnan(settling_time(tr)[0])
