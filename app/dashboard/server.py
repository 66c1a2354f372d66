"""The viser server: warm-up, one :class:`~ftsmc.app.dashboard.client.ClientApp` per connected tab.

``ftsmc serve`` starts the server and prints its URL first, then prepares the kernel in a
background thread (:func:`start`): a cold start compiles it, in a child process when numba's cache
can keep the result, so that the tabs' Python (GUI builds, the Learn text, the tour) does not wait
for numba's compiler lock or share the GIL with numba meanwhile. Until it is ready the gate
:data:`~ftsmc.app.dashboard.runtime.kernel_gate.KERNEL` holds back what needs the kernel, and each
tab's status line says what is being prepared and for how long.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TextIO

import viser

from ftsmc.app.dashboard.client import FILE_PREFIX, ClientApp
from ftsmc.app.dashboard.panels.timeseries import build_plots
from ftsmc.app.dashboard.runtime.kernel_gate import KERNEL
from ftsmc.app.dashboard.runtime.scheduling import SCHEDULING
from ftsmc.app.origin import OriginPolicy, guarded
from ftsmc.app.views.metrics import metrics_html
from ftsmc.app.views.phase import fig1_figure, phase_spec, zoom_spec
from ftsmc.app.views.plotly_json import FigureJSON
from ftsmc.core.dask import warm_kernel, warm_scenarios
from ftsmc.core.jitcache import cache_holds, last_compile_seconds, record_compile_seconds
from ftsmc.core.kernel import kernel_for, run_kernel
from ftsmc.core.laws import all_laws
from ftsmc.core.lockstep import run_lockstep, warm_lockstep
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import PLANTS
from ftsmc.core.plugins import loaded_plugins
from ftsmc.core.presets import preset_names
from ftsmc.core.scenario import ScenarioError
from ftsmc.core.simulate import simulate_all

DEFAULT_PRESET = "arm-test2"


def kernel_cached() -> bool | None:
    """Whether numba's on-disk cache holds the kernel compiled from the current sources for this machine.

    The kernel is what a cold warm-up spends its time compiling; the helpers warm_up() also calls
    from Python (the surface, the bounds' coefficients) compile in a fraction of that. None when
    numba's cache cannot be inspected: then the start-up message claims neither.
    """
    held = [cache_holds(k) for k in kernels()]
    return False if False in held else (None if None in held else True)


def kernels() -> list[object]:
    """The kernels a tab may run: the built-ins' and one per registered plug-in plant, each also
    under every registered plug-in law (one kernel serves both built-in plants)."""
    own = [x.id for x in all_laws() if not x.builtin]
    plants = [PLANTS["vdp"]] + [t for t in PLANTS.values() if not t.builtin]
    return [run_kernel] + [kernel_for(t) for t in plants[1:]] + [kernel_for(t, i) for i in own for t in plants]


def startup_message(cached: bool | None) -> str:
    """What the first line of ``ftsmc serve`` says it prepares behind the page: only what is known.

    A compile is announced with the duration the last one took here, when one was recorded;
    a cached start makes no compile or duration claim.
    """
    if cached:
        return "ftsmc: loading the simulation kernel from numba's cache in the background ..."
    if cached is None:
        return ("ftsmc: loading the simulation kernel in the background "
                "(numba compiles it first if its cache does not hold it) ...")
    last = last_compile_seconds(run_kernel)
    took = "" if last is None else f"; took {last:.0f} s last time on this machine"
    return (f"ftsmc: compiling the simulation kernel in the background "
            f"(numba's cache does not hold this version yet{took}) ...")


def warm_up_message(cached: bool | None, seconds: float) -> str:
    """The line once the kernel is ready: what was done and the time it really took."""
    what = "compiled the simulation kernel" if cached is False else "warm-up done"
    return f"ftsmc: {what} in {seconds:.1f} s"


#: Seconds a child's compile may take before the server gives up on it and compiles itself.
CHILD_COMPILE_TIMEOUT = 900.0


def warm_figures() -> float:
    """Load plotly's validators and the figure builders' first-use imports: every figure step a
    tab takes, on the kernel's warm-up scenarios (:func:`~ftsmc.core.dask.warm_scenarios`, the kernel
    warm). Returns the seconds spent."""
    t0 = time.perf_counter()
    for sc in warm_scenarios():
        traces = simulate_all(sc)
        FigureJSON(phase_spec(sc, traces)).to_json()
        FigureJSON(zoom_spec(sc, traces)).to_json()
        fig1_figure(sc).to_json()
        build_plots(sc, traces)
        metrics_html(sc, traces)
    return time.perf_counter() - t0


def warm_up() -> float:
    """Load numba's cached kernel and plotly's validators before the first tab connects.

    Runs a short version of one preset per plant through every step a tab would take, so the
    first page load does not pay for compilation or first-use imports. Returns the seconds spent.
    """
    return warm_kernel() + warm_figures()


def compile_in_child() -> bool:
    """Compile the kernel into numba's on-disk cache in a child Python; True once the cache holds it.

    False (the caller then compiles in-process) when the child fails, takes longer than
    :data:`CHILD_COMPILE_TIMEOUT` or cannot write the cache (a read-only cache: the child's compile
    would be lost).
    """
    # the same warm-up, without viser or plotly, with the plug-ins this server loaded
    code = ("import sys; from ftsmc.core.plugins import load_plugin; from ftsmc.core.dask import warm_kernel; "
            "[load_plugin(p) for p in sys.argv[1:]]; warm_kernel()")
    return _in_child(code, [p.path for p in loaded_plugins()]) and kernel_cached() is True


def _in_child(code: str, args: list[str] | tuple[str, ...] = ()) -> bool:
    """Run ``code`` in a child Python (a compile there fills numba's on-disk cache without holding
    this process's GIL); True when it exits 0 within :data:`CHILD_COMPILE_TIMEOUT`."""
    try:
        done = subprocess.run([sys.executable, "-c", code, *args], env=os.environ.copy(), stdin=subprocess.DEVNULL,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=CHILD_COMPILE_TIMEOUT,
                              check=False)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def warm_lockstep_behind() -> None:
    """After the gate opened: the lockstep kernel of the maps (core/lockstep.py), compiled in a child
    when numba's cache lacks it (a compile in this process would hold the GIL the tabs need), then
    loaded here, so that the first Explore map does not wait for it."""
    if cache_holds(run_lockstep) is False:
        _in_child("from ftsmc.core.lockstep import warm_lockstep; warm_lockstep()")  # else the line below compiles
    warm_lockstep()


def prepare_kernel(cached: bool | None) -> float:
    """What ``ftsmc serve``'s background thread runs before the gate opens: the kernel, compiled
    (in a child first, see :func:`compile_in_child`) or loaded. Returns the seconds spent."""
    t0 = time.perf_counter()
    if cached is False:
        compile_in_child()  # whatever it did, the line below loads or compiles what is missing
    warm_kernel()
    return time.perf_counter() - t0


class Dashboard:
    """A running dashboard server; ``apps`` maps client ids to their per-tab state."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, preset: str | Scenario | None = None,
                 allow_origins: Sequence[str] = ()) -> None:
        preset = preset or DEFAULT_PRESET
        #: Scenarios every tab offers beside the presets (a --preset FILE), by their dropdown label.
        self.files: dict[str, Scenario] = {}
        if isinstance(preset, Scenario):
            label = FILE_PREFIX + preset.name
            self.files[label] = preset
            preset = label
        elif preset not in preset_names():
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
        self._ticker: threading.Thread | None = None
        self._stopped = threading.Event()

    def tell_while_preparing(self) -> None:
        """Until the kernel gate opens, refresh every tab's "preparing" line once a second."""
        def tick() -> None:
            while not KERNEL.wait(1.0) and not self._stopped.is_set():
                self._each_app(lambda app: app.show_waiting())
            self._each_app(lambda app: app.show_waiting())  # open now: "Simulating…" until the first result

        self._ticker = threading.Thread(target=tick, name="ftsmc-preparing", daemon=True)
        self._ticker.start()

    def _each_app(self, fn: Callable[[ClientApp], None]) -> None:
        with self._lock:
            apps = list(self.apps.values())
        for app in apps:
            try:
                fn(app)
            except Exception:  # noqa: BLE001 - a tab closing meanwhile: the next tick or its own result says more
                pass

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
            app = ClientApp(client, self.preset, self.files)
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
        self._stopped.set()
        with self._lock:
            apps = list(self.apps.values())
            self.apps.clear()
        for app in apps:
            app.close()
        self.server.stop()


def url_message(dash: Dashboard, cached: bool | None) -> str:
    """The URL line, printed before the kernel is ready: the page works meanwhile."""
    meanwhile = "; the page opens now, its plots once the kernel is ready" if cached is not True else ""
    return f"ftsmc dashboard: {dash.url}  (preset {dash.preset}{meanwhile}; Ctrl+C stops)"


def start(host: str = "127.0.0.1", port: int = 8080, preset: str | Scenario | None = None,
          allow_origins: Sequence[str] = (),
          *, prepare: Callable[[bool | None], float] = prepare_kernel, out: TextIO | None = None,
          ) -> tuple[Dashboard, threading.Thread]:
    """Start the dashboard and print its URL at once; prepare the kernel in a background thread.

    The thread runs ``prepare(cached)`` (tests pass a blocked one), records a compile's duration
    for the next cold start's messages, opens :data:`KERNEL`, then warms the figure builders.
    Returns the dashboard and that thread.
    """
    stream = out or sys.stdout

    def say(line: str) -> None:
        stream.write(line + "\n")
        stream.flush()

    cached = kernel_cached()
    say(startup_message(cached))
    KERNEL.close(cached, last_compile_seconds(run_kernel) if cached is False else None)
    try:
        dash = Dashboard(host, port, preset, allow_origins)
    except BaseException:
        KERNEL.open()
        raise
    dash.tell_while_preparing()
    say(url_message(dash, cached))

    def background() -> None:
        try:
            seconds = prepare(cached)
        except Exception as exc:  # the tabs then compile or fail in their own threads, never wait for ever
            KERNEL.open(failed=f"{type(exc).__name__}: {exc}")
            say(f"ftsmc: preparing the simulation kernel failed ({type(exc).__name__}: {exc})")
            return
        if cached is False:  # the next compile's message can say how long this one took here
            record_compile_seconds(run_kernel, seconds)
        KERNEL.open()
        say(warm_up_message(cached, seconds))
        try:
            warm_figures()
            warm_lockstep_behind()
        except Exception:  # noqa: BLE001 - only a head start for the first plots and maps; a tab builds its own
            pass

    thread = threading.Thread(target=background, name="ftsmc-prepare", daemon=True)
    thread.start()
    return dash, thread


def serve(host: str = "127.0.0.1", port: int = 8080, preset: str | Scenario | None = None,
          allow_origins: Sequence[str] = ()) -> None:
    """Start the dashboard, print its URL, prepare the kernel behind it and serve until interrupted."""
    dash, _ = start(host, port, preset, allow_origins)
    try:
        while True:
            # Short sleeps: a SIGTERM or SIGINT that the kernel hands to another thread (the
            # preparing one, busy at the time) only sets Python's flag, and the main thread acts
            # on it when it next wakes; with hour-long sleeps two terminated servers lived on.
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        dash.stop()
