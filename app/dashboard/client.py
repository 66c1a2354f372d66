"""One browser tab: its panels, its editable scenario, its simulation worker and its playback.

Everything here is built on ``client.gui`` and ``client.scene``, so two tabs explore
independently. GUI callbacks only edit the model and post a request to the worker; the worker
thread simulates and calls :meth:`ClientApp._publish`, which builds every figure first and then
hands them to viser.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping

import viser

from ftsmc.app.dashboard.model.state import EditableScenario
from ftsmc.app.dashboard.panels.explore import ExplorePanel
from ftsmc.app.dashboard.panels.files import ExportPanel
from ftsmc.app.dashboard.panels.gains import GainsPanel
from ftsmc.app.dashboard.panels.live import LivePanel
from ftsmc.app.dashboard.panels.playback import PlaybackPanel
from ftsmc.app.dashboard.panels.results import ResultsPanel
from ftsmc.app.dashboard.panels.scenario import ScenarioPanel
from ftsmc.app.dashboard.panels.tune import TunePanel, WorstPanel
from ftsmc.app.dashboard.runtime.kernel_gate import KERNEL
from ftsmc.app.dashboard.runtime.scheduling import SCHEDULING
from ftsmc.app.dashboard.runtime.worker import RunProgress, SimResult, SimWorker
from ftsmc.app.dashboard.scene.chain import ChainScene
from ftsmc.app.dashboard.scene.views import ArmScene, SceneView, VdpScene
from ftsmc.app.dashboard.tour import learn
from ftsmc.app.dashboard.tour.panel import TourPanel
from ftsmc.app.text import escape_text, plain_text
from ftsmc.core.model import ArmParams, Scenario
from ftsmc.core.names import split_joint
from ftsmc.core.plant_types import plant_type
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import ScenarioError
from ftsmc.core.trace import Trace

UPLOAD_PREFIX = "upload: "
#: The dropdown label of a scenario the server was started with (``ftsmc serve --preset FILE``).
FILE_PREFIX = "file: "
#: Uploaded presets a tab keeps in its preset list (the oldest goes first): 600 uploads of 0.93 MB
#: once took a server to 862 MB, each one kept with its entry in the list.
MAX_UPLOADS = 8
#: Seconds between sending a result's plots and its 3D scene. The first scene of a tab waits
#: longer: its first render compiles the WebGL shaders, which under software rendering stalls the
#: page for seconds if it lands together with the first plots (measured with bench/latency.py).
SCENE_DELAY = 0.4
FIRST_SCENE_DELAY = 1.2

#: Screen layouts: the standard side-by-side one, and two for a projector with one view enlarged.
LAYOUTS = ("Standard", "Lecture: 3D view large", "Lecture: plots large")
#: Panel widths in CSS pixels: standard (a 1600 px wide screen leaves the 3D view 560 px) and lecture.
CONTROLS_WIDTH, PLOTS_WIDTH = 380, 660
LECTURE_CONTROLS_WIDTH, LECTURE_PLOTS_WIDTH = 300, 700
#: Larger type for a projector: the UI's rem-based sizes follow the root font size.
LECTURE_STYLE = "<style>html { font-size: 18px; } .uplot, .u-legend { font-size: 14px; }</style>"


class ClientApp:
    """The dashboard of one connected browser tab."""

    def __init__(self, client: viser.ClientHandle, preset: str, files: Mapping[str, Scenario] | None = None) -> None:
        self.client = client
        self.gui = client.gui
        self._lock = threading.RLock()  # model edits, revision numbers and rebuilds
        self._publish_lock = threading.Lock()
        self._applying = 0
        self._rev = 0
        self._closed = False
        #: The server's own scenario files (``serve --preset FILE``), offered like presets.
        self.files: dict[str, Scenario] = dict(files or {})
        self.model = EditableScenario.from_scenario(self.files[preset] if preset in self.files else load_preset(preset))
        self.preset_label = preset
        self.uploaded: OrderedDict[str, Scenario] = OrderedDict()  # oldest first, at most MAX_UPLOADS
        self.channel = 0
        self.last: SimResult | None = None
        self.requests = 0  # simulations asked of the worker (tests count these)
        self.published = 0
        self.shown_rev = 0  # revision whose 3D scene and Learn text are shown
        self._scene: SceneView | None = None
        self._camera_set = False
        self._camera_lanes = 0
        self._told_waiting = False  # the status line said the kernel was being prepared
        self._lanes = 1
        self._ready = threading.Event()  # results wait for the widgets they are drawn into
        self.worker = SimWorker(self._publish, self._progress, self._worker_error,
                                name=f"ftsmc-worker-{client.client_id}")
        # The first simulation runs while the GUI is being built (the kernel releases the GIL).
        first = self.model.to_scenario(for_ui=True)
        self._rev = 1
        self.requests = 1
        self.worker.request(self._rev, first)
        self._build_layout(preset)
        self._apply(self.model, preset, simulate=False)
        self.results.show_bounds(first)
        self.show_waiting()
        self._ready.set()

    # -- layout -----------------------------------------------------------------------------

    def _build_layout(self, preset: str) -> None:
        # The plot panel first: its first plotly element ships plotly.js (3 MB), which the browser
        # then parses while the rest of the GUI is still being built. Both panels are placed first
        # (see _build_plots).
        self.gui.main_panel.dock_left()
        self.gui.main_panel.set_width(CONTROLS_WIDTH)
        self._build_plots()
        self._build_controls(preset)

    def _build_controls(self, preset: str) -> None:
        gui = self.gui
        self.layout = gui.add_dropdown(
            "Screen", LAYOUTS, initial_value=LAYOUTS[0],
            hint="Standard: controls, 3D view and plots side by side (wide screens). For a projector "
                 "(1280×720, 1024×768): larger type, narrower controls and one view enlarged at a time.")
        self.layout.on_update(lambda _: self.set_layout(self.layout.value))
        self._layout_style = gui.add_html("", visible=False)
        self._tour_charts: tuple[str, ...] = ()  # what the tour's current step names (point_at)
        self.status = gui.add_markdown("Starting…")
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.playback_panel = PlaybackPanel(gui, self)
        self.playback = self.playback_panel.clock  # also runs the deferred scene updates
        tabs = gui.add_tab_group()
        self.scenario_tab = tabs.add_tab("Scenario", viser.Icon.ADJUSTMENTS)
        self.gains_tab = tabs.add_tab("Gains", viser.Icon.ADJUSTMENTS_HORIZONTAL)
        self.files_tab = tabs.add_tab("Files", viser.Icon.FILES)
        self.live_tab = tabs.add_tab("Live", viser.Icon.ACTIVITY)
        # The tour sits in the left panel, so a step's text is read beside the plots it names.
        self.tour_tab = tabs.add_tab("Tour", viser.Icon.SCHOOL)
        with self.scenario_tab:
            options = list(preset_names()) + list(self.files)
            self.scenario_panel = ScenarioPanel(gui, self, options, preset)
        self.gains_panel = GainsPanel(gui, self._gain_moved)
        with self.files_tab:
            self.export_panel = ExportPanel(gui, self.client, self)
        with self.live_tab:
            self.live = LivePanel(gui, self.client, self, self.live_plots_tab)
        with self.tour_tab:
            self.tour = TourPanel(gui, self)

    def set_layout(self, name: str) -> None:
        """Apply one of :data:`LAYOUTS` to this tab: panel widths, collapsed panels and type size."""
        main, plots = self.gui.main_panel, self.plots
        if name == LAYOUTS[1]:  # the 3D view large: narrow controls, plots collapsed to a rail
            main.expand()
            main.set_width(LECTURE_CONTROLS_WIDTH)
            plots.minimize()
        elif name == LAYOUTS[2]:  # the plots large: narrow controls, the 3D view gives way
            main.expand()
            main.set_width(LECTURE_CONTROLS_WIDTH)
            plots.expand()
            plots.set_width(LECTURE_PLOTS_WIDTH)
        else:
            main.expand()
            main.set_width(CONTROLS_WIDTH)
            plots.expand()
            plots.set_width(PLOTS_WIDTH)
        lecture = name != LAYOUTS[0]
        self._layout_style.content = LECTURE_STYLE if lecture else ""
        self._layout_style.visible = lecture
        self.results.series.point_at(self._tour_charts if lecture else ())

    def _build_plots(self) -> None:
        gui = self.gui
        self.plots = gui.add_panel()
        # Placed before it holds anything: docking a panel that already shows plots re-mounts
        # them in the browser, and viser's unmount purges a plot whose Plotly.react is still
        # finishing, which throws "reading '_redrawFromAutoMarginCount'" (issue 14, item 17).
        self.plots.dock_right()
        self.plots.set_width(PLOTS_WIDTH)
        self.results = ResultsPanel(gui, self.plots, self.model.base, self._joint_chosen, self._redraw_series)
        self.live_plots_tab = self.plots.add_tab("Live charts", viser.Icon.ACTIVITY)
        self.explore_tab = self.plots.add_tab("Explore", viser.Icon.MAP)
        with self.explore_tab:
            self.explore = ExplorePanel(gui, self, self.client.scene)
            self.tune = TunePanel(gui, self)
            self.worst = WorstPanel(gui, self)

    # -- editing ----------------------------------------------------------------------------

    @contextlib.contextmanager
    def suppressed(self) -> Iterator[None]:
        """Widget values set inside this block do not start simulations (a preset sets dozens)."""
        with self._lock:
            self._applying += 1
            try:
                yield
            finally:
                self._applying -= 1

    @property
    def applying(self) -> bool:
        return self._applying > 0

    def edit(self, mutate: Callable[[], None], undo: Callable[[], None],
             revert: Callable[[], None] | None = None) -> bool:
        """Apply a change to the model and simulate; an invalid result is undone and explained."""
        if self.applying or self._closed:  # callbacks still queued when the tab went away do nothing
            return False
        with self._lock:
            mutate()
            try:
                sc = self.model.to_scenario(for_ui=True)
            except ScenarioError as exc:
                undo()
                self.warn(f"Not applied: {exc}")
                if revert is not None:
                    with self.suppressed():
                        revert()
                return False
            self._request(sc)
            self.live.scenario_changed(sc)
        self.warn("")
        return True

    def warn(self, message: str) -> None:
        w = self.scenario_panel.warning
        w.content = f"<span style='color:#cf222e'>⚠ {escape_text(message)}</span>" if message else ""
        w.visible = bool(message)

    def _gain_moved(self, name: str, channel: int, value: float) -> None:
        old = self.model.gains[name][channel]
        if value == old:  # a preset or a revert set the slider to the model's value: no edit
            return
        self.edit(lambda: self.model.set_gain(name, channel, value), lambda: self.model.set_gain(name, channel, old))
        self.explore.gains_changed()

    def load_gains(self, values: dict[str, float]) -> bool:
        """Set gains by --set name (``alpha2``: every joint; ``alpha4[1]``: one) and simulate (a map's cell)."""
        old = {k: list(v) for k, v in self.model.gains.items()}

        def mutate() -> None:
            for name, v in values.items():
                g, j = split_joint(name)
                for c in ([j] if j is not None else range(self.model.channels)):
                    self.model.set_gain(g, c, v)

        def undo() -> None:
            for g, vs in old.items():
                for c, v in enumerate(vs):
                    self.model.set_gain(g, c, v)

        ok = self.edit(mutate, undo)
        if ok:
            with self.suppressed():
                self.gains_panel.set_values(self.model.gains)
        self.explore.gains_changed()
        return ok

    def _request(self, sc: Scenario) -> None:
        with self._lock:
            self._rev += 1
            self.requests += 1
            self.worker.request(self._rev, sc)
        self.results.show_bounds(sc)

    def select_preset(self, label: str) -> None:
        """Show preset (or upload) ``label``; called with the newest pick only, one at a time.

        Waits for a preset, upload or tour step being shown (it used to drop the pick instead)."""
        if self._closed:
            return
        with self._lock:
            if label == self.preset_label:
                return  # this tab's own dropdown write-back, or a pick superseded and re-picked
            sc = self.uploaded.get(label) or self.files.get(label)
            if sc is None:
                if label not in preset_names():
                    return  # an upload dropped from the list meanwhile
                sc = load_preset(label)
            self._apply(EditableScenario.from_scenario(sc), label, picked=True)

    def apply_uploaded(self, sc: Scenario, filename: str) -> None:
        label = UPLOAD_PREFIX + sc.name
        with self._lock:
            self.uploaded[label] = sc
            self.uploaded.move_to_end(label)
            while len(self.uploaded) > MAX_UPLOADS:
                self.uploaded.popitem(last=False)
            opts = list(preset_names()) + list(self.files) + list(self.uploaded)
            if list(self.scenario_panel.preset.options) != opts:
                with self.suppressed():  # a dropped label that was shown makes viser pick another
                    self.scenario_panel.preset.options = opts
            self._apply(EditableScenario.from_scenario(sc), label)
        self.notify("Preset loaded", f"{filename}: {sc.title or sc.name}")

    def show_scenario(self, sc: Scenario, label: str) -> None:
        """Load a whole scenario as a preset would (the tour's steps)."""
        self._apply(EditableScenario.from_scenario(sc), label)

    def point_at(self, charts: tuple[str, ...]) -> None:
        """The Time series charts the tour's current step names: in a lecture layout they move to the
        top of the tab under a highlighted box, so the projected screen shows them without scrolling."""
        self._tour_charts = tuple(charts)
        lecture = str(self.layout.value) != LAYOUTS[0]
        self.results.series.point_at(self._tour_charts if lecture else ())

    def _apply(self, m: EditableScenario, label: str, simulate: bool = True, picked: bool = False) -> None:
        """Show a whole new scenario: every widget is set with callbacks suppressed, then one simulation.

        ``picked``: ``label`` comes from this tab's own dropdown (see ``ScenarioPanel.show``)."""
        with self._lock, self.suppressed():
            self.model = m
            self.preset_label = label
            with self.scenario_tab:
                self.scenario_panel.show(m, label, picked=picked)
            if self.gains_panel.channels != m.channels:
                with self.gains_tab:
                    self.gains_panel.build(m.gains, m.channels)
            else:
                self.gains_panel.set_values(m.gains)
            self.channel = 0
            self.results.show_joints(m.channels)
            self._ensure_scene(m.base)
            self.explore.scenario_replaced()
            self.tune.scenario_replaced()
            self.worst.scenario_replaced()
            self.warn("")
            if simulate:
                sc = m.to_scenario(for_ui=True)
                self._request(sc)
                self.live.scenario_replaced(sc)
            if not KERNEL.ready:  # no result will bring this scenario's Learn text for a while
                self.results.show_learn(learn.learn_markdown(m.base, 0))

    def show_waiting(self) -> None:
        """While the kernel is being prepared: say so in the status line, with the time so far
        (the server calls this every second until the gate opens, and once after)."""
        with self._publish_lock:  # never over the status line of a result being drawn
            if self._closed or self.published:
                return
            if KERNEL.ready:  # the first result is on its way: the preparing line gives way
                if self._told_waiting:
                    self.status.content = "Simulating…"
                return
            self._told_waiting = True
            text = KERNEL.describe()
            if self.status.content != text:
                self.status.content = text

    # -- results ----------------------------------------------------------------------------

    def _ensure_scene(self, sc: Scenario) -> None:
        kind = sc.plant.kind
        if self._scene is not None and self._scene.kind == kind:
            return
        if self._scene is not None:
            self._scene.remove()
        # Shadows cost a render pass per frame and teach nothing here.
        self.client.scene.configure_default_lights(enabled=True, cast_shadow=False)
        t = plant_type(kind)
        if kind == "arm":
            params = sc.plant.params if isinstance(sc.plant.params, ArmParams) else ArmParams()
            self._scene = ArmScene(self.client.scene, params)
        elif t.chain is not None:
            self._scene = ChainScene(self.client.scene, t, sc.plant.params)
        elif t.builtin:
            self._scene = VdpScene(self.client.scene, on_pick=self.start_from)
        else:
            # a plug-in without a drawing: the Lyapunov valley of the channel the phase plane shows
            c = min(self.channel, t.channels - 1)
            names = (f"ξ1 ({t.coordinates[c]})", f"ξ2 ({t.coordinates[c]}̇)")
            self._scene = VdpScene(self.client.scene, on_pick=self.start_from if t.channels == 1 else None,
                                   kind=kind, channel=c, axis_names=names)
        self._scene.prepare(sc)
        self._camera_set = False

    def current_scenario(self) -> Scenario:
        with self._lock:
            return self.model.to_scenario()

    def current_traces(self) -> tuple[Scenario, list[Trace]] | None:
        last = self.last
        return None if last is None else (last.scenario, last.traces)

    def _progress(self, p: RunProgress) -> None:
        if not self._ready.is_set():
            return  # the first simulation starts before the progress bar exists
        if p.slow and not p.finished:
            self.progress.visible = True
            self.progress.value = 100.0 * p.done / max(p.total, 1)  # type: ignore[misc]  # viser's value setter, which mypy misses
            self.status.content = f"Simulating… {p.done} of {p.total} runs done"
        elif p.finished and self.progress.visible:
            self.progress.visible = False

    def _worker_error(self, rev: int, message: str) -> None:
        self.notify("Simulation failed", message, error=True)

    def _publish(self, res: SimResult, *, rev_check: bool = True) -> None:
        """Draw a result into every plot (the worker thread calls this)."""
        if self._closed or not self._ready.wait(30.0):
            return
        with SCHEDULING.drawing(), self._publish_lock:
            if rev_check and self.worker.is_stale(res.rev):
                return
            sc, traces = res.scenario, res.traces
            c = min(self.channel, sc.channels - 1)
            t0 = time.perf_counter()
            stale = (lambda: self.worker.is_stale(res.rev)) if rev_check else (lambda: False)
            if not self.results.draw(sc, traces, c, res.rev, self.client.atomic, self.client.flush, stale):
                return  # a newer result follows: its simulation starts now, not after these plots
            text = learn.learn_markdown(sc, c)
            # The 3D scene and the long Learn text follow a moment later: rebuilding the scene is
            # the browser's most expensive step (software WebGL above all), and the plots should
            # not wait for it or for a page of markdown.
            delay = SCENE_DELAY if self.shown_rev else FIRST_SCENE_DELAY
            self.playback.defer(lambda: self._show_later(sc, traces, text, res.rev), delay)
            self.last = res
            self.published += 1
            build = time.perf_counter() - t0
            diverged = sum(not tr.ok for tr in traces)
            warn = f" · <span style='color:#cf222e'>{diverged} diverged</span>" if diverged else ""
            self.status.content = (f"**{escape_text(sc.name)}** · {len(traces)} run{'s' * (len(traces) != 1)} · "
                                   f"simulated in {res.seconds:.2f} s, drawn in {build:.2f} s{warn}")

    def _show_later(self, sc: Scenario, traces: list[Trace], text: str, rev: int) -> None:
        SCHEDULING.after_builds()
        self.results.show_learn(text)
        self._show_scene(sc, traces)
        self.shown_rev = rev

    def _show_scene(self, sc: Scenario, traces: list[Trace]) -> None:
        # Under the lock a preset or tour step replaces the scene with, so that the traces of one
        # plant never reach another plant's scene, nor a removed scene's nodes come back.
        with self._lock:
            scene = self._scene
            if scene is None or not traces or sc.plant.kind != scene.kind or self._closed:
                return  # a newer scenario of another plant replaced the scene meanwhile
            if self.live.active:
                return  # live mode owns the 3D view
            scene.set_traces(sc, traces)
            self._lanes = len(traces)
            self._try_camera()
        self.playback_panel.set_duration(float(max(tr.t[-1] for tr in traces)))

    def _try_camera(self) -> None:
        """Frame the scene: on the first result, and again when the number of runs (lanes) changes."""
        if self._scene is None or (self._camera_set and self._camera_lanes == self._lanes):
            return
        pos, look = self._scene.camera_pose(self._lanes)
        try:
            self.client.camera.up_direction = (0.0, 0.0, 1.0)
            self.client.camera.position = pos
            self.client.camera.look_at = look
        except AssertionError:  # viser asserts until the first camera message has arrived
            return
        self._camera_set = True
        self._camera_lanes = self._lanes

    def _joint_chosen(self, value: str) -> None:
        if self.applying:
            return
        c = int(value) - 1
        if c == self.channel:
            return
        self.channel = c
        with self.suppressed():
            self.results.show_joints(self.model.channels, value)
        if self.last is not None:
            self.results.joint_changed()
            self._publish(self.last, rev_check=False)

    def start_from(self, x0: tuple[float, ...]) -> None:
        """A click on the 3D valley: the runs start from the clicked state (rounded to 3 digits)."""
        m = self.model
        if m.channels != 1:
            return
        new = tuple(float(f"{v:.3g}") for v in x0)
        old = m.x0s[0]
        if self.edit(lambda: m.set_primary_x0(new), lambda: m.set_primary_x0(old)):
            with self.suppressed():
                self.scenario_panel.show_x0(m)

    def _redraw_series(self) -> None:
        """A log toggle changed: redraw the time series of the last result (no new simulation)."""
        last = self.last
        if last is None or self._closed:
            return
        with SCHEDULING.drawing(), self._publish_lock:
            sc, traces = last.scenario, last.traces
            c = min(self.channel, sc.channels - 1)
            self.results.draw_series(sc, traces, c, self.client.atomic)

    # -- playback (the panel's clock calls these) ----------------------------------------------

    def busy(self) -> bool:
        return not self.worker.idle()

    def draw_frame(self, t: float) -> bool:
        if self._scene is None or self._closed or self.live.active:
            return False
        self._scene.show(t)
        return True

    # -- live mode --------------------------------------------------------------------------

    def live_scenario(self) -> Scenario:
        with self._lock:
            return self.model.to_scenario(for_ui=True)

    @contextlib.contextmanager
    def live_scene(self, kind: str) -> Iterator[SceneView | None]:
        """The 3D scene if it shows plant ``kind``, held so that a preset cannot replace it mid-frame."""
        with self._lock:
            yield self._scene if (self._scene is not None and self._scene.kind == kind and not self._closed) else None

    def live_changed(self, on: bool) -> None:
        """Live mode took over the 3D view (on) or gave it back: then show the last result again."""
        if on:
            self.playback_panel.pause()
            return
        last = self.last
        if last is not None:
            self.playback.defer(lambda: self._show_scene(last.scenario, last.traces), 0.0)

    # -- misc -------------------------------------------------------------------------------

    def download(self, name: str, data: bytes) -> None:
        self.client.send_file_download(name, data, save_immediately=True)

    def notify(self, title: str, body: str, error: bool = False) -> None:
        self.client.add_notification(plain_text(title), plain_text(body), color="red" if error else "green",
                                     auto_close_seconds=None if error else 4.0)

    def close(self) -> None:
        self._closed = True
        self.explore.close()
        self.tune.close()
        self.worst.close()
        self.live.close()
        self.worker.close()
        self.playback_panel.close()
