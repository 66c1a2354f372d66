"""The charts a tour step names, as plotly figures that print (the worksheet embeds them as PNG).

A step's figure is what its text points at: the sweep chart of the panel, the Time series tab's
charts of ``step.charts`` (the same lines, markers and scales as the tab's uPlot charts, for the
step's joint), or the Phase plane tab's phase plane and Fig. 1. No viser import: the worksheet and
the tests use these without a server.
"""

from __future__ import annotations

import math

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ftsmc.app.dashboard.tour.facts import FINITE_TIME, SWEEP_DIRECTIONS, SWEEP_RADII, largest_x0, sweep
from ftsmc.app.dashboard.tour.model import TourStep, shown_step
from ftsmc.app.text import escape_text
from ftsmc.app.views.phase import axis_spec, fig1_figure, layout_spec, line_trace, phase_figure
from ftsmc.app.views.style import BOUND_COLOUR, run_colour

__all__ = ["figure_alt", "figure_table", "step_figures", "sweep_figure", "timeseries_figure"]


def sweep_figure() -> go.Figure:
    """Reaching time against |x(0)| (log axis) for NFNTSMC-ADO (fixed time) and the finite-time law,
    with T_r (42) and the largest initial state the sampled NFNTSMC takes at the preset's dt."""
    fixed, finite = sweep(), sweep(FINITE_TIME)
    lim = largest_x0()
    data = []
    n = len(SWEEP_RADII)
    for i, (res, name) in enumerate(((fixed, "NFNTSMC-ADO (fixed time)"),
                                     (finite, "super-twisting (finite time)"))):
        # One line per direction of the sweep (circles, diamonds), so that neither zigzags between them.
        for k, symbol in enumerate(("circle", "diamond")[:len(SWEEP_DIRECTIONS)]):
            part = slice(k * n, (k + 1) * n)
            ok = np.isfinite(res.reaching[part])
            data.append(line_trace(res.norm[part][ok], res.reaching[part][ok], name, run_colour(i), 1.0,
                                   mode="markers+lines", marker={"size": 6, "symbol": symbol},
                                   legendgroup=name, showlegend=k == 0))
    lo = float(fixed.norm.min())
    # The bound and the limit: neither in a run's colour (a line told from NFNTSMC-ADO's by its dash
    # alone would need colour vision to read), each its own colour and orientation.
    data.append(line_trace(np.array([lo, lim.largest]), [fixed.bound_reaching] * 2,
                           f"T_r (42) = {fixed.bound_reaching:.3f} s", BOUND_COLOUR, 1.2, line={"dash": "dash"}))
    top = 1.15 * float(np.nanmax(np.concatenate([fixed.reaching, finite.reaching])))
    data.append(line_trace(np.array([lim.largest] * 2), [0.0, top], f"largest |x(0)| at dt {lim.dt:g} s: {lim.largest:.3g}",
                           run_colour(3), 1.2, line={"dash": "dot"}))
    # The legend inside the plot's empty upper left (both laws are fast there), so that it hides
    # neither the x axis nor its label on the short chart.
    layout = layout_spec("Reaching time against the distance of the initial state",
                         xaxis=axis_spec("|x(0)|", type="log"), yaxis=axis_spec("reaching time (s)", rangemode="tozero"),
                         shapes=[], annotations=[])
    layout["yaxis"]["range"] = [0.0, top]
    layout["xaxis"]["range"] = [math.log10(lo) - 0.1, math.log10(lim.largest) + 0.1]  # the limit line inside
    layout["legend"] = {"orientation": "v", "yanchor": "top", "y": 0.98, "xanchor": "left", "x": 0.01,
                        "font": {"size": 10}, "bgcolor": "rgba(255,255,255,0.8)"}
    fig = go.Figure({"data": data, "layout": layout})
    fig.update_layout(font={"color": "#222"}, colorway=[BOUND_COLOUR])
    return fig


def timeseries_figure(step: TourStep) -> go.Figure:
    """The Time series tab's charts ``step.charts`` of joint ``step.joint``, one row each."""
    from ftsmc.app.dashboard.panels.timeseries import _MARK_SCALE, build_plots

    sh = shown_step(step)
    specs = build_plots(sh.scenario, list(sh.traces), step.joint, only=step.charts)
    fig = make_subplots(rows=len(specs), cols=1, vertical_spacing=0.14 if len(specs) > 1 else 0.1,
                        subplot_titles=[escape_text(sp.title) for sp in specs])
    seen: set[str] = set()
    groups: dict[str, str] = {}
    for row, sp in enumerate(specs, start=1):
        x = np.asarray(sp.data[0], dtype=float)
        for series, y in zip(sp.series[1:], sp.data[1:]):
            label = str(series.get("label", ""))
            colour, dash = str(series.get("stroke", "#333")), series.get("dash")
            if series.get("scale") == _MARK_SCALE:
                # a bound or event marker: the tab draws it as a vertical line on a 0..1 scale
                hit = np.flatnonzero(np.asarray(y, dtype=float) == 1.0)
                if hit.size:
                    style = {"color": colour, "width": 1.2, "dash": "dash" if dash else "solid"}
                    fig.add_vline(x=float(x[hit[0]]), row=row, col=1, line=style)
                    if label not in seen:  # named in the legend: labels on the chart would overlap
                        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", name=escape_text(label),
                                                 line=style), row=row, col=1)
                        seen.add(label)
                continue
            # legend groups by position, not by label: a label is data and stays out of the markup
            group = groups.setdefault(label, f"run{len(groups)}")
            # A dashed line is the second curve of a pair in its run's colour (D̂ on D, |Ḋ| under v, the
            # command under the applied u): markers too, so that print and colour-blind eyes tell them apart.
            marks = {"mode": "lines+markers", "marker": {"symbol": PAIR_MARKERS[len(groups) % len(PAIR_MARKERS)],
                                                          "size": 6, "color": colour, "maxdisplayed": 14}} if dash else {}
            fig.add_trace(go.Scatter(x=x, y=np.asarray(y, dtype=float), **({"mode": "lines"} | marks),
                                     name=escape_text(label), legendgroup=group, showlegend=label not in seen,
                                     line={"color": colour, "width": float(series.get("width", 1.6)),
                                           "dash": "dash" if dash else "solid"}), row=row, col=1)
            seen.add(label)
        y_scale = sp.scales.get("y", {})
        if y_scale.get("log"):
            fig.update_yaxes(type="log", row=row, col=1)
        elif y_scale.get("range") is not None:
            fig.update_yaxes(range=list(y_scale["range"]), row=row, col=1)
        if len(sp.axes) > 1:
            fig.update_yaxes(title_text=escape_text(sp.axes[1].get("label", "")), row=row, col=1)
        fig.update_xaxes(title_text="t (s)", row=row, col=1)
    fig.update_layout(template="plotly_white", height=340 * len(specs) + 200, margin={"t": 70, "l": 70, "r": 20, "b": 50},
                      legend={"orientation": "h", "y": -0.06, "yanchor": "top", "font": {"size": 11}}, font={"color": "#222"})
    return fig


#: The markers of the dashed curve of a pair (one per legend group, in turn).
PAIR_MARKERS = ("diamond", "square", "triangle-up", "cross", "star", "circle-open")


def _num(x: float) -> str:
    return f"{x:.4g}"


def _cell(text: str) -> str:
    """A figure's text (already escaped by the figure's builder) as a markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _chart_of(fig: go.Figure, yaxis: str) -> str:
    """The chart a trace is drawn in: its subplot's title (several rows), else the figure's title."""
    n = int(yaxis[1:] or 1) if yaxis and yaxis.startswith("y") else 1
    titles = [a.text for a in fig.layout.annotations or () if a.text and a.yref == "paper" and a.xref == "paper"]
    if len([k for k in fig.layout if k.startswith("yaxis")]) > 1 and n <= len(titles):
        return str(titles[n - 1])
    return str(fig.layout.title.text or "")


def figure_table(caption: str, fig: go.Figure) -> str:
    """A text alternative of a chart (markdown): per named curve, the chart it is in, its samples as
    drawn, the x range, and y at the start, its least and largest value and at the end."""
    rows = []
    for tr in fig.data:
        name, x, y = getattr(tr, "name", None), getattr(tr, "x", None), getattr(tr, "y", None)
        if not name or x is None or y is None:
            continue
        xa = np.array([np.nan if v is None else v for v in x], dtype=float)
        ya = np.array([np.nan if v is None else v for v in y], dtype=float)
        ok = np.isfinite(xa) & np.isfinite(ya)
        if not ok.any():
            continue  # a legend entry of a marker line
        xs, ys = xa[ok], ya[ok]
        rows.append(f"| {_cell(_chart_of(fig, getattr(tr, 'yaxis', None) or 'y'))} | {_cell(name)} | {ok.sum()} | "
                    f"{_num(xs[0])} to {_num(xs[-1])} | {_num(ys[0])} | {_num(ys.min())} | {_num(ys.max())} | "
                    f"{_num(ys[-1])} |")
    head = ("| chart | curve | points | x from / to | y first | y least | y largest | y last |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- |")
    return f"**{_cell(caption)}**, as a table (the curves as drawn):\n\n" + head + "\n" + "\n".join(rows)


def figure_alt(caption: str, fig: go.Figure) -> str:
    """A short description of a chart without its numbers (an image's alt text on a worksheet, which
    must not give the answer away): the caption, the chart titles and the curves' names."""
    names = list(dict.fromkeys(str(tr.name) for tr in fig.data if getattr(tr, "name", None)))
    charts = list(dict.fromkeys(_chart_of(fig, getattr(tr, "yaxis", None) or "y") for tr in fig.data))
    return f"{caption}: {'; '.join(c for c in charts if c)}. Curves: {', '.join(names)}."


def step_figures(step: TourStep) -> list[tuple[str, go.Figure]]:
    """(caption, figure) for each chart the step names; empty when it names only tables (Metrics, Live)."""
    if step.figure == "sweep":
        return [("The sweep chart of the tour panel", sweep_figure())]
    if step.charts:
        return [(f"The Time series tab, joint {step.joint + 1}" if step.scenario().channels > 1 else
                 "The Time series tab", timeseries_figure(step))]
    if "Phase plane" in step.tabs:
        sh = shown_step(step)
        return [("The Phase plane tab", phase_figure(sh.scenario, list(sh.traces), step.joint)),
                ("The Phase plane tab, bottom chart (Fig. 1)", fig1_figure(sh.scenario, step.joint))]
    return []
