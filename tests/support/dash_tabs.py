"""An in-process dashboard and headless tabs for the server tests: serve, connect, wait until settled."""

from __future__ import annotations

import contextlib
import time
import uuid as uuid_mod
from collections.abc import Callable, Iterator
from typing import TypeVar

from ftsmc.app.dashboard import Dashboard, warm_up
from ftsmc.app.dashboard.client import ClientApp
from tests.support.viser_client import ViserClient

WAIT = 30.0  # s: a first simulation plus drawing, with room for a loaded 2-core CI machine


T = TypeVar("T")


def wait_until(predicate: Callable[[], T], timeout: float = 5.0, what: str = "condition") -> T:
    """Poll ``predicate`` until it returns something true, and return that; TimeoutError otherwise."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.005)
    raise TimeoutError(what)


@contextlib.contextmanager
def served(preset: str) -> Iterator[Dashboard]:
    """The dashboard on a free loopback port, numba warm as ``ftsmc serve`` has it, stopped after."""
    warm_up()
    dash = Dashboard("127.0.0.1", 0, preset)
    try:
        yield dash
    finally:
        dash.stop()


def settled(app: ClientApp, published_at_least: int = 1, timeout: float = WAIT, scene: bool = False) -> None:
    """Wait until the tab's worker is idle and it has drawn at least that many results (and, with
    ``scene``, until the 3D scene and Learn text, sent a moment after the plots, show the last one)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        last = app.last
        if app.worker.idle() and app.published >= published_at_least and last is not None \
                and not app.worker.is_stale(last.rev) and (not scene or app.shown_rev == last.rev):
            return
        time.sleep(0.01)
    raise TimeoutError(f"tab not settled: published={app.published}, idle={app.worker.idle()}")


def _input_uuids(app: ClientApp) -> list[str]:
    """Every input widget of the tab a test may send to."""
    sp = app.scenario_panel
    handles = [*app.gains_panel.sliders.values(), *sp.variants.values(), sp.preset,
               app.playback_panel.play, app.playback_panel.time_slider]
    for w in sp.widgets.values():
        handles.extend(w if isinstance(w, tuple) else (w,))
    return [h._impl.uuid for h in handles]


@contextlib.contextmanager
def tab(dash: Dashboard, timeout: float = WAIT) -> Iterator[tuple[ViserClient, ClientApp]]:
    """A connected headless tab and the server-side app built for it, settled, with every input
    widget already known to the client (the server registers the app before its messages land)."""
    before = set(dash.apps)
    with ViserClient(dash.port, timeout=10.0) as client:
        end = time.monotonic() + timeout
        while not (set(dash.apps) - before):
            if time.monotonic() > end:
                raise TimeoutError("no ClientApp was built for the new tab")
            time.sleep(0.01)
        app = dash.apps[next(iter(set(dash.apps) - before))]
        settled(app, timeout=timeout)
        client.wait_for(lambda c: all(c.element(u) is not None for u in _input_uuids(app)), timeout=timeout,
                        what="the tab's widgets on the client")
        yield client, app


def upload(client: ViserClient, button_uuid: str, filename: str, content: bytes, timeout: float = WAIT) -> None:
    """Upload a file the way the browser does: a start message, then the content in one part."""
    transfer = uuid_mod.uuid4().hex
    client.send({"type": "FileTransferStartUpload", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "filename": filename, "mime_type": "application/json", "part_count": 1, "size_bytes": len(content)})
    client.send({"type": "FileTransferPart", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "part_index": 0, "content": content}, timeout=timeout)


def refused_upload(client: ViserClient, app: ClientApp, filename: str, preset: dict) -> str:
    """Upload ``preset`` as a JSON file that the tab must refuse: return its notification's body,
    once it is checked to be one line and the tab to still show what it showed."""
    import json  # noqa: PLC0415 - only this helper writes JSON

    label = app.preset_label
    mark = client.mark()
    upload(client, app.export_panel.upload._impl.uuid, filename, json.dumps(preset).encode())
    msg = client.wait_for_message("NotificationShowMessage", after=mark, timeout=WAIT)
    body = msg.data["props"]["body"]
    assert "\n" not in body, body
    time.sleep(0.05)
    assert app.preset_label == label
    return body
