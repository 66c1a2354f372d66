"""The headless viser client (tests/support/viser_client.py) against a real, tiny viser server.

The server has one shared slider (``server.gui``) and, per connection, built in
``on_client_connect`` with ``client.gui``: a "gain" slider, a markdown line the
server rewrites in the slider's ``on_update`` and a uPlot whose data follows the
gain (numpy arrays, so the binary part of the wire format is exercised too).
Everything runs on 127.0.0.1 with an OS-assigned port; every wait has a timeout.
"""

from __future__ import annotations

import re
import threading
import time

import msgspec.msgpack
import numpy as np
import pytest
import viser
import zstandard

from tests.support.viser_client import AsyncViserClient, ProtocolError, ViserClient, decode_server_frame

pytestmark = pytest.mark.timeout(60)

WAIT = 2.0  # s, for anything the server should do "at once"
LINE = re.compile(r"client (\d+): gain=(-?\d+\.\d\d) after (\d+) updates")


class LabServer:
    """A viser server with per-client GUI, recording what its callbacks saw."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.seen: list[tuple[int, float]] = []  # (client id, value) per gain callback
        self.connected: set[int] = set()
        self.disconnected: set[int] = set()
        self.gain_handles: dict[int, viser.GuiSliderHandle] = {}
        self.server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        self.port = self.server.get_port()
        self.shared = self.server.gui.add_slider("shared", min=0, max=10, step=1, initial_value=3)
        self.server.on_client_connect(self._build)
        self.server.on_client_disconnect(self._gone)

    def _build(self, client: viser.ClientHandle) -> None:
        cid = client.client_id
        gain = client.gui.add_slider("gain", min=0.0, max=10.0, step=0.01, initial_value=1.0)
        line = client.gui.add_markdown(f"client {cid}: gain=1.00 after 0 updates")
        x = np.linspace(0.0, 1.0, 16)
        plot = client.gui.add_uplot(
            data=(x, x.copy()),
            series=(viser.uplot.Series(label="x"), viser.uplot.Series(label="gain * x")),
        )
        count = 0
        redraw = threading.Lock()

        @gain.on_update
        def _(event: viser.GuiEvent) -> None:
            # viser runs sync callbacks on a thread pool, so two callbacks of
            # the same slider can overlap; reading the value under a lock makes
            # the last one to run show the newest value.
            nonlocal count
            with redraw:
                count += 1
                value = event.target.value
                with self.lock:
                    self.seen.append((cid, value))
                line.content = f"client {cid}: gain={value:.2f} after {count} updates"
                plot.data = (x, value * x)

        with self.lock:
            self.gain_handles[cid] = gain
            self.connected.add(cid)

    def _gone(self, client: viser.ClientHandle) -> None:
        with self.lock:
            self.disconnected.add(client.client_id)

    def seen_for(self, cid: int) -> list[float]:
        with self.lock:
            return [v for c, v in self.seen if c == cid]

    def wait(self, predicate, timeout: float = WAIT, what: str = "server condition") -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                raise TimeoutError(f"server: no {what} within {timeout} s")
            time.sleep(0.01)

    def stop(self) -> None:
        self.server.stop()


@pytest.fixture
def lab():
    lab = LabServer()
    try:
        yield lab
    finally:
        lab.stop()


@pytest.fixture
def no_tracebacks(capfd):
    """Fail if the server (or anything else) printed a traceback."""
    yield
    out, err = capfd.readouterr()
    for stream in (out, err):
        assert "Traceback" not in stream, stream
        assert "exception" not in stream.lower(), stream


def own_line(c: ViserClient) -> tuple[int, float, int]:
    """(client id, gain, update count) as shown by this client's markdown."""
    match = LINE.fullmatch(c.find(type="markdown").content or "")
    assert match, c.find(type="markdown").content
    return int(match[1]), float(match[2]), int(match[3])


def connect_ready(port: int) -> ViserClient:
    c = ViserClient(port, timeout=WAIT)
    try:
        c.wait_for(lambda c: c.try_find("gain") and c.try_find(type="markdown") and c.try_find(type="uplot"), WAIT)
    except BaseException:
        c.close()
        raise
    return c


@pytest.mark.serial  # a fresh client's GUI is timed (under 2 s)
def test_two_clients_own_state_shared_sync_disconnect_and_fresh_client(lab: LabServer, no_tracebacks) -> None:
    a = connect_ready(lab.port)
    b = connect_ready(lab.port)
    try:
        assert a.negotiated_subprotocol == b.negotiated_subprotocol == f"viser-v{viser.__version__}"
        id_a, id_b = own_line(a)[0], own_line(b)[0]
        assert id_a != id_b and {id_a, id_b} <= lab.connected
        assert a.value_of("gain") == b.value_of("gain") == 1.0
        assert a.value_of("shared") == b.value_of("shared") == 3
        b_gain_before = b.find("gain").copy()
        b_line_before = b.find(type="markdown").content

        # A moves its own slider; the server answers A (markdown + plot) only.
        mark_a, mark_b = a.mark(), b.mark()
        a.set_value("gain", 4.0)
        reply = a.wait_for_message(
            lambda r: r.type == "GuiUpdateMessage" and "_markdown" in r.data["updates"], after=mark_a, timeout=WAIT
        )
        assert reply.data["uuid"] == a.find(type="markdown").uuid
        a.wait_for(lambda c: own_line(c) == (id_a, 4.0, 1), WAIT)
        a.wait_for(lambda c: np.allclose(c.find(type="uplot").props["data"][1], 4.0 * np.linspace(0, 1, 16)), WAIT)
        assert a.value_of("gain") == 4.0
        assert lab.seen_for(id_a) == [4.0]
        assert lab.gain_handles[id_a].value == 4.0
        time.sleep(0.3)  # quiet window: nothing of A's may reach B
        assert b.messages(after=mark_b) == []
        assert b.find("gain").value == b_gain_before.value and b.find("gain").update_count == 0
        assert b.find(type="markdown").content == b_line_before
        assert lab.seen_for(id_b) == [] and lab.gain_handles[id_b].value == 1.0

        # A moves the shared slider: B is synced, A gets no echo of its own change.
        shared_uuid = a.find("shared").uuid
        mark_a = a.mark()
        a.set_value("shared", 7)
        b.wait_for_value("shared", 7, timeout=WAIT)
        lab.wait(lambda: lab.shared.value == 7, what="shared == 7")
        time.sleep(0.2)
        assert not [r for r in a.messages("GuiUpdateMessage", after=mark_a) if r.data["uuid"] == shared_uuid]
        assert a.value_of("shared") == 7  # its own local echo, as in the browser

        # A disconnects abruptly in the middle of a burst; B keeps working.
        for i in range(40):
            if i == 20:
                a.close(abrupt=True)
                break
            a.set_value("gain", 5.0 + i * 0.01)
            time.sleep(0.01)
        assert a.closed
        lab.wait(lambda: id_a in lab.disconnected, what=f"disconnect of client {id_a}")
        lab.wait(lambda: id_a not in lab.server.get_clients(), what="client list without A")
        mark_b = b.mark()
        b.set_value("gain", 2.5)
        b.wait_for(lambda c: own_line(c) == (id_b, 2.5, 1), WAIT)
        assert b.messages("GuiUpdateMessage", after=mark_b)
        assert lab.seen_for(id_b) == [2.5]
        assert not b.closed and b.protocol_errors == []

        # A fresh client gets the current shared state and its own GUI within 2 s.
        t0 = time.monotonic()
        with ViserClient(lab.port, timeout=WAIT) as c:
            c.wait_for(lambda c: c.try_find("gain") and c.try_find(type="markdown"), WAIT)
            elapsed = time.monotonic() - t0
            assert elapsed < 2.0
            assert c.value_of("shared") == 7
            assert c.value_of("gain") == 1.0
            id_c, gain_c, n_c = own_line(c)
            assert id_c not in (id_a, id_b) and (gain_c, n_c) == (1.0, 0)
            stats = c.stats()
            assert stats["frames"] >= 1 and stats["bytes_received"] > 0 and stats["by_type"]["ReplayDoneMessage"] == 1
            assert stats["messages_sent"] == 1  # the camera
        assert c.closed and c.close_code == 1000
    finally:
        a.close()
        b.close()


def test_storms_end_on_each_clients_own_last_update(lab: LabServer, no_tracebacks) -> None:
    """Two clients move their own sliders at 100 Hz for 1 s at the same time."""
    clients = [connect_ready(lab.port), connect_ready(lab.port)]
    try:
        ids = [own_line(c)[0] for c in clients]
        lasts: dict[int, float] = {}
        errors: list[BaseException] = []

        def storm(c: ViserClient, k: int) -> None:
            try:
                start = time.monotonic()
                for i in range(100):
                    value = round(0.5 + 0.03 * i + 0.001 * k, 3)
                    c.set_value("gain", value)
                    lasts[k] = value
                    time.sleep(max(0.0, start + (i + 1) * 0.01 - time.monotonic()))
            except BaseException as exc:  # reported below
                errors.append(exc)

        threads = [threading.Thread(target=storm, args=(c, k)) for k, c in enumerate(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(10.0)
        assert not errors and not any(t.is_alive() for t in threads)
        for k, (c, cid) in enumerate(zip(clients, ids)):
            last = lasts[k]
            c.wait_for(lambda c: own_line(c)[1:] == (float(f"{last:.2f}"), 100), WAIT)
            assert c.value_of("gain") == last
            lab.wait(lambda: lab.gain_handles[cid].value == last, what=f"client {cid} gain == {last}")
            seen = lab.seen_for(cid)
            assert seen[-1] == last and len(seen) == 100
            assert c.stats()["messages_sent"] == 101 and c.protocol_errors == []
    finally:
        for c in clients:
            c.close()


def test_without_a_camera_message_the_server_does_not_run_on_client_connect(lab: LabServer) -> None:
    with ViserClient(lab.port, send_camera=False, timeout=WAIT) as c:
        assert c.replay_done and c.value_of("shared") == 3  # the broadcast backlog comes anyway
        time.sleep(0.3)
        assert c.try_find("gain") is None and lab.connected == set()
        c.send(c.camera_message())
        c.wait_for_element("gain", timeout=WAIT)
        assert len(lab.connected) == 1


def test_version_mismatch_is_refused_and_the_server_keeps_serving(lab: LabServer) -> None:
    with pytest.raises(ConnectionError, match="Version mismatch"):
        ViserClient(lab.port, version="0.0.0", timeout=WAIT)
    with connect_ready(lab.port) as c:
        assert own_line(c)[1:] == (1.0, 0)


def test_async_client(lab: LabServer) -> None:
    import asyncio

    async def main() -> None:
        async with AsyncViserClient(lab.port) as c:
            await c.wait_for(lambda c: c.try_find("gain") and c.try_find(type="markdown"), WAIT)
            mark = c.mark()
            await c.set_value("gain", 6.5)
            await c.wait_for_message("GuiUpdateMessage", after=mark, timeout=WAIT)
            await c.wait_for(lambda c: own_line(c)[1:] == (6.5, 1), WAIT)
        assert c.closed and c.close_code == 1000

    asyncio.run(asyncio.wait_for(main(), 10.0))


def _frame(messages: list[dict], buffers: list[np.ndarray]) -> bytes:
    """A server frame built by hand from the documented layout."""
    inner = msgspec.msgpack.encode(
        {"messages": messages, "timestampSec": 1.5, "binaryBufferLengths": [b.nbytes for b in buffers]}
    )
    compressed = zstandard.ZstdCompressor(level=1).compress(inner)
    out = bytearray(len(inner).to_bytes(8, "little") + len(compressed).to_bytes(8, "little") + compressed)
    for b in buffers:
        out += b"\0" * ((8 - len(out) % 8) % 8)
        out += b.tobytes()
    return bytes(out)


def test_frame_decoder_restores_arrays_and_rejects_garbage() -> None:
    y = np.arange(5, dtype="<f8")
    c = np.array([1, 2, 3], dtype="|u1")
    frame = _frame(
        [
            {"type": "GuiUpdateMessage", "uuid": "u", "updates": {"data": [{"__binary_index": 0, "dtype": "<f8"}]}},
            {"type": "X", "colors": {"__binary_index": 1, "dtype": "|u1"}},
        ],
        [y, c],
    )
    messages, ts, size = decode_server_frame(frame)
    assert ts == 1.5 and size > 0 and [m["type"] for m in messages] == ["GuiUpdateMessage", "X"]
    assert np.array_equal(messages[0]["updates"]["data"][0], y)
    assert np.array_equal(messages[1]["colors"], c) and messages[1]["colors"].dtype == np.uint8
    for bad in (b"", frame[:10], frame[:20], frame[:16] + b"\0" * (len(frame) - 16), frame[:-1]):
        with pytest.raises(ProtocolError):
            decode_server_frame(bad)
