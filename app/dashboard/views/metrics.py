"""The Metrics tab: measured reaching and settling times against Theorem 2's bounds, and the costs.

:func:`bounds_html` needs only the gains (it is redrawn the moment a slider moves);
:func:`metrics_html` needs the traces. Both return small self-contained HTML tables.
"""

from __future__ import annotations

import html
import math

import numpy as np

from ftsmc.core.assumptions import assumption_checks, broken
from ftsmc.core.metrics import all_metrics, chattering
from ftsmc.core.scenario import Scenario
from ftsmc.core.trace import Trace

from ftsmc.app.dashboard.views.bounds import channel_bounds
from ftsmc.app.dashboard.views.style import run_colour

_PAD = "<div style='padding:0 0.6em'>{}</div>"
_TABLE = ("<table style='border-collapse:collapse;font-size:12px;width:100%'>{}</table>")
_TH = "<th style='text-align:left;padding:2px 4px;border-bottom:1px solid #ccc'>{}</th>"
_TD = "<td style='padding:2px 4px;border-bottom:1px solid #eee'>{}</td>"
PASS = "<span style='color:#1a7f37;font-weight:600'>pass</span>"
FAIL = "<span style='color:#cf222e;font-weight:600'>fail</span>"
ASSUMPTIONS_BROKEN = "<span style='color:#9a6700;font-weight:600' title='see the lines under the table'>no verdict: assumptions broken</span>"
#: In place of a bound (and its verdict) for a controller Theorem 2 does not cover.
NA = "<span style='color:#555' title='Theorem 2 does not cover the classical SMC baseline'>n/a</span>"


def _fmt(x: float | None, unit: str = "", digits: int = 3) -> str:
    if x is None:
        return "—"
    if not math.isfinite(x):
        return "never"
    return f"{x:.{digits}g}{unit}"


def _row(cells: list[str], head: bool = False) -> str:
    cell = _TH if head else _TD
    return "<tr>" + "".join(cell.format(c) for c in cells) + "</tr>"


def bounds_html(sc: Scenario) -> str:
    """T_r (42), T_s (45) and T (47) per joint and per controller in the runs."""
    ctrls = list(dict.fromkeys(r.controller for r in sc.runs))
    printed = " (printed log term)" if sc.options.bounds_as_printed else ""
    rows = [_row(["controller", "joint" if sc.channels > 1 else "", "T_r (42)", "T_s (45)", "T (47)"], head=True)]
    for ctrl in ctrls:
        for c in range(sc.channels):
            b = channel_bounds(sc, c, ctrl)
            cells = [_fmt(b.reaching, " s"), _fmt(b.sliding, " s"), _fmt(b.total, " s")] if b.applies else [NA] * 3
            rows.append(_row([ctrl.upper().replace("_", "-"), str(c + 1) if sc.channels > 1 else "", *cells]))
    note = (
        "<p style='font-size:11px;color:#555;margin:4px 0'>Bounds from the gains alone, whatever the initial state"
        f"{printed}. FNTSMC uses Lemma 2, NTSMC Lemma 1 on both phases (see Learn). The classical SMC "
        "baseline has none: its linear surface converges exponentially and its reaching time grows with |s(0)|.</p>"
    )
    return _PAD.format("<b>Theorem 2 bounds</b>" + _TABLE.format("".join(rows)) + note)


def _verdict(measured: float | None, bound: float) -> str:
    if not math.isfinite(bound):
        return NA
    if measured is None or not math.isfinite(measured):
        return FAIL
    return PASS if measured <= bound else FAIL


def run_metrics(sc: Scenario, traces: list[Trace]) -> list[dict]:
    """Per run and joint: the measured times, their bounds and the costs (for the table and tests)."""
    out = []
    for i, tr in enumerate(traces):
        m = all_metrics(tr)
        checks = assumption_checks(sc, tr)
        for c in range(tr.channels):
            b = channel_bounds(sc, c, tr.controller)
            # Chattering after the transient: the initial swing of u would swamp the switching.
            t_after = min(b.total, 0.5 * float(tr.t[-1])) if b.applies else 0.5 * float(tr.t[-1])
            chatter = float(chattering(tr, t_start=t_after)[c])

            def at(name: str) -> float | None:
                v = m[name]
                return None if v is None else float(np.asarray(v)[c])

            out.append({
                "run": i, "label": tr.label, "joint": c, "status": tr.status, "message": tr.message,
                "reaching": at("reaching_time"), "T_r": b.reaching,
                "settling": at("settling_time"), "T": b.total,
                "iae": at("iae"), "chattering": chatter, "chatter_from": t_after, "observer_rmse": at("observer_rmse"),
                "gain_condition": at("gain_condition_time"), "max_u": at("max_abs_u"),
                "assumptions": checks, "theorem2_applies": not broken(checks),
            })
    return out


def metrics_html(sc: Scenario, traces: list[Trace]) -> str:
    rows = [_row(["run", "joint" if sc.channels > 1 else "", "reach |s| ≤ 1e-3", "≤ T_r?", "settle in R", "≤ T?",
                  "IAE", "chatter after T", "D̂ RMSE", "v > |Ḋ| from", "max |u|"], head=True)]
    real_loop = []
    for r in run_metrics(sc, traces):
        dot = f"<span style='color:{run_colour(r['run'])}'>■</span> "
        # Outside Theorem 2's assumptions a measured time against the bound is no verdict on it.
        verdict = _verdict if r["theorem2_applies"] else (lambda measured, bound: ASSUMPTIONS_BROKEN)
        if r["joint"] == 0 and r["assumptions"]:
            real_loop.append((r, r["assumptions"]))
        rows.append(_row([
            dot + html.escape(r["label"]), str(r["joint"] + 1) if sc.channels > 1 else "",
            _fmt(r["reaching"], " s"), verdict(r["reaching"], r["T_r"]),
            _fmt(r["settling"], " s"), verdict(r["settling"], r["T"]),
            _fmt(r["iae"], "", 3), _fmt(r["chattering"], "", 3), _fmt(r["observer_rmse"], "", 2),
            _fmt(r["gain_condition"], " s"), _fmt(r["max_u"], "", 3),
        ]))
    diverged = [html.escape(tr.message) for tr in traces if not tr.ok]
    warn = "".join(f"<p style='color:#cf222e;font-size:12px;margin:2px 0'>{m}</p>" for m in diverged)
    for r, checks in real_loop:
        bad = [html.escape(a.text) for a in checks if not a.held]
        good = [html.escape(a.text) for a in checks if a.held]
        head = (f"<b>{html.escape(r['label'])}</b>: Theorem 2's assumptions did not hold, so the bounds promise "
                "nothing for this run: " + "; ".join(bad)) if bad else f"<b>{html.escape(r['label'])}</b>: "
        warn += (f"<p class='ftsmc-real-loop' style='color:{'#9a6700' if bad else '#555'};font-size:12px;"
                 f"margin:2px 0'>{head}{'; ' if bad and good else ''}{'; '.join(good)}</p>")
    notes = (
        "<p style='font-size:11px;color:#555;margin:4px 0'>reach: last entry into |s| ≤ 1e-3 kept to the end; "
        "settle: last entry into region R = {|ξ1| ≤ δ, |ξ2| ≤ α1δ + β1δ^φ1} kept to the end; "
        "'never' means the run ends outside. IAE = ∫|ξ1|dt; chatter = total variation of u per second "
        "after the bound T (47), once the transient is over; "
        "D̂ RMSE and v > |Ḋ| (Theorem 1) only for runs with the observer. The reaching bound assumes the "
        "observer has converged (e_D = 0), so without the observer under a disturbance s only reaches a band "
        "around 0.</p>"
    )
    return _PAD.format("<b>Measured against the bounds</b>" + _TABLE.format("".join(rows)) + warn + notes)
