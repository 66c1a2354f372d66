"""The dashboard's Metrics tab states the same metrics as the CLI, never scores a diverged run and
says "never" for a last-moment entry (issue 14 items 11 and 13)."""

from __future__ import annotations

import math

from ftsmc.app.dashboard.views.metrics import metrics_html, run_metrics
from ftsmc.app.summary import run_summary
from ftsmc.core import load_preset, simulate_all
from ftsmc.core.overrides import apply_overrides


def test_the_dashboard_and_the_cli_show_the_same_chattering_and_times() -> None:
    sc = load_preset("vdp-test2")
    traces = simulate_all(sc)
    rows = run_metrics(sc, traces)
    for row, tr in zip(rows, traces):
        m = run_summary(sc, tr)["metrics"]
        assert row["chattering"] == m["chattering"][0]
        assert row["iae"] == m["iae"][0] and row["max_u"] == m["max_abs_u"][0]
        assert (row["settling"] if math.isfinite(row["settling"]) else None) == m["settling_time"][0]
    no_obs = next(r for r in rows if r["label"] == "NFNTSMC")
    assert math.isnan(no_obs["settling"]) and abs(no_obs["settling_last"] - 9.899) < 2e-3
    page = metrics_html(sc, traces)
    assert "never (entered 9.9 s)" in page and "chatter &gt; 20 Hz" not in page and "chatter > 20 Hz" in page


def test_a_diverged_run_shows_no_scores() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["alpha2=1e6", "dt=0.001"])
    traces = simulate_all(sc)
    assert not any(tr.ok for tr in traces)
    page = metrics_html(sc, traces)
    assert page.count(">diverged<") == 3 and page.count("diverged at t = ") == 3
    assert ">0<" not in page and "pass" not in page
