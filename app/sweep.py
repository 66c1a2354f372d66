"""The fixed-time property made visible: a sweep's figure, CSV and printed summary.

The sweep itself (random initial errors in a ball or box, each simulated with the scenario's first
run, their reaching and settling times against T_r (42) and T (47)) is :func:`ftsmc.core.sweep.run_sweep`;
this module only presents its :class:`~ftsmc.core.sweep.SweepResult`.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ftsmc.core.sweep import SweepResult

from .text import escape_text
from .views.style import BOUND_COLOUR, run_colour


def sweep_csv(res: SweepResult) -> str:
    """One row per initial state: |xi0|, xi0, x0, per-channel and overall times, status."""
    nc = res.scenario.channels
    comps = [f"{p}_{c + 1}" for p in ("xi1", "xi2") for c in range(nc)]
    states = [f"{p}_{c + 1}" for p in ("x1", "x2") for c in range(nc)]
    header = (["index", "norm_xi0"] + [f"{c}_0" for c in comps] + [f"{s}_0" for s in states]
              + [f"reaching_time_{c + 1}" for c in range(nc)] + [f"settling_time_{c + 1}" for c in range(nc)]
              + ["reaching_time", "settling_time", "bound_reaching", "bound_total", "status"])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    norm, rmax, smax = res.norm, res.reaching_max, res.settling_max
    for i in range(len(norm)):
        nums = [norm[i], *res.xi0[i], *res.x0[i], *res.reaching[i], *res.settling[i], rmax[i], smax[i],
                res.bounds["bound_reaching"], res.bounds["bound_total"]]
        w.writerow([i] + [repr(float(v)) for v in nums] + [res.status[i]])
    return buf.getvalue()


def summary_lines(res: SweepResult) -> list[str]:
    """Human-readable result: worst times against the bounds, and how many stayed within them."""
    n = len(res.status)
    r, s = res.reaching_max, res.settling_max
    lines = [
        f"{res.scenario.name}: {n} initial states, |xi(0)| <= {res.radius:g} ({res.shape}), seed {res.seed}, "
        f"simulated in {res.elapsed:.1f} s of wall-clock time",
    ]
    for what, t, key, eq in (("reaching", r, "bound_reaching", "(42)"), ("settling", s, "bound_total", "(47)")):
        ok = np.isfinite(t)
        bound = res.bounds[key]
        worst = f"{np.nanmax(t):.4f} s" if ok.any() else "n/a"
        within = (f"bound {eq} {bound:.4f} s, within bound {int((t[ok] <= bound).sum())}/{n}" if math.isfinite(bound)
                  else "no fixed-time bound for this controller")
        lines.append(
            f"  {what} time: max {worst}, {within}"
            + (f", never {'reached' if what == 'reaching' else 'settled'} {int((~ok).sum())}" if (~ok).any() else "")
        )
    if res.diverged:
        lines.append(f"  diverged: {res.diverged}/{n}")
    return lines


def sweep_figure(res: SweepResult) -> go.Figure:
    """Reaching and settling times against |xi(0)|, with the Theorem 2 bounds as horizontal lines."""
    sc = res.scenario
    fig = make_subplots(rows=2, cols=1, vertical_spacing=0.16,
                        subplot_titles=["Reaching time (|s| \u2264 1e-3 to the end) against |\u03be(0)|",
                                        "Settling time (into region R of Theorem 2) against |\u03be(0)|"])
    for row, (t, key, eq) in enumerate(((res.reaching_max, "bound_reaching", "T<sub>r</sub> (42)"),
                                        (res.settling_max, "bound_total", "T (47)")), start=1):
        ok = np.isfinite(t)
        fig.add_trace(go.Scatter(x=res.norm[ok], y=t[ok], mode="markers", name="initial state" if row == 1 else None,
                                 showlegend=row == 1, legendgroup="runs",
                                 marker={"size": 5, "color": run_colour(0), "opacity": 0.6}), row=row, col=1)
        bound = res.bounds[key]
        if not math.isfinite(bound):  # the classical SMC baseline: Theorem 2 does not apply
            continue
        fig.add_hline(y=bound, line={"color": BOUND_COLOUR, "dash": "dash"}, row=row, col=1,
                      annotation={"text": f"{eq} bound = {bound:.3f} s"}, annotation_position="top left")
        fig.update_yaxes(title_text="time (s)", rangemode="tozero", row=row, col=1)
        fig.update_xaxes(title_text="|\u03be(0)|", row=row, col=1)
    fig.update_layout(
        title={"text": f"Fixed-time convergence: {len(res.status)} random initial states of {escape_text(sc.name)} "
                       f"({sc.runs[0].controller.upper()}{'-ADO' if sc.runs[0].observer else ''}, "
                       f"|\u03be(0)| \u2264 {res.radius:g}, {res.shape}, seed {res.seed})", "x": 0.01},
        template="plotly_white", height=820, showlegend=False,
    )
    return fig
