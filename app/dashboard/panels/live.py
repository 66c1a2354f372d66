"""The Live tab: the switch, pause / resume / reset, kick, load, noise, the desired trajectory, export
of the last N seconds, and the rolling charts and 3D view fed by a :class:`LiveEngine`.

The engine's pacing thread calls :meth:`LivePanel._on_frame` about 30 times a second; the panel
poses the 3D scene on every second frame (a few quaternions and a short trail), and on every third
frame redraws the rolling charts (min/max-decimated to 200 points per line, through the
same :func:`~ftsmc.app.dashboard.panels.timeseries.build_plots` as the batch charts) and the status
line. Controls only post commands to the engine, which applies them between two chunks.
"""

from __future__ import annotations

import math
import threading
import time
import traceback
from contextlib import AbstractContextManager
from dataclasses import replace
from typing import Protocol

import numpy as np
import viser

from ftsmc.app.dashboard.panels.timeseries import TimeSeriesPanel, build_plots
from ftsmc.app.dashboard.runtime.latest import LatestWins
from ftsmc.app.dashboard.runtime.live_engine import BUFFER_SECONDS, LiveEngine, LiveFrame, LiveLimitError
from ftsmc.app.text import escape_text, safe_name
from ftsmc.core.export import traces_to_csv, traces_to_npz_bytes
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import plant_type
from ftsmc.core.scenario import ScenarioError
from ftsmc.core.trace import Trace

#: Seconds of history the live charts show.
WINDOW_SECONDS = 8.0
#: Points per line of a live chart: this many min/max pairs (viser sends uPlot data as float64).
LIVE_BUCKETS = 100
#: The batch charts the live view keeps (by key): the circuit's x1 or the arm's error, s, u, D, v.
LIVE_CHARTS = ("x1", "e1", "s", "u", "D", "v")
#: Seconds of tip path the arm's trail shows, and the samples it is drawn with.
TRAIL_SECONDS = 1.0
TRAIL_POINTS = 50
#: Samples of the longer path (the chart window) the 3D view redraws every PATH_EVERY frames.
PATH_POINTS = 400
#: Frames between 3D poses, chart redraws, status updates and 3D path refreshes (the engine ticks at
#: 30 Hz): the scene moves 15 times a second, the charts and the status line change 10 times.
POSE_EVERY, PLOT_EVERY, STATUS_EVERY, PATH_EVERY = 2, 3, 3, 60


class Host(Protocol):
    """What the panel needs from the tab (implemented by ClientApp)."""

    channel: int

    def live_scenario(self) -> Scenario: ...

    def live_scene(self, kind: str) -> AbstractContextManager: ...  # the SceneView showing that plant, or None

    def live_changed(self, on: bool) -> None: ...

    def notify(self, title: str, body: str, error: bool = False) -> None: ...


def _decimate(n: int, k: int) -> np.ndarray:
    """At most ``k`` evenly spread indices of ``n`` samples, the last one included."""
    return np.unique(np.linspace(0, n - 1, min(n, k)).round().astype(int)) if n else np.arange(0)


def _thin(tr: Trace, k: int) -> Trace:
    idx = _decimate(tr.t.size, k)
    return replace(tr, t=tr.t[idx], signals={name: v[idx] for name, v in tr.signals.items()})


class LivePanel:
    """Live-mode controls (built into the current container) and charts (built into ``plots``)."""

    def __init__(self, gui: viser.GuiApi, client: viser.ClientHandle, host: Host, plots: viser.GuiTabHandle) -> None:
        self._gui = gui
        self._client = client
        self._host = host
        self._lock = threading.RLock()
        self.engine: LiveEngine | None = None
        self.frames = 0  # frames drawn (tests)
        self.kicks = 0
        self._scene_key: tuple | None = None
        self._last_path = 0
        self._closed = False
        self.draw_seconds: list[float] = []  # time spent drawing per frame (recent)

        self.switch = gui.add_checkbox("Live mode", False, hint=(
            "Run the closed loops at wall-clock speed: the 3D view and the live charts stream while you move "
            "gains, kick, load or add noise."))
        self.status = gui.add_markdown("Live mode is off. Switch it on to run the current scenario in real time.")
        self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
        self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH, disabled=True,
                                    hint="Start over from the initial states at t = 0 (with the current settings).")
        self.speed = gui.add_slider("speed ×", min=0.1, max=2.0, step=0.05, initial_value=1.0,
                                    hint="Simulated seconds per wall second (1 = real time).")
        with gui.add_folder("Disturb it"):
            self.joint = gui.add_dropdown("joint", ["1", "2"], hint="The joint the kick acts on.")
            self.impulse = gui.add_slider("impulse", min=-10.0, max=10.0, step=0.5, initial_value=5.0,
                                          hint="Arm: torque impulse in N m s (q̇ jumps by M(q)⁻¹ times it). "
                                               "Circuit: a jump of x2.")
            self.kick = gui.add_button("Kick", icon=viser.Icon.BOLT, disabled=True,
                                       hint="Knock the true plant now; watch s leave zero and come back.")
            self.m2 = gui.add_number("new m2 (kg)", 2.5, min=0.05, max=50.0, step=0.1,
                                     hint="The true second-link mass after pressing Load; the controller keeps its model.")
            self.load = gui.add_button("Load", icon=viser.Icon.WEIGHT, disabled=True,
                                       hint="Change the true m2 now (Figs. 15-16 live).")
            self.unload = gui.add_button("Restore m2", icon=viser.Icon.ARROW_BACK_UP, disabled=True)
            self.noise_on = gui.add_checkbox("noise on x2", False, hint="White measurement noise on the velocity.")
            self.noise = gui.add_number("noise std", 0.01, min=0.0, max=10.0, step=0.001)
        with gui.add_folder("Desired trajectory", expand_by_default=False):
            self.des_mode = gui.add_dropdown("desired", ["scenario", "hold", "sine"], initial_value="scenario",
                                             hint="scenario: the preset's q_d; hold: a constant target; "
                                                  "sine: the target plus a sine. Applies from the next step.")
            self.target = gui.add_vector2("target", (0.5, -0.5), step=0.05, hint="Target per joint (rad) / x1.")
            self.amp = gui.add_number("sine amplitude", 0.3, min=0.0, max=5.0, step=0.05)
            self.freq = gui.add_number("sine f (Hz)", 0.25, min=0.0, max=5.0, step=0.05)
        with gui.add_folder("Export", expand_by_default=False):
            self.seconds = gui.add_slider("last N s", min=1.0, max=BUFFER_SECONDS, step=1.0, initial_value=10.0)
            self.csv = gui.add_button("Last N s as CSV", icon=viser.Icon.TABLE, disabled=True)
            self.npz = gui.add_button("Last N s as NPZ", icon=viser.Icon.FILE_ZIP, disabled=True)

        with plots:
            self.caption = gui.add_markdown(
                "The last seconds of every live loop, redrawn ten times a second. Switch live mode on in the "
                "**Live** tab on the left.")
            self.plot_joint = gui.add_dropdown("Joint", ["1", "2"], visible=False)
        self.series = TimeSeriesPanel(gui, plots, after=self.plot_joint, aspect=3.0)

        # The last message wins (runtime/latest.py): a coroutine posts its own message's value.
        # A message's value is already on the switch: writing it back from this thread could
        # overwrite a newer message's value before that message's coroutine reads it (seen in CI:
        # on, then off at once, stayed on).
        self._switches: LatestWins[bool] = LatestWins(lambda on: self.set_live(on, echo=False),
                                                      f"ftsmc-live-switch-{client.client_id}")

        @self.switch.on_update
        async def _(event: viser.GuiEvent) -> None:
            if event.client is None:
                return  # set_live writing the switch back: not a message
            self._switches.post(bool(self.switch.value))

        self.pause.on_click(lambda _: self._pause_clicked())
        self.reset.on_click(lambda _: self._reset_clicked())
        self.speed.on_update(lambda _: self._call(lambda e: e.set_speed(float(self.speed.value))))
        self.kick.on_click(lambda _: self._kick())
        self.load.on_click(lambda _: self._call(lambda e: e.set_load(float(self.m2.value))))
        self.unload.on_click(lambda _: self._call(lambda e: e.set_load(None)))
        self.noise_on.on_update(lambda _: self._noise())
        self.noise.on_update(lambda _: self._noise() if self.noise_on.value else None)
        for w in (self.des_mode, self.target, self.amp, self.freq):
            w.on_update(lambda _: self._desired())
        self.csv.on_click(lambda _: self._export("csv"))
        self.npz.on_click(lambda _: self._export("npz"))
        self.plot_joint.on_update(lambda _: setattr(self, "_plot_channel", int(self.plot_joint.value) - 1))
        self._plot_channel = 0
        self.adapt(host.live_scenario())

    # -- switching --------------------------------------------------------------------------

    @property
    def active(self) -> bool:
        return self.engine is not None

    def adapt(self, sc: Scenario) -> None:
        """Show only the controls that apply to this plant."""
        t = plant_type(sc.plant.kind)
        two = t.channels > 1
        for w in (self.joint, self.plot_joint):
            w.visible = two
        for handle in (self.m2, self.load, self.unload):
            handle.visible = t.load_param is not None
        if t.kind == "vdp":
            self.target.label = "target x1 (first value)"
        else:
            unit = f" ({t.position_unit})" if t.position_unit else ""
            self.target.label = f"target {'q' if t.kind == 'arm' else t.coordinates[0]}{unit}"
        if not two:
            self._plot_channel = 0

    def set_live(self, on: bool, *, echo: bool = True) -> None:
        """Switch live mode; ``echo`` shows the new state on the switch (a call not from a message)."""
        with self._lock:
            if on == self.active or (on and self._closed):  # a message applied after the tab closed
                return
            if on:
                try:
                    sc = self._host.live_scenario()
                except ScenarioError as exc:
                    self._host.notify("Live mode not started", str(exc), error=True)
                    self.switch.value = False  # type: ignore[misc]  # viser's value setter, which mypy misses
                    return
                self._scene_key = None
                try:
                    self.engine = LiveEngine(sc, self._on_frame, name=f"ftsmc-live-{self._client.client_id}")
                except LiveLimitError as exc:  # the server runs as many live tabs as it may
                    self._host.notify("Live mode not started", str(exc), error=True)
                    self.switch.value = False  # type: ignore[misc]  # viser's value setter, which mypy misses
                    return
                self.engine.set_speed(float(self.speed.value))
                if self.noise_on.value:
                    self.engine.set_noise(float(self.noise.value))
                self._desired()
            else:
                engine, self.engine = self.engine, None
                if engine is not None:
                    engine.close()
                self.status.content = "Live mode is off."
            for w in (self.pause, self.reset, self.kick, self.load, self.unload, self.csv, self.npz):
                w.disabled = not on
            self.pause.label, self.pause.icon = "Pause", viser.Icon.PLAYER_PAUSE
            if echo and self.switch.value != on:
                self.switch.value = on  # type: ignore[misc]  # viser's value setter, which mypy misses
        self._host.live_changed(on)

    def scenario_changed(self, sc: Scenario) -> None:
        """The tab's scenario was edited (a gain, an option): the loops take it from the next chunk."""
        e = self.engine
        if e is not None:
            e.update(sc)
            self.adapt(sc)

    def scenario_replaced(self, sc: Scenario) -> None:
        """A new preset or tour step: start the loops over with it."""
        self.adapt(sc)
        e = self.engine
        if e is not None:
            e.reset(sc)
            self._call(lambda eng: eng.set_desired(self.desired_terms(sc.channels), sc))

    def close(self) -> None:
        with self._lock:  # not while set_live starts an engine: it would outlive the tab (and its place)
            self._closed = True
            engine, self.engine = self.engine, None
        if engine is not None:
            engine.close()

    # -- controls ---------------------------------------------------------------------------

    def _call(self, fn) -> None:
        e = self.engine
        if e is None:
            return
        try:
            fn(e)
        except (ValueError, ScenarioError) as exc:
            self._host.notify("Live mode", str(exc), error=True)

    def _pause_clicked(self) -> None:
        e = self.engine
        if e is None:
            return
        if e.running:
            e.pause()
            self.pause.label, self.pause.icon = "Resume", viser.Icon.PLAYER_PLAY
        else:
            e.resume()
            self.pause.label, self.pause.icon = "Pause", viser.Icon.PLAYER_PAUSE

    def _reset_clicked(self) -> None:
        e = self.engine
        if e is None:
            return
        try:
            e.reset(self._host.live_scenario())
        except ScenarioError as exc:
            self._host.notify("Not reset", str(exc), error=True)
            return
        e.resume()
        self.pause.label, self.pause.icon = "Pause", viser.Icon.PLAYER_PAUSE

    def _kick(self) -> None:
        e = self.engine
        if e is None:
            return
        joint = int(self.joint.value) - 1 if e.channels > 1 else 0
        self._call(lambda eng: eng.kick(joint, float(self.impulse.value)))
        self.kicks += 1

    def _noise(self) -> None:
        std = float(self.noise.value) if self.noise_on.value else None
        self._call(lambda e: e.set_noise(std))

    def desired_terms(self, channels: int) -> list | None:
        """The desired trajectory the controls ask for, as preset JSON terms per channel (None: the scenario's)."""
        mode = self.des_mode.value
        if mode == "scenario":
            return None
        target = tuple(self.target.value)
        out = []
        for c in range(channels):
            terms = [{"kind": "const", "amp": float(target[c])}]
            if mode == "sine" and float(self.amp.value) != 0.0:
                terms.append({"kind": "sin", "amp": float(self.amp.value), "freq_hz": float(self.freq.value)})
            out.append(terms)
        return out

    def _desired(self) -> None:
        e = self.engine
        if e is None:
            return
        self._call(lambda eng: eng.set_desired(self.desired_terms(eng.channels)))

    def _export(self, ext: str) -> None:
        e = self.engine
        if e is None:
            return
        n = float(self.seconds.value)
        traces = e.traces(n)
        if traces[0].t.size == 0:
            self._host.notify("Nothing to export yet", "The live run has not recorded any sample.", error=True)
            return
        name = f"{safe_name(e.scenario.name)}-live-last{n:g}s.{ext}"
        data = traces_to_csv(traces).encode("utf-8") if ext == "csv" else traces_to_npz_bytes(traces)
        self._client.send_file_download(name, data, save_immediately=True)

    # -- frames (the engine's pacing thread) ------------------------------------------------

    def _on_frame(self, frame: LiveFrame) -> None:
        e = self.engine
        if e is None or self._closed:
            return
        t0 = time.perf_counter()
        try:
            self._draw(e, frame)
        except Exception:  # a closing tab can fail mid-frame
            if not self._closed:
                traceback.print_exc()
        self.draw_seconds.append(time.perf_counter() - t0)
        del self.draw_seconds[:-300]
        self.frames += 1

    def _draw(self, e: LiveEngine, frame: LiveFrame) -> None:
        n = frame.seq
        recent = e.traces(TRAIL_SECONDS)
        if recent[0].t.size < 2:
            self._status(frame)
            return
        plot_frame = n % PLOT_EVERY == 0
        window = e.traces(WINDOW_SECONDS) if plot_frame or n - self._last_path >= PATH_EVERY else None
        with self._host.live_scene(e.scenario.plant.kind) as scene:
            if scene is not None:
                key = (id(scene), frame.epoch, frame.labels)
                refresh = key != self._scene_key or (window is not None and n - self._last_path >= PATH_EVERY
                                                     and self._arm(e))
                if refresh:
                    scene.set_traces(e.scenario, [_thin(tr, PATH_POINTS) for tr in (window or recent)])
                    self._scene_key = key
                    self._last_path = n
                if refresh or n % POSE_EVERY == 0 or not frame.running:
                    self._pose(scene, e, recent)
        if plot_frame and window is not None:
            c = min(self._plot_channel, e.channels - 1)
            specs = build_plots(e.scenario, window, c, buckets=LIVE_BUCKETS, only=LIVE_CHARTS)
            self.series.show(specs, self._client.atomic)
        if n % STATUS_EVERY == 0 or not frame.running:
            self._status(frame)

    @staticmethod
    def _arm(e: LiveEngine) -> bool:
        """Whether the 3D view poses the plant (the arm, a plug-in's chain) rather than a valley."""
        t = plant_type(e.scenario.plant.kind)
        return t.kind == "arm" or t.chain is not None

    def _pose(self, scene, e: LiveEngine, recent) -> None:
        if self._arm(e):
            q = [tr["x1"][_decimate(tr.t.size, TRAIL_POINTS)] for tr in recent]
            qd = [tr["xd1"][-1] for tr in recent]
            scene.show_live(q, qd)
        else:
            pts = [np.column_stack([tr["e1"][:, 0], tr["e2"][:, 0], tr["s"][:, 0]])[_decimate(tr.t.size, TRAIL_POINTS)]
                   for tr in recent]
            if not scene.show_live(pts):  # the state left the drawn box: rescale it around the last seconds
                scene.set_traces(e.scenario, [_thin(tr, PATH_POINTS) for tr in e.traces(WINDOW_SECONDS)])
                scene.show_live(pts)

    def _status(self, frame: LiveFrame) -> None:
        st = frame.stats
        rtf = st.realtime_factor
        cpu = f"kernel CPU {100 / rtf:.1f} % of real time" if math.isfinite(rtf) and rtf > 0 else "kernel CPU –"
        pacing = f"{st.pacing:.2f}" if math.isfinite(st.pacing) else "–"
        state = "running" if frame.running else ("paused" if frame.status == "ok" else frame.status)
        text = (f"**Live** · {state} · t = {frame.t:.2f} s · {len(frame.labels)} loop"
                f"{'s' * (len(frame.labels) != 1)} · pacing ×{pacing} · {cpu}")
        if st.throttled_ticks:
            text += (f"  \nSlower than real time: the server's live tabs share {st.steps_per_second:,.0f} "
                     "kernel steps per second here (a larger dt or fewer runs keeps up).")
        if frame.message:
            text += f"  \n<span style='color:#cf222e'>⚠ {escape_text(frame.message)}: press Reset.</span>"
        self.status.content = text
