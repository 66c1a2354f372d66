"""uPlot time series: the compared runs overlaid, min/max-decimated, with the Theorem 2 bound times marked.

:func:`build_plots` is pure (scenario and traces in, one :class:`UplotSpec` per chart out);
:class:`TimeSeriesPanel` owns the viser handles and pushes new specs as binary arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as U

from ftsmc.core.scenario import Scenario
from ftsmc.core.trace import Trace

from ftsmc.app.dashboard.views.bounds import channel_bounds
from ftsmc.app.dashboard.views.style import BOUND_COLOUR, SERIES_BUCKETS, run_colour

#: Charts in this order whatever order they were first created in (the arm's q first, then errors).
CHART_ORDER: tuple[str, ...] = ("q", "e1", "e2", "x1", "x2", "s", "u", "D", "v")
_MARK_SCALE = "mark"  # a fixed 0..1 scale: a bound marker spans the chart height whatever the data


@dataclass(frozen=True)
class UplotSpec:
    key: str
    title: str
    data: tuple[np.ndarray, ...]
    series: tuple[dict, ...]


def minmax_decimate(t: np.ndarray, ys: list[np.ndarray], buckets: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Two points per bucket, each series' min and max in time order, on a shared time grid.

    Chattering (a fast-switching u or s) survives as a band instead of aliasing into a smooth
    line; the time shift is at most one bucket. NaN samples (a run that diverged) are skipped.
    """
    n = t.size
    if n <= 2 * buckets:
        return t, ys
    k = -(-n // buckets)
    buckets = -(-n // k)  # no bucket is all padding, so every grid time is a real one
    pad = buckets * k - n
    tb = np.concatenate([t, np.full(pad, np.nan)]).reshape(buckets, k)
    first = tb[:, 0]
    last = t[np.minimum(np.arange(1, buckets + 1) * k, n) - 1]
    x = np.column_stack([first, 0.5 * (first + last)]).ravel()
    out = []
    for y in ys:
        yb = np.concatenate([y, np.full(pad, np.nan)]).reshape(buckets, k)
        empty = np.all(np.isnan(yb), axis=1)
        i_min = np.argmin(np.where(np.isnan(yb), np.inf, yb), axis=1)
        i_max = np.argmax(np.where(np.isnan(yb), -np.inf, yb), axis=1)
        rows = np.arange(buckets)
        lo, hi = yb[rows, i_min], yb[rows, i_max]
        a = np.where(i_min <= i_max, lo, hi)
        b = np.where(i_min <= i_max, hi, lo)
        pair = np.column_stack([a, b])
        pair[empty] = np.nan
        out.append(pair.ravel())
    return x, out


def _grid(traces: list[Trace]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The longest run's time vector, and each run's sample index on it (-1 past a diverged run's end)."""
    longest = max(traces, key=lambda tr: tr.t.size)
    idx = []
    for tr in traces:
        i = np.arange(longest.t.size)
        i[i >= tr.t.size] = -1
        idx.append(i)
    return longest.t, idx


def _take(tr: Trace, name: str, channel: int, idx: np.ndarray, fn=None) -> np.ndarray:
    y = tr[name][:, channel]
    if fn is not None:
        y = fn(y)
    out = y[np.clip(idx, 0, None)].astype(np.float64)
    out[idx < 0] = np.nan
    return out


def _series(label: str, colour: str, width: float = 1.6, dash: tuple[float, ...] | None = None) -> dict:
    s: dict = {"label": label, "stroke": colour, "width": width, "points": {"show": False}}
    if dash:
        s["dash"] = dash
    return s


def _marker(x: np.ndarray, t_mark: float) -> np.ndarray | None:
    """A vertical line at t_mark: two adjacent samples at 0 and 1 on the fixed marker scale."""
    if not np.isfinite(t_mark) or t_mark <= x[0] or t_mark >= x[-1]:
        return None
    k = int(np.searchsorted(x, t_mark))
    m = np.full(x.size, np.nan)
    m[k - 1], m[k] = 0.0, 1.0
    return m


def _lines(sc: Scenario, traces: list[Trace], channel: int) -> list[tuple[str, str, list, list[tuple[str, float]]]]:
    """(key, title, [(label, colour, width, dash, y)], [(marker label, time)]) for every chart."""
    t, idx = _grid(traces)
    b = channel_bounds(sc, channel)
    arm = sc.plant.kind == "arm"
    j = channel + 1
    obs = [(i, tr) for i, tr in enumerate(traces) if tr.observer]
    charts = []

    def per_run(name: str, fn=None):
        return [(tr.label, run_colour(i), 1.6, None, _take(tr, name, channel, idx[i], fn)) for i, tr in enumerate(traces)]

    lc = sc.plant.load_change
    load = [(f"load change (t = {lc.t:g} s)", lc.t)] if lc is not None else []
    marks_total = [(f"T (47) = {b.total:.3g} s", b.total)] + load
    if arm:
        desired = [("q_d (desired)", BOUND_COLOUR, 1.4, (6, 4), _take(traces[0], "xd1", channel, idx[0]))]
        charts.append(("q", f"q{j} against the desired q{j},d (Figs. 8, 17)", per_run("x1") + desired, load))
        charts.append(("e1", f"Tracking error ξ1 = q{j} − q{j},d (Figs. 9, 13, 15, 18)", per_run("e1"), marks_total))
        charts.append(("e2", f"Velocity error ξ2 = q̇{j} − q̇{j},d", per_run("e2"), marks_total))
    else:
        charts.append(("x1", "x1 (Figs. 3a, 6a, 7a)", per_run("x1"), marks_total))
        charts.append(("x2", "x2 (Figs. 3b, 6b, 7b)", per_run("x2"), marks_total))
    s_fig = "Figs. 10, 14, 16, 19" if arm else "Figs. 3c, 6c, 7c"
    charts.append(("s", f"Sliding variable s ({s_fig})", per_run("s"), [(f"T_r (42) = {b.reaching:.3g} s", b.reaching)] + load))
    charts.append(("u", f"Control input u{j if arm else ''}", per_run("u"), load))
    d_fig = "Fig. 11" if arm else "Fig. 4"
    if obs:
        lines = []
        for i, tr in obs:
            lines.append((f"D ({tr.label})", run_colour(i), 1.2, None, _take(tr, "D", channel, idx[i])))
            lines.append((f"D̂ ({tr.label})", run_colour(i), 2.0, (5, 3), _take(tr, "D_hat", channel, idx[i])))
        charts.append(("D", f"Lumped disturbance D and the estimate D̂ (18) ({d_fig})", lines, []))
        lines = []
        for i, tr in obs:
            lines.append((f"v ({tr.label})", run_colour(i), 2.0, None, _take(tr, "v", channel, idx[i])))
            lines.append((f"|Ḋ| ({tr.label})", run_colour(i), 1.0, (3, 3), _take(tr, "D_dot", channel, idx[i], np.abs)))
        v_fig = "Fig. 12" if arm else "Fig. 5"
        charts.append(("v", f"Adaptive gain v (22) against |Ḋ|: Theorem 1 needs v > |Ḋ| ({v_fig})", lines, []))
    else:
        lines = [("D", run_colour(0), 1.4, None, _take(traces[0], "D", channel, idx[0]))]
        charts.append(("D", "Lumped disturbance D (no run uses the observer: tick NFNTSMC-ADO)", lines, []))
    return [(key, title, lines, marks, t) for key, title, lines, marks in charts]


def build_plots(sc: Scenario, traces: list[Trace], channel: int = 0, buckets: int = SERIES_BUCKETS) -> list[UplotSpec]:
    """One chart spec per signal group, for the given channel (joint)."""
    specs = []
    for key, title, lines, marks, t in _lines(sc, traces, channel):
        x, ys = minmax_decimate(t, [ln[4] for ln in lines], buckets)
        series: list[dict] = [{"label": "t (s)"}]
        data: list[np.ndarray] = [x]
        for (label, colour, width, dash, _), y in zip(lines, ys):
            series.append(_series(label, colour, width, dash))
            data.append(y)
        for label, t_mark in marks:
            m = _marker(x, t_mark)
            if m is not None:
                series.append({**_series(label, BOUND_COLOUR, 1.2, (2, 3)), "scale": _MARK_SCALE})
                data.append(m)
        specs.append(UplotSpec(key, title, tuple(data), tuple(series)))
    return specs


def _scales(x: np.ndarray) -> dict:
    # The time axis spans this result's data: set explicitly, so it cannot keep a previous
    # scenario's range (a 12 s axis over 5 s of data after a preset change).
    span = (float(x[0]), float(x[-1])) if x.size > 1 and x[-1] > x[0] else (0.0, 1.0)
    return {"x": U.Scale(time=False, auto=False, range=span), "y": U.Scale(auto=True),
            _MARK_SCALE: U.Scale(auto=False, range=(0.0, 1.0))}


class TimeSeriesPanel:
    """The uPlot charts of one tab; charts are added or hidden as the set of signals changes."""

    def __init__(self, gui: viser.GuiApi, container: viser.GuiTabHandle, aspect: float = 2.4) -> None:
        self._gui = gui
        self._container = container  # charts are created later, from the worker thread
        self._aspect = aspect
        self._handles: dict[str, viser.GuiUplotHandle] = {}
        self._order = 1000.0  # after the tab's caption and joint selector

    @property
    def handles(self) -> dict[str, viser.GuiUplotHandle]:
        return self._handles

    def show(self, specs: list[UplotSpec], atomic) -> None:
        """Push the specs: existing charts get new data and series, new ones are created."""
        keys = {s.key for s in specs}
        with self._container, atomic():
            for spec in specs:
                h = self._handles.get(spec.key)
                scales = _scales(spec.data[0])
                if h is None:
                    rank = CHART_ORDER.index(spec.key) if spec.key in CHART_ORDER else len(CHART_ORDER)
                    self._handles[spec.key] = self._gui.add_uplot(
                        spec.data, spec.series, title=spec.title, scales=scales, aspect=self._aspect,
                        legend=U.Legend(show=True, live=False), cursor=U.Cursor(drag=U.Cursor_Drag(x=True, y=False)),
                        padding=(14, 20, 0, 4), order=self._order + rank,
                    )
                    continue
                if h.scales != scales:
                    h.scales = scales
                if h.series != spec.series or len(h.data) != len(spec.data):
                    h.series = spec.series
                h.data = spec.data
                if h.title != spec.title:
                    h.title = spec.title
                h.visible = True
            for key, h in self._handles.items():
                if key not in keys:
                    h.visible = False
