"""uPlot time series: the compared runs overlaid, min/max-decimated, with the phases and bounds marked.

Every chart marks where each run arrives on s = 0 (the end of its reaching phase) and the bounds
of Theorem 2 where they apply; the Lyapunov chart shows V = s²/2 under Lemma 3's envelope.

:func:`build_plots` is pure (scenario and traces in, one :class:`UplotSpec` per chart out);
:class:`TimeSeriesPanel` owns the viser handles and pushes new specs as binary arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import viser
import viser.uplot as U

from ftsmc.app.text import escape_text
from ftsmc.app.views.bounds import channel_bounds
from ftsmc.app.views.style import BOUND_COLOUR, SERIES_BUCKETS, run_colour
from ftsmc.core.bounds import has_theorem2_bounds, lyapunov_envelope, reaching_lemma, reaching_lyapunov_rates
from ftsmc.core.metrics import entered_and_kept, reaching_time
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import plant_type
from ftsmc.core.trace import Trace

#: One line of a chart: label, colour, width, dash (uPlot's on/off pattern, or None for solid), y.
Line = tuple[str, str, float, "tuple[float, ...] | None", np.ndarray]

_MARK_SCALE = "mark"  # a fixed 0..1 scale: a bound marker spans the chart height whatever the data


@dataclass(frozen=True)
class UplotSpec:
    key: str
    title: str
    data: tuple[np.ndarray, ...]
    series: tuple[U.Series, ...]
    scales: dict = field(default_factory=dict)  # x pinned to the data; y linear, log or clipped
    axes: tuple[U.Axis, ...] = ()  # "t (s)" and the y label with its unit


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


#: Every chart's place, whatever order the signals first appear in (a preset change keeps it).
CHART_ORDER = ("q", "x1", "e1", "x2", "e2", "s", "V", "u", "D", "D_err", "v")
#: The log-scale toggles: name -> (label, the charts it turns to |y| on a log axis).
LOG_TOGGLES: dict[str, tuple[str, tuple[str, ...]]] = {
    "s": ("log |s|", ("s",)),
    "x1": ("log |x1| / |ξ1|", ("x1", "e1")),
    "D_err": ("log |D̂ − D|", ("D_err",)),
}
#: |u| above this many times its 99th percentile counts as the start-up spike: the u chart is clipped there.
U_CLIP_FACTOR = 1.5


@dataclass(frozen=True)
class _Chart:
    key: str
    title: str
    unit: str  # the y axis label
    lines: list[Line]
    marks: list  # (label, colour, dash, t)
    log: bool = False
    y_range: tuple[float, float] | None = None


def _per_s(unit: str) -> str:
    """``unit`` per second: "rad/s" → "rad/s²", "rad/s²" → "rad/s³", "m" → "m/s"."""
    for a, b in (("/s²", "/s³"), ("/s", "/s²")):
        if unit.endswith(a):
            return unit[: -len(a)] + b
    return f"{unit}/s"


def _units(sc: Scenario, channel: int) -> dict[str, str]:
    """Axis labels with units: rad, rad/s, N·m for the arm; the circuit's state in arbitrary units
    (a.u.); a plug-in plant's from its declaration (core/plant_types.py), a.u. where it gives none."""
    t = plant_type(sc.plant.kind)
    if not t.builtin:
        x, u = t.position_unit or "a.u.", t.input_unit or "a.u."
        v = t.velocity_unit or _per_s(x)
        c = t.coordinates[channel]
        return {"q": f"{c} ({x})", "e1": f"ξ1 ({x})", "e2": f"ξ2 ({v})", "s": f"s ({v})", "V": f"V (({v})²)",
                "u": f"u{channel + 1 if t.channels > 1 else ''} ({u})", "D": f"D ({_per_s(v)})",
                "D_err": f"D̂ − D ({_per_s(v)})", "v": f"v, |Ḋ| ({_per_s(_per_s(v))})",
                "x1": f"{c} ({x})", "x2": f"{c}̇ ({v})"}
    if sc.plant.kind == "arm":
        j = channel + 1
        return {"q": f"q{j} (rad)", "e1": "ξ1 (rad)", "e2": "ξ2 (rad/s)", "s": "s (rad/s)", "V": "V (rad²/s²)",
                "u": f"u{j} (N·m)", "D": "D (rad/s²)", "D_err": "D̂ − D (rad/s²)", "v": "v, |Ḋ| (rad/s³)"}
    return {"x1": "x1 (a.u.)", "x2": "x2 (a.u./s)", "s": "s (a.u./s)", "V": "V (a.u.²/s²)", "u": "u (a.u./s²)",
            "D": "D (a.u./s²)", "D_err": "D̂ − D (a.u./s²)", "v": "v, |Ḋ| (a.u./s³)"}


def unit_of(sc: Scenario, key: str, channel: int = 0) -> str:
    """The unit of a chart's signal as its axis label gives it ("rad/s³", "a.u./s²"): for texts
    that quote the signal's numbers."""
    return _units(sc, channel)[key].split(" (", 1)[1][:-1]


def _log_unit(unit: str) -> str:
    name, rest = unit.split(" (", 1)
    return f"|{name}| ({rest[:-1]}, log)" if not name.startswith("V") else f"{name} ({rest[:-1]}, log)"


def _fmt_t(t: float) -> str:
    return f"{t:.3g} s"  # the Metrics tab's precision, so the two never disagree


def observer_converged_time(tr: Trace, channel: int, *, rel_tol: float = 1e-3) -> float:
    """When e_D = D̂ − D has become negligible (|e_D| <= rel_tol max|D|, kept): Theorem 2 counts from there.

    A run without the observer qualifies from t = 0 only if D is zero (d = 0 and the plant is the
    model); otherwise e_D = D never vanishes and NaN is returned.
    """
    d = tr["D"][:, channel]
    scale = float(np.nanmax(np.abs(d))) if d.size else 0.0
    if not tr.observer:
        return float(tr.t[0]) if scale <= 1e-9 else float("nan")
    err = np.abs(tr["D_hat"][:, channel] - d)
    return float(entered_and_kept(tr.t, (err <= max(rel_tol * scale, 1e-9))[:, None])[0])


def _envelope(sc: Scenario, tr: Trace, channel: int, t: np.ndarray, v_run: np.ndarray) -> tuple[float, np.ndarray] | None:
    """Lemma 3's fixed-time envelope of V from the observer's convergence on; None where it does not apply."""
    if not has_theorem2_bounds(tr.controller):
        return None
    t0 = observer_converged_time(tr, channel)
    if not np.isfinite(t0):
        return None
    rates = reaching_lyapunov_rates(*(sc.gain(k, channel) for k in ("alpha2", "beta2", "psi2", "phi2")),
                                    controller=tr.controller, reaching_as_printed=sc.options.reaching_as_printed)
    k0 = int(np.searchsorted(t, t0))
    if k0 >= t.size or not np.isfinite(v_run[k0]) or v_run[k0] <= 0.0:
        return None
    env = np.full(t.size, np.nan)
    env[k0:] = lyapunov_envelope(rates, float(v_run[k0]), t[k0:])
    return t0, _positive(env)


def _u_range(lines: list, t: np.ndarray, traces: list[Trace]) -> tuple[tuple[float, float] | None, str]:
    """A y range that keeps the start-up spike from flattening u, and the words stating the peak."""
    ys = [ln[4] for ln in lines if np.isfinite(ln[4]).any()]
    if not ys:
        return None, ""
    peak, where, who = -1.0, 0, 0
    for i, y in enumerate(ys):
        a = np.where(np.isfinite(y), np.abs(y), -1.0)
        k = int(np.argmax(a))
        if a[k] > peak:
            peak, where, who = float(a[k]), k, i
    lim = U_CLIP_FACTOR * max(float(np.quantile(np.abs(y[np.isfinite(y)]), 0.99)) for y in ys)
    if not lim > 0.0 or peak <= lim:
        return None, ""
    lo = max(min(float(np.nanmin(y)) for y in ys), -lim)
    hi = min(max(float(np.nanmax(y)) for y in ys), lim)
    pad = 0.05 * (hi - lo)
    words = (f": range clipped to the bulk of the samples; peak |u| = {peak:.4g} at t = {_fmt_t(float(t[where]))} "
             f"({traces[who].label}); drag to zoom")
    return (lo - pad, hi + pad), words


def _decades(ys: list[np.ndarray], most: int = 8) -> dict:
    """Ticks at powers of ten spanning the data, labelled 1e-6 ... (uPlot's own labels of a log axis
    round everything below 1e-3 to "0"); at most ``most`` of them."""
    vals = np.concatenate([y[np.isfinite(y) & (y > 0)] for y in ys] + [np.zeros(0)])
    if vals.size == 0:
        return {}
    lo, hi = int(np.floor(np.log10(vals.min()))), int(np.ceil(np.log10(vals.max())))
    every = max(1, -(-(hi - lo + 1) // most))
    powers = [k for k in range(lo, hi + 1) if (k - hi) % every == 0]
    return {"splits": tuple(10.0**k for k in powers),
            "values": tuple("1" if k == 0 else "10" if k == 1 else f"1e{k}" for k in powers)}


#: The box over the charts a tour step names (lecture mode): an amber no run's line is drawn in.
POINTER_COLOUR = "#E8A317"
#: The Lyapunov envelopes: the bounds' colour, and a dash pattern per run (V keeps the run's colour).
ENVELOPE_COLOUR = BOUND_COLOUR
ENVELOPE_DASHES: tuple[tuple[int, int], ...] = ((7, 3), (3, 3), (12, 4), (1, 3))
#: V above its envelope by more than this share counts as above (the envelope is a quadrature).
ENVELOPE_SLACK = 0.01


def _v_floor(v_runs: list[np.ndarray]) -> float:
    """The smallest V any run ends at: once the state has stopped moving V stays there, and below
    it a log axis shows only round-off and the sign changes of s, which would read as V rising
    again; 0 when no run ends above 0."""
    ends = [float(v[np.isfinite(v)][-1]) for v in v_runs if np.isfinite(v).any()]
    ends = [e for e in ends if e > 0.0]
    return min(ends) if ends else 0.0


def _floored(y: np.ndarray, floor: float) -> np.ndarray:
    out = _positive(y)
    out[out < floor] = np.nan
    return out


def _time_above(t: np.ndarray, v: np.ndarray, env: np.ndarray) -> float:
    """How long (s, at the chart's samples) V lies above its envelope by more than ENVELOPE_SLACK."""
    with np.errstate(invalid="ignore"):
        above = (v > (1.0 + ENVELOPE_SLACK) * env) & np.isfinite(env)
    return float(np.sum(np.diff(t)[above[:-1]]))


def _positive(y: np.ndarray) -> np.ndarray:
    """Zeros (and negatives) become gaps: a log axis cannot show them."""
    out = np.array(y, dtype=np.float64)
    out[~(out > 0.0)] = np.nan
    return out


def _lines(sc: Scenario, traces: list[Trace], channel: int, log: frozenset[str] = frozenset(),
           only: tuple[str, ...] | None = None) -> tuple[np.ndarray, list[_Chart]]:
    """The time grid and every chart of one channel: its lines, markers and axis."""
    t, idx = _grid(traces)
    b = channel_bounds(sc, channel)
    pt = plant_type(sc.plant.kind)
    arm = pt.kind == "arm"
    # the paper's figure numbers belong to its two plants; a plug-in's charts name none
    figs = (lambda ref: f" ({ref})") if pt.builtin else (lambda ref: "")
    tracking = pt.kind != "vdp"  # q against q_d, ξ1, ξ2 (the circuit's charts are x1 and x2)
    j = channel + 1
    cq = pt.coordinates[channel]
    dq = f"q̇{j}" if arm else f"{cq}̇"  # the arm's symbol puts the dot on q, before the joint's number
    units = _units(sc, channel)
    obs = [(i, tr) for i, tr in enumerate(traces) if tr.observer]
    logged = {key for name in log for key in LOG_TOGGLES[name][1]}
    charts: list[_Chart] = []

    def per_run(name: str, fn=None):
        return [(tr.label, run_colour(i), 1.6, None, _take(tr, name, channel, idx[i], fn)) for i, tr in enumerate(traces)]

    # The two phases: each run's own arrival on s = 0 (the Metrics tab's number), on every chart.
    reach = []
    for i, tr in enumerate(traces):
        t_r = float(reaching_time(tr)[channel])
        if np.isfinite(t_r):
            reach.append((f"{tr.label} on s = 0 at {_fmt_t(t_r)}", run_colour(i), (2, 2), t_r))
    # The arm's load change (Figs. 15, 16) is marked on every chart that marks the runs' events.
    lc = sc.plant.load_change
    if lc is not None:
        reach.append((f"load change (t = {lc.t:g} s)", BOUND_COLOUR, (1, 3), lc.t))
    # Theorem 2's reaching bound of each controller in the runs (none for the classical baseline).
    ctrls = list(dict.fromkeys(tr.controller for tr in traces))
    bound_marks = []
    for ctrl in ctrls:
        cb = channel_bounds(sc, channel, ctrl)
        if cb.applies:
            colour = BOUND_COLOUR if len(ctrls) == 1 else run_colour(next(i for i, tr in enumerate(traces)
                                                                          if tr.controller == ctrl))
            name = "" if len(ctrls) == 1 else f" {ctrl.upper()}"
            bound_marks.append((f"T_r (42){name} = {_fmt_t(cb.reaching)}", colour, (8, 4), cb.reaching))
    marks_total = ([(f"T (47) = {_fmt_t(b.total)}", BOUND_COLOUR, (2, 3), b.total)] if b.applies else []) + reach

    def chart(key: str, title: str, lines, marks: list, **kw) -> None:
        if only is not None and key not in only:
            return
        lines = lines() if callable(lines) else lines
        unit = kw.pop("unit", units[key])
        if key in logged:
            lines = [(lab, col, w, dash, _positive(np.abs(y))) for lab, col, w, dash, y in lines]
            kw["log"], unit = True, _log_unit(unit)
        charts.append(_Chart(key, title, unit, lines, marks, **kw))

    if tracking:
        desired = [(f"{'q' if arm else cq}_d (desired)", BOUND_COLOUR, 1.4, (6, 4), _take(traces[0], "xd1", channel, idx[0]))]
        chart("q", f"{cq} against the desired {cq},d{figs('Figs. 8, 17')}", lambda: per_run("x1") + desired, reach)
        chart("e1", f"Tracking error ξ1 = {cq} − {cq},d{figs('Figs. 9, 13, 15, 18')}", lambda: per_run("e1"),
              marks_total)
        chart("e2", f"Velocity error ξ2 = {dq} − {dq},d", lambda: per_run("e2"), marks_total)
    else:
        chart("x1", "x1 (Figs. 3a, 6a, 7a)", lambda: per_run("x1"), marks_total)
        chart("x2", "x2 (Figs. 3b, 6b, 7b)", lambda: per_run("x2"), marks_total)
    s_fig = "Figs. 10, 14, 16, 19" if arm else "Figs. 3c, 6c, 7c"
    chart("s", f"Sliding variable s{figs(s_fig)}: the reaching phase, then sliding on s = 0", lambda: per_run("s"),
          bound_marks + reach)

    if only is None or "V" in only:  # the envelopes cost a quadrature each: only for a chart shown
        _lyapunov_chart(chart, sc, traces, channel, t, idx, bound_marks + reach, units["V"])

    if only is None or "u" in only:
        lines = per_run("u")
        rng, words = _u_range(lines, t, traces)  # the applied u's range (the command may ask for far more)
        limited = sc.loop.actuator or sc.loop.delay > 0
        if limited:
            # The actuator changed what the controller asked for: the command, thin and dashed, under it.
            lines = lines + [(f"u commanded ({tr.label})", run_colour(i) + "99", 1.0, (4, 3),
                              _take(tr, "u_cmd", channel, idx[i])) for i, tr in enumerate(traces)]
        title = f"Control input u{j if pt.channels > 1 else ''}" + (
            ": applied (solid) against commanded (dashed)" if limited else "")
        chart("u", title + words, lines, reach, y_range=rng)
    d_fig = figs("Fig. 11" if arm else "Fig. 4")
    if obs:
        def dist():
            lines: list[Line] = []
            for i, tr in obs:
                # D a wide pale band, D̂ a thin dashed line on it: told apart even where they agree.
                lines.append((f"D ({tr.label})", run_colour(i) + "55", 5.0, None, _take(tr, "D", channel, idx[i])))
                lines.append((f"D̂ ({tr.label})", run_colour(i), 1.6, (5, 3), _take(tr, "D_hat", channel, idx[i])))
            return lines

        chart("D", f"Lumped disturbance D (wide, pale) and its estimate D̂ (18) (dashed){d_fig}", dist, reach)
        chart("D_err", "Estimation error e_D = D̂ − D: the reaching bound (42) counts once it is 0",
              lambda: [(f"D̂ − D ({tr.label})", run_colour(i), 1.6, None,
                        _take(tr, "D_hat", channel, idx[i]) - _take(tr, "D", channel, idx[i])) for i, tr in obs], reach)

        def gain():
            lines: list[Line] = []
            for i, tr in obs:
                lines.append((f"v ({tr.label})", run_colour(i), 2.0, None, _take(tr, "v", channel, idx[i])))
                lines.append((f"|Ḋ| ({tr.label})", run_colour(i), 1.0, (3, 3),
                              _take(tr, "D_dot", channel, idx[i], np.abs)))
            return lines

        v_fig = figs("Fig. 12" if arm else "Fig. 5")
        chart("v", f"Adaptive gain v (22) against |Ḋ|: Theorem 1 needs v > |Ḋ|{v_fig}", gain, reach)
    else:
        chart("D", "Lumped disturbance D (no run uses the observer: tick NFNTSMC-ADO)",
              lambda: [("D", run_colour(0), 1.4, None, _take(traces[0], "D", channel, idx[0]))], reach)
    return t, charts


def _lyapunov_chart(chart, sc: Scenario, traces: list[Trace], channel: int, t: np.ndarray, idx: list, marks: list,
                    unit: str) -> None:
    """The Lyapunov view: each run's V = s²/2 under its lemma's envelope (the bound's colour, a dash
    per run), the time V spends above it and the axis floor, measured, in the title."""
    v_runs = [_take(tr, "s", channel, idx[i], lambda y: 0.5 * y * y) for i, tr in enumerate(traces)]
    envs = [_envelope(sc, tr, channel, t, v_runs[i]) for i, tr in enumerate(traces)]
    floor = _v_floor(v_runs)

    def lyapunov():
        lines: list[Line] = []
        for i, tr in enumerate(traces):
            lines.append((f"V = s²/2 ({tr.label})", run_colour(i), 1.6, None, _floored(v_runs[i], floor)))
            env = envs[i]
            if env is not None:
                # The bound's colour, a dash of its own per run: never mistaken for a V.
                lemma = reaching_lemma(tr.controller, sc.options.reaching_as_printed)
                lines.append((f"Lemma {lemma} envelope ({tr.label}) from t = {_fmt_t(env[0])}", ENVELOPE_COLOUR, 1.4,
                              ENVELOPE_DASHES[i % len(ENVELOPE_DASHES)], _floored(env[1], floor)))
        return lines

    trail = [(_time_above(t, v_runs[i], env[1]), tr.label) for i, (tr, env) in enumerate(zip(traces, envs))
             if env is not None]
    late = max(trail) if trail else None
    trail_words = (f"; V lies more than {ENVELOPE_SLACK:.0%} above it near s = 0 for up to {_fmt_t(late[0])} "
                   f"({late[1]}): the discrete loop, u held "
                   "over each step, is slower there than the continuous law" if late is not None and late[0] > 0.0 else "")
    floor_words = (f"; axis floored at V = {floor:.1g}, the lowest level a run ends at (the discrete loop's floor; "
                   "below it only round-off and sign changes of s)" if floor > 0.0 else "")
    chart("V", "Lyapunov view: V = s²/2 and the fixed-time envelope V̇ = −aV^p − bV^q of its lemma (40)-(41), "
          f"from when D̂ has converged{trail_words}{floor_words}",
          lyapunov, marks, log=True, unit=_log_unit(unit))


def build_plots(sc: Scenario, traces: list[Trace], channel: int = 0, buckets: int = SERIES_BUCKETS, *,
                log: frozenset[str] | set[str] = frozenset(), only: tuple[str, ...] | None = None) -> list[UplotSpec]:
    """One chart spec per signal group, for the given channel (joint).

    ``log`` holds names of :data:`LOG_TOGGLES` whose charts show |y| on a log axis; ``only``
    restricts the charts to these keys (the live view needs a few, often).
    """
    specs = []
    t, charts = _lines(sc, traces, channel, frozenset(log), only)
    for ch in charts:
        x, ys = minmax_decimate(t, [ln[4] for ln in ch.lines], buckets)
        series: list[dict] = [{"label": "t (s)"}]
        data: list[np.ndarray] = [x]
        for (label, colour, width, dash, _), y in zip(ch.lines, ys):
            series.append(_series(label, colour, width, dash))
            data.append(y)
        for label, colour, dash, t_mark in ch.marks:
            m = _marker(x, t_mark)
            if m is not None:
                series.append({**_series(label, colour, 1.2, dash), "scale": _MARK_SCALE})
                data.append(m)
        if ch.log:
            y_scale: dict = {"auto": True, "distr": 3, "log": 10}
        elif ch.y_range is not None:
            y_scale = {"auto": False, "range": ch.y_range}
        else:
            y_scale = {"auto": True}
        # The time axis is pinned to this result's span, so it never keeps a previous preset's.
        x_scale: dict = {"time": False, "auto": True}
        if t.size > 1 and t[-1] > t[0]:  # the run's span (the decimated grid ends half a bucket early)
            x_scale = {"time": False, "auto": False, "range": (float(t[0]), float(t[-1]))}
        scales = {"x": x_scale, "y": y_scale, _MARK_SCALE: {"auto": False, "range": (0.0, 1.0)}}
        y_axis: dict = {"scale": "y", "label": ch.unit}
        if ch.log:
            y_axis.update(_decades([y for y, sr in zip(data[1:], series[1:]) if sr.get("scale") != _MARK_SCALE]))
        axes = ({"scale": "x", "label": "t (s)"}, y_axis)
        # The dicts are uPlot's options, which viser's TypedDicts describe.
        specs.append(UplotSpec(ch.key, ch.title, tuple(data), cast("tuple[U.Series, ...]", tuple(series)), scales,
                               cast("tuple[U.Axis, ...]", axes)))
    return specs


class TimeSeriesPanel:
    """The uPlot charts of one tab; charts are added or hidden as the set of signals changes.

    With ``on_log`` the panel offers the log-scale toggles of :data:`LOG_TOGGLES` (read them from
    :attr:`log`); ``on_log()`` is called when one changes, to redraw the last result. With
    ``pointer`` it can point at charts (:meth:`point_at`): it is then built in the charts' tab.
    """

    def __init__(self, gui: viser.GuiApi, container: viser.GuiTabHandle, *, after: Any, aspect: float = 2.4,
                 on_log: Callable[[], None] | None = None, pointer: bool = False) -> None:
        self._gui = gui
        self._container = container  # charts are created later, from the worker thread
        self._aspect = aspect
        self._handles: dict[str, viser.GuiUplotHandle] = {}
        self.toggles: dict[str, viser.GuiCheckboxHandle] = {}
        #: The charts a tour step names, shown first under a highlighted box (lecture mode).
        self.pointed: tuple[str, ...] = ()
        if on_log is not None:
            for name, (label, _) in LOG_TOGGLES.items():
                box = gui.add_checkbox(label, False, hint=f"Show {label[4:]} on a logarithmic axis: "
                                                          "the last decades of the convergence become visible.")
                box.on_update(lambda _: on_log())
                self.toggles[name] = box
        # The charts' orders come after ``after`` (the tab's last element before the charts: its
        # caption or joint selector) and the toggles. viser's default order is one counter for the whole process,
        # so a fixed number would fall below the selector once enough tabs have been opened.
        self._base_order = max([float(after.order)] + [float(b.order) for b in self.toggles.values()]) + 2.0
        # Built in the caller's container, the charts' tab (the results panel's; the live view has none).
        self._pointer = gui.add_markdown("", visible=False, order=self._base_order - 1.0) if pointer else None

    @property
    def handles(self) -> dict[str, viser.GuiUplotHandle]:
        return self._handles

    @property
    def log(self) -> frozenset[str]:
        return frozenset(name for name, box in self.toggles.items() if box.value)

    def _order(self, key: str) -> float:
        if key in self.pointed:  # right under the pointer box, before every other chart
            return self._base_order - 1.0 + 0.01 * (1 + self.pointed.index(key))
        return self._base_order + (CHART_ORDER.index(key) if key in CHART_ORDER else len(CHART_ORDER))

    def point_at(self, keys: tuple[str, ...]) -> None:
        """Bring the charts ``keys`` (a tour step's) to the top of the tab under a highlighted box
        that names them, so a projected screen shows them without scrolling; () puts the order back."""
        self.pointed = tuple(keys)
        for key, h in self._handles.items():
            order = self._order(key)
            if h.order != order:
                h.order = order
        self._update_pointer()

    def _update_pointer(self) -> None:
        if self._pointer is None:
            return
        names = [(self._handles[k].title or k).split(" (")[0] for k in self.pointed if k in self._handles
                 and self._handles[k].visible]
        if not names:
            self._pointer.visible = False
            return
        listed = ", ".join(f"“{escape_text(n)}”" for n in names)
        self._pointer.content = (f"<div style='border-left:6px solid {POINTER_COLOUR};background:#fff4df;"
                                 f"padding:6px 10px;font-weight:600'>▼ The tour points here: {listed}</div>")
        self._pointer.visible = True

    def show(self, specs: list[UplotSpec], atomic) -> None:
        """Push the specs: existing charts get new data and series, new ones are created."""
        keys = {s.key for s in specs}
        with self._container, atomic():
            for spec in specs:
                h = self._handles.get(spec.key)
                if h is None:
                    self._handles[spec.key] = self._gui.add_uplot(
                        spec.data, spec.series, title=spec.title, scales=spec.scales, axes=spec.axes,
                        aspect=self._aspect, legend=U.Legend(show=True, live=False),
                        cursor=U.Cursor(drag=U.Cursor_Drag(x=True, y=False)),
                        padding=(14, 20, 0, 4), order=self._order(spec.key),
                    )
                    continue
                if h.series != spec.series or len(h.data) != len(spec.data):
                    h.series = spec.series
                if h.scales != spec.scales:
                    h.scales = spec.scales
                if h.axes != spec.axes:
                    h.axes = spec.axes
                h.data = spec.data
                if h.title != spec.title:
                    h.title = spec.title
                h.visible = True
            for key, h in self._handles.items():
                if key not in keys:
                    h.visible = False
            if self.pointed:
                self._update_pointer()
