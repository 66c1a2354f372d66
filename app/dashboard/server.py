"""The viser server: warm-up, one :class:`~ftsmc.app.dashboard.client.ClientApp` per connected tab."""

from __future__ import annotations

import threading
import time
from dataclasses import replace
from typing import Sequence

import viser

from ftsmc.core.kernel import run_kernel
from ftsmc.core.metrics import fold
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import ScenarioError
from ftsmc.core.simulate import simulate_all

from ftsmc.app.dashboard.client import ClientApp
from ftsmc.app.origin import OriginPolicy, guarded
from ftsmc.app.dashboard.views.metrics import metrics_html
from ftsmc.app.dashboard.views.phase import fig1_figure, phase_spec, zoom_spec
from ftsmc.app.dashboard.views.plotly_json import FigureJSON
from ftsmc.app.dashboard.runtime.scheduling import SCHEDULING
from ftsmc.app.dashboard.panels.timeseries import build_plots

DEFAULT_PRESET = "arm-test2"


def kernel_cached() -> bool | None:
    """Whether numba's on-disk cache holds the kernel compiled from the current source.

    None when numba's cache cannot be inspected (its internals changed): then the start-up message
    says that compiling may happen.
    """
    try:
        # The kernel and the metrics fold simulate() runs after each of its chunks.
        return all(bool(f._cache._cache_file._load_index()) for f in (run_kernel, fold))  # empty: missing or stale
    except Exception:  # noqa: BLE001 - a private numba API; any failure means "cannot tell"
        return None


def startup_message(cached: bool | None) -> str:
    """What the first lines of ``ftsmc serve`` say while warm_up() runs."""
    if cached:
        return "ftsmc: loading the simulation kernel and the plots (about a second) ..."
    maybe = "" if cached is False else "if it is not cached yet, "
    return (f"ftsmc: {maybe}numba compiles the simulation kernel to machine code: this happens once after "
            "install or an update (about 15 s on two cores) and is cached for every later start ...")


def warm_up() -> float:
    """Load numba's cached kernel and plotly's validators before the first tab connects.

    Runs a short version of one preset per plant through every step a tab would take, so the
    first page load does not pay for compilation or first-use imports. Returns the seconds spent.
    """
    t0 = time.perf_counter()
    for name in ("vdp-test2", "arm-test2"):
        sc = load_preset(name)
        sc = replace(sc, t_final=0.2, options=replace(sc.options, max_samples=400))
        traces = simulate_all(sc)
        FigureJSON(phase_spec(sc, traces)).to_json()
        FigureJSON(zoom_spec(sc, traces)).to_json()
        fig1_figure(sc).to_json()
        build_plots(sc, traces)
        metrics_html(sc, traces)
    return time.perf_counter() - t0


class Dashboard:
    """A running dashboard server; ``apps`` maps client ids to their per-tab state."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, preset: str | None = None,
                 allow_origins: Sequence[str] = ()) -> None:
        preset = preset or DEFAULT_PRESET
        if preset not in preset_names():
            raise ScenarioError(f"preset: {preset!r} is not a preset; expected one of {', '.join(preset_names())}")
        self.preset = preset
        self.apps: dict[int, ClientApp] = {}
        self._gone: set[int] = set()  # tabs that closed before their GUI was built
        self._lock = threading.Lock()
        self.origin_policy = OriginPolicy(host, allow_origins)
        with guarded(self.origin_policy):  # foreign Origin / Host: refused at the handshake
            self.server = viser.ViserServer(host=host, port=port, label="ftsmc", verbose=False)
        self.server.gui.configure_theme(show_share_button=False, brand_color=(0, 114, 178))
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{shown}:{self.port}"

    async def _connected(self, client: viser.ClientHandle) -> None:
        # A coroutine, so that viser does not queue the build on its callback pool behind other
        # tabs' callbacks; the build itself (a few hundred widgets) gets a thread of its own.
        threading.Thread(target=self._build, args=(client,), name=f"ftsmc-build-{client.client_id}",
                         daemon=True).start()

    def _build(self, client: viser.ClientHandle) -> None:
        with SCHEDULING.building():
            app = ClientApp(client, self.preset)
        with self._lock:
            gone = client.client_id in self._gone
            self._gone.discard(client.client_id)
            if not gone:
                self.apps[client.client_id] = app
        if gone:  # the tab closed while its GUI was being built
            app.close()

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            app = self.apps.pop(client.client_id, None)
            if app is None:
                self._gone.add(client.client_id)
        if app is not None:
            app.close()

    def wait_for_client(self, timeout: float = 20.0) -> ClientApp:
        """The first connected tab's app (tests)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self._lock:
                if self.apps:
                    return next(iter(self.apps.values()))
            time.sleep(0.02)
        raise TimeoutError("no client connected")

    def stop(self) -> None:
        with self._lock:
            apps = list(self.apps.values())
            self.apps.clear()
        for app in apps:
            app.close()
        self.server.stop()


def serve(host: str = "127.0.0.1", port: int = 8080, preset: str | None = None,
          allow_origins: Sequence[str] = ()) -> None:
    """Warm the kernel, start the dashboard, print its URL and serve until interrupted."""
    print(startup_message(kernel_cached()), flush=True)
    seconds = warm_up()
    dash = Dashboard(host, port, preset, allow_origins)
    print(f"ftsmc dashboard: {dash.url}  (preset {dash.preset}; warm-up {seconds:.1f} s; Ctrl+C stops)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        dash.stop()
