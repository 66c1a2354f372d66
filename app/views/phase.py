"""Plotly figures: the phase plane with the three-region surface (Fig. 2), its zoom on |x1| <= delta,
and Fig. 1's omega0 against omega1.

Pure functions of a scenario and its traces; no viser here. The axes are error coordinates
(xi1, xi2) = (x1 - xd1, x2 - xd2), which for the Van der Pol circuit (xd = 0) are the states.
"""

from __future__ import annotations

import math

import numpy as np
import plotly.graph_objects as go

from ftsmc.app.text import escape_text
from ftsmc.app.views.sampling import stride_indices, surface_x2
from ftsmc.app.views.style import (
    BOUND_COLOUR,
    PLOT_POINTS,
    REGION_COLOURS,
    REGION_LINE_COLOURS,
    RUN_COLOURS,
    run_colour,
)
from ftsmc.core import laws
from ftsmc.core.functions import omega0, omega0_coeffs, omega1, omega_coeffs
from ftsmc.core.laws import Law, law
from ftsmc.core.metrics import reaching_time
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import plant_type
from ftsmc.core.trace import Trace

_MARGIN = {"l": 55, "r": 12, "t": 40, "b": 45}
#: Dash of each grey surface, by its place among the drawn ones (:func:`rival_laws`).
_DASHES = ("dash", "dot", "dashdot", "longdash", "longdashdot")
_RIVAL_COLOURS = RUN_COLOURS[-4:]
_RIVAL_MARKERS = ("circle-open", "square-open", "diamond-open", "triangle-up-open")


def regions_law() -> str:
    """The law whose surface is drawn region by region, (17): the registry's "regions" family."""
    return next(x.name for x in laws.LAWS if x.surface_family == "regions")


def rival_laws() -> list[Law]:
    """One law per grey surface, in the registry's order (the plug-in laws last): every law not drawn
    by region, and the laws of the linear family once (SMC and SMC-BL share s = e2 + c e1)."""
    out: list[Law] = []
    for x in laws.all_laws():  # a plug-in law's own surface too
        if x.surface_family == "regions" or (x.surface_family == "linear" and any(r.surface_family == "linear" for r in out)):
            continue
        out.append(x)
    return out


def _surface_name(x: Law, sc: Scenario | None = None) -> str:
    """A grey surface's legend name; the linear one names the laws of ``sc`` that share it
    (an STA-only scenario must not read "SMC surface")."""
    if x.surface_family == "linear":
        names = [x.label]
        if sc is not None:
            used = dict.fromkeys(law(r.controller).label for r in sc.runs if law(r.controller).surface_family == "linear")
            names = list(used) or names
        return f"{', '.join(names)} surface s = x2 + c x1 (linear)"
    return f"{x.label} surface {x.surface_eq}"

# Figures are built as plain dicts and validated once by go.Figure: building them trace by trace
# through plotly's object API costs ten times more, and this runs on every slider move.


def _axis_names(sc: Scenario, channel: int) -> tuple[str, str]:
    t = plant_type(sc.plant.kind)
    if not t.builtin:
        c = t.coordinates[channel]
        x, v = t.position_unit, t.velocity_unit
        return (f"ξ1 = {c} − {c},d" + (f" ({x})" if x else ""), f"ξ2 = {c}̇ − {c}̇,d" + (f" ({v})" if v else ""))
    if sc.plant.kind == "arm":
        j = channel + 1
        return f"ξ1 = q{j} − q{j},d (rad)", f"ξ2 = q̇{j} − q̇{j},d (rad/s)"
    return "x1", "x2"


def axis_spec(title: str, rng: tuple[float, float] | None = None, **extra) -> dict:
    """A plotly axis in the dashboard's look: titled, light grid, zero line; ``rng`` fixes the range."""
    ax = {"title": {"text": title}, "showgrid": True, "gridcolor": "#eee", "zeroline": True,
          "zerolinecolor": "#bbb", **extra}
    if rng is not None:
        ax["range"] = list(rng)
    return ax


def layout_spec(title: str, **extra) -> dict:
    """A plotly layout in the dashboard's look: small left title, legend under the plot."""
    return {
        "title": {"text": title, "x": 0.01, "font": {"size": 14}},
        "margin": _MARGIN,
        "font": {"size": 12},
        "plot_bgcolor": "white",
        "legend": {"orientation": "h", "yanchor": "top", "y": -0.14, "x": 0, "font": {"size": 11}},
        "hovermode": "closest",
        **extra,
    }


def line_trace(x: np.ndarray, y: np.ndarray | list[float], name: str, colour: str, width: float = 2.0, **extra) -> dict:
    """A plotly line as a plain dict (validated once by ``go.Figure``, ten times cheaper than the object API)."""
    return {"type": "scatter", "mode": "lines", "x": x, "y": y, "name": name,
            "line": {"color": colour, "width": width, **extra.pop("line", {})}, **extra}


def _vrect(lo: float, hi: float, colour: str) -> dict:
    return {"type": "rect", "xref": "x", "yref": "paper", "x0": lo, "x1": hi, "y0": 0, "y1": 1,
            "fillcolor": colour, "opacity": 0.8, "layer": "below", "line": {"width": 0}}


def _padded(lo: float, hi: float, frac: float = 0.08) -> tuple[float, float]:
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return lo - frac * span, hi + frac * span


def region_bounds(delta: float, x_lo: float, x_hi: float) -> list[tuple[int, float, float]]:
    """(region, from, to) pieces of [x_lo, x_hi]: 0 is |x1| > 1, 1 is delta < |x1| <= 1, 2 is |x1| <= delta."""
    edges = [(-math.inf, -1.0, 0), (-1.0, -delta, 1), (-delta, delta, 2), (delta, 1.0, 1), (1.0, math.inf, 0)]
    out = []
    for a, b, k in edges:
        lo, hi = max(a, x_lo), min(b, x_hi)
        if hi > lo:
            out.append((k, lo, hi))
    return out


#: The three regions of (17), each with its form of the surface.
REGION_SHORT = ("|x1| > 1", "δ < |x1| ≤ 1", "|x1| ≤ δ")
REGION_TEXT = (
    "s = x2 + (α1 + β1) sig(x1)^ψ1",
    "s = x2 + α1 x1 + β1 sig(x1)^φ1",
    "s = x2 + α1 x1 + β1 (ϖ sin x1 + σ sig(x1)^θ)",
)


def _surface_pieces(sc: Scenario, channel: int, x_lo: float, x_hi: float, n: int = 500) -> list[dict]:
    """The NFNTSMC surface (15), i.e. (17), drawn region by region, each in its own colour."""
    delta = sc.gain("delta", channel)
    out, shown = [], set()
    for k, lo, hi in region_bounds(delta, x_lo, x_hi):
        # The inner region is tiny at full scale: sample each piece on its own so it keeps its shape.
        x = np.linspace(lo, hi, max(24, int(n * (hi - lo) / (x_hi - x_lo))))
        out.append(line_trace(x, surface_x2(sc, regions_law(), x, channel), f"s = 0 (17), {REGION_SHORT[k]}",
                         REGION_LINE_COLOURS[k], 4.5, legendgroup=f"region{k}", showlegend=k not in shown, opacity=0.75,
                         hovertemplate=f"{REGION_TEXT[k]} = 0<extra>{REGION_SHORT[k]}</extra>"))
        shown.add(k)
    return out


def _rival_surfaces(sc: Scenario, channel: int, x: np.ndarray) -> list[dict]:
    rivals = rival_laws()
    # the laws of one family share one drawn surface (the linear one): a run shows its family's
    used = {r.name for r in rivals for run in sc.runs
            if run.controller == r.name or (r.surface_family == "linear" and law(run.controller).surface_family == "linear")}
    # each its own colour (the palette's last, Tol's muted ones, which a run takes only from the ninth
    # on), dash and open marker: two surfaces shown together never differ by dash alone
    return [
        line_trace(x, surface_x2(sc, r.name, x, channel), _surface_name(r, sc), _RIVAL_COLOURS[i % len(_RIVAL_COLOURS)],
                   1.5, line={"dash": _DASHES[i % len(_DASHES)]}, hoverinfo="skip", mode="lines+markers",
                   marker={"symbol": _RIVAL_MARKERS[i % len(_RIVAL_MARKERS)], "size": 7, "maxdisplayed": 14,
                           "color": _RIVAL_COLOURS[i % len(_RIVAL_COLOURS)]})
        for i, r in enumerate(rivals) if r.name in used
    ]


def _trajectories(traces: list[Trace], channel: int, max_points: int) -> list[dict]:
    out = []
    for i, tr in enumerate(traces):
        idx = stride_indices(tr.t.size, max_points)
        e1, e2 = tr["e1"][idx, channel], tr["e2"][idx, channel]
        colour = run_colour(i)
        # the group is an id, not text: by position, so two runs never share one and no label reaches it
        group, label = f"run{i}", escape_text(tr.label)
        out.append(line_trace(e1, e2, label, colour, 2.0, legendgroup=group,
                         hovertemplate="x1 = %{x:.4g}<br>x2 = %{y:.4g}"))
        out.append({"type": "scatter", "mode": "markers", "x": e1[:1], "y": e2[:1], "legendgroup": group,
                    "marker": {"color": colour, "size": 9}, "showlegend": False, "hoverinfo": "skip"})
        # The end of the reaching phase: where the run arrives on its surface s = 0 and stays.
        t_r = float(reaching_time(tr)[channel])
        if np.isfinite(t_r):
            k = min(int(np.searchsorted(tr.t, t_r)), tr.t.size - 1)
            out.append({"type": "scatter", "mode": "markers", "x": tr["e1"][k:k + 1, channel],
                        "y": tr["e2"][k:k + 1, channel], "legendgroup": group, "showlegend": False,
                        "name": f"{label} on s = 0", "marker": {"color": colour, "size": 11, "symbol": "x-thin",
                                                                 "line": {"width": 2.5, "color": colour}},
                        "hovertemplate": f"{label} arrives on s = 0 at t = {t_r:.3g} s<extra></extra>"})
    return out


def phase_figure(sc: Scenario, traces: list[Trace], channel: int = 0, rev: int = 0) -> go.Figure:
    """x2 against x1 with the surface s = 0 region by region, the regions shaded and each run's path."""
    return go.Figure(phase_spec(sc, traces, channel, rev))


def phase_spec(sc: Scenario, traces: list[Trace], channel: int = 0, rev: int = 0) -> dict:
    """:func:`phase_figure` as a plain dict (the dashboard writes its JSON directly: views.plotly_json)."""
    delta = sc.gain("delta", channel)
    e1 = np.concatenate([tr["e1"][:, channel] for tr in traces] + [np.zeros(1)])
    e2 = np.concatenate([tr["e2"][:, channel] for tr in traces] + [np.zeros(1)])
    e1, e2 = e1[np.isfinite(e1)], e2[np.isfinite(e2)]
    x_lo, x_hi = _padded(min(float(e1.min()), -1.25), max(float(e1.max()), 1.25))
    y_lo, y_hi = _padded(min(float(e2.min()), -0.5), max(float(e2.max()), 0.5), 0.12)
    shapes = [_vrect(lo, hi, REGION_COLOURS[k]) for k, lo, hi in region_bounds(delta, x_lo, x_hi)]
    annotations = []
    label_x = {0: (1.0 + x_hi) / 2 if x_hi > 1.0 else None, 1: (delta + 1.0) / 2, 2: 0.0}
    for k, x in label_x.items():
        if x is not None and x_lo < x < x_hi:
            annotations.append({
                "x": x, "y": 0.99 if k != 2 else 0.80, "yref": "paper", "text": REGION_SHORT[k],
                "showarrow": k == 2, "ax": -55, "ay": 0, "font": {"color": REGION_LINE_COLOURS[k], "size": 12},
                "bgcolor": "rgba(255,255,255,0.75)",
            })
    xs = np.linspace(x_lo, x_hi, 600)
    data = _rival_surfaces(sc, channel, xs) + _surface_pieces(sc, channel, x_lo, x_hi) + _trajectories(
        traces, channel, PLOT_POINTS)
    ax1, ax2 = _axis_names(sc, channel)
    joint = f", joint {channel + 1}" if sc.channels > 1 else ""
    layout = layout_spec(f"Phase plane{joint}: reach s = 0, then slide along it (Fig. 2)",
                     xaxis=axis_spec(ax1, (x_lo, x_hi)), yaxis=axis_spec(ax2, (y_lo, y_hi)), shapes=shapes,
                     annotations=annotations, datarevision=rev)
    return {"data": data, "layout": layout}


def region_r(sc: Scenario, channel: int) -> float:
    """Half-height of Theorem 2's region R: alpha1 delta + beta1 delta^phi1."""
    delta = sc.gain("delta", channel)
    return sc.gain("alpha1", channel) * delta + sc.gain("beta1", channel) * delta ** sc.gain("phi1", channel)


def _inside_window(e1: np.ndarray, e2: np.ndarray, x_lim: float, y_lim: float, max_points: int):
    """The samples inside the window, a NaN between separate visits so the line breaks there."""
    inside = (np.abs(e1) <= x_lim) & (np.abs(e2) <= y_lim)
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return np.zeros(0), np.zeros(0)
    idx = idx[stride_indices(idx.size, max_points)]
    breaks = np.flatnonzero(np.diff(idx) > max(1, e1.size // max_points) * 2) + 1
    x, y = np.insert(e1[idx], breaks, np.nan), np.insert(e2[idx], breaks, np.nan)
    return x, y


def zoom_figure(sc: Scenario, traces: list[Trace], channel: int = 0, rev: int = 0) -> go.Figure:
    """The patched region |x1| <= delta with Theorem 2's region R and the runs' final approach."""
    return go.Figure(zoom_spec(sc, traces, channel, rev))


def zoom_spec(sc: Scenario, traces: list[Trace], channel: int = 0, rev: int = 0) -> dict:
    """:func:`zoom_figure` as a plain dict."""
    delta = sc.gain("delta", channel)
    r = region_r(sc, channel)
    x_lim, y_lim = 2.0 * delta, 1.6 * r
    shapes = [_vrect(lo, hi, REGION_COLOURS[k]) for k, lo, hi in region_bounds(delta, -x_lim, x_lim)]
    shapes.append({"type": "rect", "x0": -delta, "x1": delta, "y0": -r, "y1": r, "xref": "x", "yref": "y",
                   "line": {"color": BOUND_COLOUR, "width": 1.5, "dash": "dash"}})
    annotations = [{"x": delta, "y": r, "text": "region R of Theorem 2", "showarrow": False, "xanchor": "right",
                    "yanchor": "bottom", "font": {"size": 11, "color": BOUND_COLOUR}}]
    data = _surface_pieces(sc, channel, -x_lim, x_lim, n=300)
    for i, tr in enumerate(traces):
        x, y = _inside_window(tr["e1"][:, channel], tr["e2"][:, channel], 1.2 * x_lim, 1.2 * y_lim, PLOT_POINTS)
        data.append(line_trace(x, y, escape_text(tr.label), run_colour(i), 1.5, connectgaps=False))
    ax1, ax2 = _axis_names(sc, channel)
    layout = layout_spec(f"Zoom on |x1| ≤ δ = {delta:g}: the sine patch (16) and region R",
                     xaxis=axis_spec(ax1, (-x_lim, x_lim)), yaxis=axis_spec(ax2, (-y_lim, y_lim)), shapes=shapes,
                     annotations=annotations, showlegend=False, datarevision=rev)
    return {"data": data, "layout": layout}


def fig1_data(phi1: float, delta: float, theta: float, alpha1: float, beta1: float, n: int = 300):
    """omega0 (13) and omega1 (14) on [0, 1.5 delta], and the sliding-phase response inside |x1| <= delta.

    On the surface, x1' = -(alpha1 x1 + beta1 omega(x1)) inside |x1| <= delta (17); the time to
    go from delta down to x is the integral of dx / (alpha1 x + beta1 omega(x)), computed on a
    log-spaced grid. Both patches are linear at 0, so x1 decays exponentially there (Remark 4).
    """
    varpi, sigma = omega_coeffs(phi1, delta, theta)
    varpi0, sigma0 = omega0_coeffs(phi1, delta)
    x = np.linspace(0.0, 1.5 * delta, n)
    w0 = np.array([omega0(v, phi1, delta, varpi0, sigma0) for v in x])
    w1 = np.array([omega1(v, phi1, delta, theta, varpi, sigma) for v in x])
    xs = delta * np.logspace(0.0, -4.0, n)
    rate0 = alpha1 * xs + beta1 * np.array([omega0(v, phi1, delta, varpi0, sigma0) for v in xs])
    rate1 = alpha1 * xs + beta1 * np.array([omega1(v, phi1, delta, theta, varpi, sigma) for v in xs])

    def time_to(rate: np.ndarray) -> np.ndarray:
        inv = 1.0 / rate
        return np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * -np.diff(xs))])

    return x, w0, w1, x**phi1, xs, time_to(rate0), time_to(rate1)


def fig1_figure(sc: Scenario, channel: int = 0) -> go.Figure:
    """Fig. 1: omega1 (14) lies above omega0 (13) on (0, delta), so x1 slides to 0 faster."""
    g = {k: sc.gain(k, channel) for k in ("phi1", "delta", "theta", "alpha1", "beta1")}
    x, w0, w1, ref, xs, t0, t1 = fig1_data(g["phi1"], g["delta"], g["theta"], g["alpha1"], g["beta1"])
    c0, c1 = run_colour(1), run_colour(0)
    data = [
        line_trace(x, ref, "sig(x1)^φ1: infinite slope at 0 (singular)", "#999", 1.5, line={"dash": "dot"}),
        line_trace(x, w0, "ω0 (13): FNTSMC, NTSMC", c0, 2.5),
        line_trace(x, w1, "ω1 (14): NFNTSMC", c1, 2.5),
        line_trace(t0, xs, "x1(t) with ω0", c0, 2.5, xaxis="x2", yaxis="y2", showlegend=False),
        line_trace(t1, xs, "x1(t) with ω1", c1, 2.5, xaxis="x2", yaxis="y2", showlegend=False),
    ]
    shapes = [{"type": "line", "xref": "x", "yref": "y domain", "x0": g["delta"], "x1": g["delta"], "y0": 0, "y1": 1,
               "line": {"color": BOUND_COLOUR, "dash": "dash", "width": 1}}]
    annotations = [
        {"text": "ω0 (13) and ω1 (14) against x1", "x": 0.0, "xref": "paper", "xanchor": "left", "y": 1.0,
         "yref": "paper", "yanchor": "bottom", "showarrow": False},
        {"text": "x1(t) on s = 0 from x1 = δ (α1 term included)", "x": 0.57, "xref": "paper", "xanchor": "left",
         "y": 1.0, "yref": "paper", "yanchor": "bottom", "showarrow": False},
        {"text": "δ", "x": g["delta"], "xref": "x", "y": 0.02, "yref": "y domain", "showarrow": False,
         "xanchor": "left", "font": {"color": BOUND_COLOUR}},
    ]
    layout = layout_spec(
        f"Fig. 1 (δ = {g['delta']:g}, φ1 = {g['phi1']:g}, θ = {g['theta']:g})",
        xaxis=axis_spec("x1", domain=[0.0, 0.43]), yaxis=axis_spec("ω(x1)"),
        xaxis2=axis_spec("t (s)", domain=[0.57, 1.0], anchor="y2"),
        yaxis2=axis_spec("x1", anchor="x2", type="log", exponentformat="power"),
        shapes=shapes, annotations=annotations, margin={**_MARGIN, "t": 60},
    )
    layout["legend"]["y"] = -0.2
    return go.Figure({"data": data, "layout": layout})
