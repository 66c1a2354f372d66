"""Gain-map pictures and files: a plotly heatmap per metric and the tidy CSV (``ftsmc map``, Explore tab).

Cells whose run diverged, was refused, or whose metric does not exist (never reached, never
settled) are never given a colour of the metric's scale: they form their own categories, drawn
in neutral colours outside the scale (with an x over diverged cells) and counted in the legend.
The preset's own gains are marked with a star; on the reaching and settling maps (and on the maps
of their bounds) the level line where the measured time equals Theorem 2's bound is drawn.
"""

from __future__ import annotations

import textwrap

import numpy as np
import plotly.graph_objects as go

from ftsmc.core.batch import METRIC_NAMES, rows_csv
from ftsmc.core.gainmap import MapResult, current_value
from ftsmc.core.metrics import DWELL, F_CUT, S_TOL

from .text import escape_text
from .views.style import run_colour

#: What each metric is, for titles and colour bars.
METRIC_LABELS: dict[str, str] = {
    "reaching_time": f"reaching time (s): |s| <= {S_TOL:g} from then on, followed by >= {DWELL:g} s of the run",
    "settling_time": f"settling time (s): inside region R of Theorem 2 from then on, followed by >= {DWELL:g} s",
    "bound_reaching": "Theorem 2 bound T_r (42) (s)",
    "bound_sliding": "Theorem 2 bound T_s (45) (s)",
    "bound_total": "Theorem 2 bound T (47) (s)",
    "max_abs_u": "max |u|",
    "chattering": f"chattering: RMS of u above {F_CUT:g} Hz, second half of the run",
    "iae": "IAE: integral of |xi1| dt",
    "ise": "ISE: integral of xi1^2 dt",
    "control_energy": "control energy: integral of u^2 dt",
    "observer_rmse": "observer error: RMS of D_hat - D",
    "gain_condition_time": "time after which v > |D'| (Theorem 1) holds",
}
assert set(METRIC_LABELS) <= set(METRIC_NAMES)
#: The maps ``ftsmc map`` draws when no --metric is given.
DEFAULT_METRICS = ("reaching_time", "settling_time", "bound_reaching", "bound_total", "max_abs_u", "chattering",
                   "iae", "control_energy", "observer_rmse")
#: Measured time and the Theorem 2 bound it is held against, for the level line.
LEVEL_PAIRS = {"reaching_time": ("reaching_time", "bound_reaching"), "bound_reaching": ("reaching_time", "bound_reaching"),
               "settling_time": ("settling_time", "bound_total"), "bound_total": ("settling_time", "bound_total")}
#: Categories outside the colour scale: code, name, colour.
CATEGORIES = ((1, "never (not entered and kept for 1 s by t_final)", "#bdbdbd"), (2, "diverged", "#262626"),
              (3, "refused", "#f2b8b5"))
SCALE = "Viridis"


#: Characters per line of a map's title and of its subtitle: about the Explore panel's width
#: (660 px) at plotly's title sizes, so that no line is cut off at the panel's right edge.
TITLE_CHARS, SUBTITLE_CHARS = 58, 84


def wrap_title(text: str, width: int, prefix: str = "") -> str:
    """``prefix`` + ``text`` escaped and ``text`` broken into lines of at most ``width`` characters
    at spaces (plotly's titles do not wrap); a longer word is left whole. ``prefix`` (the user's
    scenario name and run label) is never broken: it stays one piece of escaped text, on the first
    line, alone there when it leaves too little room."""
    if len(prefix) > width - 12:
        lines = textwrap.wrap(text, width, break_long_words=False)
        return "<br>".join([escape_text(prefix), *map(escape_text, lines)])
    lines = textwrap.wrap(text, width, initial_indent=" " * len(prefix), break_long_words=False)
    if not lines:
        return escape_text(prefix)
    return "<br>".join([escape_text(prefix) + escape_text(lines[0].lstrip()), *map(escape_text, lines[1:])])


def cell_categories(res: MapResult, metric: str, run: int | str = 0) -> np.ndarray:
    """Per cell: 0 scored, 1 never (ok run, no value), 2 diverged, 3 refused (:meth:`MapResult.categories`),
    the codes of :data:`CATEGORIES`."""
    return res.categories(metric, run)


def _hover(res: MapResult, run: int | str) -> np.ndarray:
    """Per cell, why it has no score (escaped: %{customdata} is filled into the hover's markup)."""
    reason = res.batch.reason[:, res.batch.run_index(run)].reshape(res.shape)
    status = res.cell_status(run)
    text = np.where(status == "ok", "", status + ": " + reason.astype(str))
    return np.vectorize(escape_text, otypes=[object])(text) if text.size else text


def map_figure(res: MapResult, metric: str, run: int | str = 0, *, height: int = 640) -> go.Figure:
    """The heatmap of ``metric`` over the two axes, categories apart, with marker and level line."""
    z = res.grid(metric, run)
    cat = cell_categories(res, metric, run)
    xs, ys = res.x.values, res.y.values
    scored = np.where(cat == 0, z, np.nan)
    # Every text below that is not our own markup (<br>, <sup>, %{x}) is escaped: the axis names,
    # the metric, the scenario's name and the run's label come from the user's file or form.
    metric_t, x_t, y_t = escape_text(metric), escape_text(res.x.name), escape_text(res.y.name)
    hover = _hover(res, run)
    fig = go.Figure()
    fig.add_trace(go.Heatmap(
        x=xs, y=ys, z=scored, colorscale=SCALE, name=metric_t, hoverongaps=False,
        colorbar={"title": {"text": metric_t, "side": "right"}, "x": 1.02},
        customdata=hover, hovertemplate=f"{x_t}=%{{x:.4g}}<br>{y_t}=%{{y:.4g}}<br>"
                                        f"{metric_t}=%{{z:.5g}}<extra></extra>",
    ))
    counts = {code: int((cat == code).sum()) for code, _, _ in CATEGORIES}
    present = [c for c in CATEGORIES if counts[c[0]]]
    if present:
        codes = np.where(cat > 0, cat, np.nan).astype(float)
        # A discrete scale of its own: each category one flat colour, none on the metric's scale.
        scale = []
        for code, _, colour in CATEGORIES:
            lo, hi = (code - 1) / 3, code / 3
            scale += [[lo, colour], [hi, colour]]
        fig.add_trace(go.Heatmap(
            x=xs, y=ys, z=codes, zmin=0.5, zmax=3.5, colorscale=scale, showscale=False, hoverongaps=False,
            customdata=hover, name="not scored",
            hovertemplate=f"{x_t}=%{{x:.4g}}<br>{y_t}=%{{y:.4g}}<br>%{{customdata}}<extra></extra>",
        ))
        for code, name, colour in present:
            fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", name=f"{escape_text(name)}: {counts[code]} cell(s)",
                                     marker={"symbol": "square", "size": 12, "color": colour}))
        if counts[2]:
            iy, ix = np.nonzero(cat == 2)
            # an x over each diverged cell: the map's hatching, legible in grey-scale print too
            fig.add_trace(go.Scatter(x=xs[ix], y=ys[iy], mode="markers", showlegend=False, hoverinfo="skip",
                                     marker={"symbol": "x-thin", "size": 7, "line": {"width": 1.5, "color": "#ffffff"}}))
    if metric in LEVEL_PAIRS:
        measured, bound = LEVEL_PAIRS[metric]
        margin = (res.batch.value(measured, run) - res.batch.value(bound, run)).max(axis=1).reshape(res.shape)
        finite = np.isfinite(margin)
        if finite.any() and margin[finite].min() < 0 < margin[finite].max():
            fig.add_trace(go.Contour(
                x=xs, y=ys, z=margin, contours={"start": 0, "end": 0, "size": 1, "coloring": "none"},
                line={"color": run_colour(1), "width": 3, "dash": "dash"}, showscale=False, hoverinfo="skip",
                name=f"{escape_text(measured)} = {escape_text(bound)}", showlegend=True,
            ))
        over = int((margin[finite] > 0).sum())
        level_note = (f"; measured {measured.split('_')[0]} time above its bound in {over} of "
                      f"{int(finite.sum())} scored cells"
                      + ("" if 0 < over < finite.sum() else " (no level line: one side only)"))
    else:
        level_note = ""
    x0, y0 = current_value(res.batch.base, res.x.name), current_value(res.batch.base, res.y.name)
    if x0 is not None and y0 is not None:
        fig.add_trace(go.Scatter(x=[x0], y=[y0], mode="markers", name=f"{escape_text(res.batch.base.name)}'s own gains",
                                 marker={"symbol": "star", "size": 16, "color": run_colour(4),
                                         "line": {"width": 1.5, "color": "#000"}},
                                 hovertemplate=f"preset: {x_t}={x0:g}, {y_t}={y0:g}<extra></extra>"))
    joint = " (largest over the joints)" if res.batch.channels > 1 else ""
    head = wrap_title(f"{METRIC_LABELS.get(metric, metric)}{joint}", TITLE_CHARS,
                      prefix=f"{res.batch.base.name}, {res.batch.runs[res.batch.run_index(run)]}: ")
    sub = wrap_title(f"{res.x.n} x {res.y.n} cells{level_note}", SUBTITLE_CHARS)
    lines = head.count("<br>") + sub.count("<br>") + 2
    fig.update_layout(
        title={"text": f"{head}<br><sup>{sub}</sup>", "x": 0.01, "y": 0.99, "yref": "container", "yanchor": "top"},
        margin={"t": 24 + 22 * lines},
        xaxis={"title": x_t, "type": "log" if res.x.log else "linear"},
        yaxis={"title": y_t, "type": "log" if res.y.log else "linear"},
        template="plotly_white", height=height, legend={"orientation": "h", "y": -0.15},
    )
    return fig


def map_csv(res: MapResult) -> str:
    """Tidy: one row per cell, run and channel (ix, iy, the two values, status, reason, every metric)."""
    return rows_csv(res.rows())
