"""The Explore tab: a gain map of the tab's scenario (heatmap and 3D height field), per tab.

Two gains (per joint on the arm), their ranges (defaults around the current values), a metric
and a resolution; *Draw map* runs :func:`ftsmc.core.gainmap.run_map` on a thread of the tab's own
(threads over the kernel, or the Dask cluster named by ``FTSMC_DASK_SCHEDULER``), with a
progress bar and *Cancel*. A newer map, *Cancel* and closing the tab stop the running one within
the batch engine's cancel latency. A drawn map brings the camera to the height field (framed
for the browser's view); a first click on a bar names its cell, a second loads that cell's gains
into the scenario (the sliders move) and simulates them; a sphere over the field marks the
current gains and follows the sliders.

A map is drawn twice: first from its coarse cells (every other row and column, about a quarter:
:func:`ftsmc.core.gainmap.run_map_refined`), each other cell showing its nearest coarse neighbour,
then refined in place with every cell its own; the coarse map is the heatmap alone, the 3D field
follows the refined one. With *Follow the gains* on, moving a gain that is not
one of the map's axes redraws the map of the new gains, and the stale map is cancelled (as a
newer map always cancels the running one); moving an axis gain only moves the sphere.
"""

from __future__ import annotations

import math
import os
import threading
import time
from typing import TYPE_CHECKING, Any

import plotly.graph_objects as go
import viser

from ftsmc.app.dashboard.model.ranges import range_of
from ftsmc.app.dashboard.panels.jobs import JobPanel
from ftsmc.app.dashboard.runtime.fairshare import FAIR_SHARE
from ftsmc.app.dashboard.scene.heightfield import HeightField, axis_coordinate, build_field
from ftsmc.app.gainmap import LEVEL_PAIRS, METRIC_LABELS, cell_categories, map_figure
from ftsmc.app.text import escape_text
from ftsmc.core.batch import METRIC_NAMES
from ftsmc.core.bounds import has_theorem2_bounds
from ftsmc.core.dask import dask_client
from ftsmc.core.gainmap import MAX_AXIS_POINTS, Axis, MapResult, run_map_refined
from ftsmc.core.model import gain_names
from ftsmc.core.names import split_joint
from ftsmc.core.scenario import ScenarioError
from ftsmc.core.tune import metric_unit

if TYPE_CHECKING:
    from ftsmc.app.dashboard.client import ClientApp

#: Steps one map of the dashboard may take (about a minute of both cores of this machine).
MAP_STEPS = 100_000_000
#: The resolution slider's range (cells per axis).
MIN_CELLS, MAX_CELLS, DEFAULT_CELLS = 4, 40, 12
#: Seconds between two progress-bar updates.
PROGRESS_EVERY = 0.1
SCHEDULER_ENV = "FTSMC_DASK_SCHEDULER"
#: Seconds between sending the heatmap and the 3D field (the heatmap is drawn meanwhile).
FIELD_AFTER = 0.15

_client_lock = threading.Lock()
_clients: dict[str, Any] = {}


def shared_scheduler() -> Any:
    """The Dask client of ``$FTSMC_DASK_SCHEDULER`` (one per process), or None for local threads."""
    address = os.environ.get(SCHEDULER_ENV, "").strip()
    if not address:
        return None
    with _client_lock:
        if address not in _clients:
            _clients[address] = dask_client(address)
        return _clients[address]


def axis_names(channels: int) -> list[str]:
    """Gain names a map axis can take: each gain, and on the arm each gain of one joint."""
    names = list(gain_names())  # the plug-in laws' gains too
    if channels > 1:
        names += [f"{g}[{c}]" for g in gain_names() for c in range(channels)]
    return names


def default_range(name: str, value: float) -> tuple[float, float]:
    """Around ``value``: a third of it to three times it, inside the slider's valid range."""
    r = range_of(split_joint(name)[0]).widened(value)
    lo, hi = max(r.lo, value / 3.0), min(r.hi, value * 3.0)
    if not lo < hi:
        lo, hi = r.lo, r.hi
    return float(round(lo, 6)), float(round(hi, 6))


class ExplorePanel(JobPanel):
    """The controls, the heatmap and the 3D field of one tab's map."""

    def __init__(self, gui: viser.GuiApi, app: ClientApp, scene: viser.SceneApi) -> None:
        self._gui = gui
        self._app = app
        self._init_job()
        self.result: MapResult | None = None
        self.maps_started = 0
        self.maps_done = 0
        self.maps_cancelled = 0
        #: the gains of the newest map's scenario and its axes' names (what *Follow* compares with)
        self._mapped: tuple[dict[str, tuple[float, ...]], tuple[str, str]] | None = None
        channels = app.model.channels
        gui.add_markdown("Map a metric over two gains of this scenario. Click a bar of the 3D height field to "
                         "name its cell, click it again to load its gains; the orange sphere marks the current gains.")
        self.run = gui.add_dropdown("Run", [r.label for r in app.model.base.runs],
                                    hint="The run simulated in every cell.")
        names = axis_names(channels)
        self.x_name = gui.add_dropdown("x gain", names, initial_value="alpha2", hint="name[j]: one joint only (0-based)")
        self.x_lo = gui.add_number("x from", 0.5, step=1e-4)
        self.x_hi = gui.add_number("x to", 4.0, step=1e-4)
        self.x_log = gui.add_checkbox("x log scale", False)
        self.y_name = gui.add_dropdown("y gain", names, initial_value="beta2")
        self.y_lo = gui.add_number("y from", 0.5, step=1e-4)
        self.y_hi = gui.add_number("y to", 4.0, step=1e-4)
        self.y_log = gui.add_checkbox("y log scale", False)
        self.metric = gui.add_dropdown("Metric", list(METRIC_NAMES), initial_value="settling_time",
                                       hint="; ".join(f"{k}: {v}" for k, v in METRIC_LABELS.items()))
        self.cells = gui.add_slider("cells per axis", min=MIN_CELLS, max=MAX_CELLS, step=1, initial_value=DEFAULT_CELLS)
        self.draw = self._add_job_controls(gui, "Draw map", viser.Icon.MAP, "Cancel")
        self.follow = gui.add_checkbox("Follow the gains", False,
                                       hint="Redraw the map when a gain that is not an axis moves (the stale map is "
                                            "cancelled).")
        self.plot = gui.add_plotly(go.Figure(), aspect=0.9)
        self.show3d = gui.add_checkbox("Height field in 3D", True)
        self.look = gui.add_button("Look at the 3D map", icon=viser.Icon.EYE)
        self.back = gui.add_button("Back to the plant", icon=viser.Icon.ARROW_BACK)
        self.field = HeightField(scene, self._cell_clicked, self.describe_cell)
        #: the camera pose last used for the map (position, target)
        self.field_pose: tuple | None = None
        self._reset_ranges()
        self.x_name.on_update(lambda _: self._reset_ranges("x"))
        self.y_name.on_update(lambda _: self._reset_ranges("y"))
        self.metric.on_update(lambda _: self._redraw())
        self.show3d.on_update(lambda _: self.field.set_visible(bool(self.show3d.value)))
        self.look.on_click(lambda _: self.look_at_field())
        self.back.on_click(lambda _: self.look_at_plant())

    # -- inputs -----------------------------------------------------------------------------

    def _current(self, name: str) -> float:
        g, j = split_joint(name)
        return float(self._app.model.gains[g][j or 0])

    def _reset_ranges(self, which: str = "xy") -> None:
        for ax in which:
            name = (self.x_name if ax == "x" else self.y_name).value
            lo, hi = default_range(name, self._current(name))
            (self.x_lo if ax == "x" else self.y_lo).value = lo  # type: ignore[misc]  # viser's value setter, which mypy misses
            (self.x_hi if ax == "x" else self.y_hi).value = hi  # type: ignore[misc]  # viser's value setter, which mypy misses

    def axes(self) -> tuple[Axis, Axis]:
        """The two axes as the widgets say; ScenarioError on a bad range."""
        n = int(self.cells.value)
        out = []
        for flag, name, lo, hi, log in (("x", self.x_name, self.x_lo, self.x_hi, self.x_log),
                                        ("y", self.y_name, self.y_lo, self.y_hi, self.y_log)):
            a, b = float(lo.value), float(hi.value)
            if not a < b:
                raise ScenarioError(f"{flag}: from {a:g} to {b:g}; expected from < to")
            if log.value and a <= 0:
                raise ScenarioError(f"{flag}: a log scale needs from > 0")
            if not 2 <= n <= MAX_AXIS_POINTS:
                raise ScenarioError(f"cells: {n}; expected 2 to {MAX_AXIS_POINTS}")
            out.append(Axis(str(name.value), a, b, n, bool(log.value)))
        return out[0], out[1]

    # -- the map job ------------------------------------------------------------------------

    def start(self, follow: bool = False) -> None:
        """Draw a map of the current scenario; a running one is cancelled first. ``follow``: started
        because a gain moved (the camera stays where the user has it)."""
        if self._closed:
            return
        try:
            x, y = self.axes()
            sc = self._app.current_scenario()
        except ScenarioError as exc:
            self._say(f"Not started: {exc}", error=True)
            return
        labels = [r.label for r in sc.runs]
        run = labels.index(self.run.value) if self.run.value in labels else 0
        job, cancel = self._begin()
        self.maps_started += 1
        self._mapped = ({k: tuple(v) for k, v in sc.gains.items()}, (x.name, y.name))
        self._say(f"Mapping {x.n} × {y.n} cells of {escape_text(sc.runs[run].label)}…")
        self._launch(self._work, (job, sc, x, y, run, cancel, follow), f"ftsmc-map-{self._app.client.client_id}")

    def _off_axis_moved(self) -> bool:
        """Whether a gain that is not an axis of the newest map differs from that map's scenario."""
        if self._mapped is None:
            return False
        gains, axes = self._mapped
        on_axis: set[tuple[str, int]] = set()
        for name in axes:
            g, j = split_joint(name)
            on_axis.update((g, c) for c in ([j] if j is not None else range(len(gains.get(g, ())))))
        now = self._app.model.gains
        return any(now[g][c] != v for g, vs in gains.items() for c, v in enumerate(vs) if (g, c) not in on_axis)

    def _show(self, job: int, cancel: threading.Event, res: MapResult, look: bool, field: bool = True) -> bool:
        """Draw ``res`` (a coarse or the refined map) unless its job was cancelled or superseded;
        the 3D height field too unless ``field`` is False."""
        if cancel.is_set() or not self._is_current(job):
            return False
        self.result = res
        self._redraw(with_field=field)
        if look:
            self.look_at_field()
        return True

    def _work(self, job, sc, x, y, run, cancel: threading.Event, follow: bool = False) -> None:
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.monotonic()
            if now - last[0] >= PROGRESS_EVERY or done == total:
                last[0] = now
                if not cancel.is_set():
                    self.progress.value = 100.0 * done / max(total, 1)

        # Locally each kernel chunk holds a slot of the tabs' fair share of the cores, so that a
        # map does not take them from the other tabs' slider edits.
        # The coarse map is the heatmap alone: the browser's first drawing of a 3D field holds its
        # main thread for about 3 s (SwiftShader here), and the refined heatmap, already sent,
        # waited behind it (bench/explore.py: the first 20x20 map finished after 5.3 s, the next
        # ones after 2.4 s; with the field hidden the first one too after 2.4 s).
        def coarse(res: MapResult) -> None:
            self._show(job, cancel, res, look=False, field=False)
            if not cancel.is_set() and self._is_current(job):
                self._say(f"Coarse map drawn; refining {x.n} × {y.n} cells…")

        res = self._outcome(job, cancel, lambda: run_map_refined(
            sc, x, y, run=run, on_coarse=coarse, progress=progress, cancel=cancel.is_set, max_steps=MAP_STEPS,
            scheduler=shared_scheduler(), share=FAIR_SHARE, owner=self,
        ), cancelled="Map cancelled.", refused="Not drawn", counter="maps_cancelled")
        if res is None or not self._show(job, cancel, res, look=not follow):
            return
        b = res.batch
        diverged = res.report()["diverged"]  # counted as ftsmc map --json counts
        self._finish(f"{x.n * y.n} cells, {b.steps:,} steps in {b.elapsed:.1f} s ({escape_text(b.scheduler)})"
                     + (f" · {diverged} diverged" if diverged else ""))
        self.maps_done += 1

    def close(self) -> None:
        """The tab closed: stop the running map and give up its share of the cores."""
        super().close()
        FAIR_SHARE.forget(self)

    # -- drawing ----------------------------------------------------------------------------

    def _redraw(self, with_field: bool = True) -> None:
        res = self.result
        if res is None or self._closed:
            return
        metric = str(self.metric.value)
        controller = res.batch.base.runs[res.batch.run_indices[0]].controller
        if metric.startswith("bound_") and not has_theorem2_bounds(controller):
            self._say(f"Theorem 2 gives no bound for {controller}: choose another metric or run.", error=True)
            return
        self.plot.figure = map_figure(res, metric, height=560)
        if not with_field:
            return  # the field (and its marker) stay the last map's until the refined one comes
        # The heatmap first, on its own: the browser's first drawing of the 3D field takes seconds
        # of its main thread (measured in docs/dashboard.md), and must not hold the heatmap back.
        self._app.client.flush()
        time.sleep(FIELD_AFTER)
        over = None
        if metric in LEVEL_PAIRS:
            measured, bound = LEVEL_PAIRS[metric]
            over = (res.batch.value(measured, 0) - res.batch.value(bound, 0)).max(axis=1).reshape(res.shape) > 0
        field = build_field(res.grid(metric), cell_categories(res, metric), over)
        self.field.show(field, res.x.name, res.y.name, f"{metric} ({res.batch.runs[0]})",
                        res.x.values, res.y.values, metric_unit(metric, res.batch.base.plant.kind))
        self.field.set_visible(bool(self.show3d.value))
        self.gains_changed()

    def gains_changed(self) -> None:
        """Move the marker to the current gains (a slider moved, a cell was loaded); with *Follow*
        on, a moved gain that is not an axis redraws the map (cancelling the stale one)."""
        if self.follow.value and not self._closed and self._off_axis_moved():
            self.start(follow=True)
        res = self.result
        if res is None or self._closed:
            return
        try:
            gx, gy = self._current(res.x.name), self._current(res.y.name)
        except (KeyError, IndexError, TypeError):
            self.field.move_marker(None, None)
            return
        self.field.move_marker(axis_coordinate(gx, res.x.lo, res.x.hi, res.x.n, res.x.log),
                               axis_coordinate(gy, res.y.lo, res.y.hi, res.y.n, res.y.log))

    def describe_cell(self, ix: int, iy: int) -> str:
        """Cell (ix, iy) named: its two gains and the metric's value (or why it has none)."""
        res = self.result
        if res is None:
            return ""
        metric = str(self.metric.value)
        z = float(res.grid(metric)[iy, ix])
        status = str(res.cell_status()[iy, ix])
        unit = metric_unit(metric, res.batch.base.plant.kind)
        value = f"{metric} = {z:.4g}{' ' + unit if unit else ''}" if math.isfinite(z) else \
            f"{metric}: {'none' if status == 'ok' else status}"
        return (f"{res.x.name} = {res.x.values[ix]:.4g}, {res.y.name} = {res.y.values[iy]:.4g}\n{value}"
                "\n(click again to load)")

    def _cell_clicked(self, ix: int, iy: int) -> None:
        res = self.result
        if res is None or self._closed:
            return
        values = {res.x.name: float(res.x.values[ix]), res.y.name: float(res.y.values[iy])}
        self._app.load_gains(values)
        self._say(f"Loaded cell ({ix + 1}, {iy + 1}): " + ", ".join(f"{k} = {v:.4g}" for k, v in values.items()))

    def look_at_field(self) -> None:
        """The camera on the map (after a map is drawn, and on *Look at the 3D map*)."""
        if self.field.field is None:
            return
        try:  # the browser's view: its shape decides how close the camera may come
            aspect, fov = float(self._app.client.camera.aspect), float(self._app.client.camera.fov)
        except AssertionError:
            aspect, fov = 1.0, 0.9
        self.field_pose = self.field.camera_pose(aspect, fov)
        self._set_camera(*self.field_pose)

    def look_at_plant(self) -> None:
        """The camera back on the plant's scene, framed as the tab frames it."""
        scene = getattr(self._app, "_scene", None)
        if scene is not None:
            self._set_camera(*scene.camera_pose(max(getattr(self._app, "_lanes", 1), 1)))

    def _set_camera(self, pos, look) -> None:
        cam = self._app.client.camera
        try:
            cam.up_direction = (0.0, 0.0, 1.0)
            cam.position = pos
            cam.look_at = look
        except AssertionError:  # viser asserts until the first camera message has arrived
            pass

    def scenario_replaced(self) -> None:
        """A new preset: its runs and joints; the old map no longer describes it."""
        self.cancel()
        labels = [r.label for r in self._app.model.base.runs]
        if list(self.run.options) != labels:
            self.run.options = labels
        names = axis_names(self._app.model.channels)
        for d, default in ((self.x_name, "alpha2"), (self.y_name, "beta2")):
            if list(d.options) != names:
                d.options = names
                d.value = default  # type: ignore[misc]  # viser's value setter, which mypy misses
        if self.result is not None:
            self.look_at_plant()
        self.result = None
        self._mapped = None
        self.field.set_visible(False)
        self.plot.figure = go.Figure()
        self._reset_ranges()
        self._say("")

