"""The live-mode engine without a GUI: pacing, commands between chunks, the rolling buffer, export."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from ftsmc.app.dashboard.runtime.live_engine import MAX_RUNS, LiveEngine, RollingBuffer
from ftsmc.core.export import load_traces, traces_to_npz_bytes, write_traces
from ftsmc.core.layout import SIGNALS
from ftsmc.core.live import LiveRun
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.presets import load_preset
from ftsmc.core.scenario import ScenarioError
from tests.support.dash_tabs import served, wait_until

pytestmark = pytest.mark.timeout(60)


def manual(preset: str = "arm-test2", **kw) -> LiveEngine:
    return LiveEngine(load_preset(preset), start=False, **kw)


# -- rolling buffer -------------------------------------------------------------------------------


def test_rolling_buffer_keeps_the_newest_samples_in_order() -> None:
    buf = RollingBuffer(10, n_runs=2, channels=1)
    written = []
    for start in range(0, 37, 7):  # chunks that wrap around the ring at different offsets
        t = np.arange(start, start + 7, dtype=float)
        rows = [np.broadcast_to(t[:, None, None] * (r + 1), (7, len(SIGNALS), 1)).copy() for r in range(2)]
        buf.append(t, rows)
        written.extend(t)
    t, data = buf.window()
    assert t.tolist() == written[-10:]
    assert np.array_equal(data[1, :, 0, 0], 2 * t)
    t5, d5 = buf.window(seconds=4.0)
    assert t5.tolist() == written[-5:] and d5.shape == (2, 5, len(SIGNALS), 1)
    # A chunk longer than the ring keeps only its tail.
    big = np.arange(100, 125, dtype=float)
    buf.append(big, [np.zeros((25, len(SIGNALS), 1))] * 2)
    assert buf.window()[0].tolist() == list(big[-10:])


# -- commands between chunks (deterministic, no thread) -------------------------------------------


def test_chunks_match_one_live_run_and_a_gain_change_acts_at_the_next_chunk() -> None:
    sc = load_preset("vdp-test1")
    eng = LiveEngine(replace(sc, runs=sc.runs[:1]), start=False, record_dt=1e-4)
    ref = LiveRun(replace(sc, runs=sc.runs[:1]), sc.runs[0])
    eng.tick(2000)
    _, a = ref.advance(2000)
    assert np.array_equal(eng.loops[0].X, ref.X)
    faster = apply_overrides(sc, ["alpha2=30"])
    eng.update(replace(faster, runs=sc.runs[:1]))
    assert eng.revision == 0  # queued, not applied yet
    frame = eng.tick(500)
    assert frame.revision == 1 and eng.scenario.gain("alpha2") == 30.0
    unchanged = LiveRun(sc, sc.runs[0])
    unchanged.advance(2000)
    _, old = unchanged.advance(500)
    t, data = eng.buffer.window()
    u = data[0, :, SIGNALS.index("u"), 0]
    assert t[2000] == pytest.approx(0.2)
    assert u[2000] != old["u"][0, 0]  # the first step of the next chunk already uses alpha2 = 30
    ref.update(faster)
    _, new = ref.advance(500)
    assert np.array_equal(u[2000:], new["u"][:, 0])  # exactly LiveRun.update at the chunk boundary


def test_kick_load_and_noise_change_the_signals() -> None:
    eng = manual("arm-test2", record_dt=1e-4)
    ref = manual("arm-test2", record_dt=1e-4)
    for e in (eng, ref):
        e.tick(20_000)  # 2 s: on the surface, observer converged
    s = SIGNALS.index("s")

    eng.kick(1, 5.0)
    eng.tick(1)  # the kick lands between chunks, before this step
    ref.tick(1)
    _, d_kick = eng.buffer.window(0.0)
    _, d_ref = ref.buffer.window(0.0)
    assert abs(d_kick[0, -1, s, 1]) > 100 * abs(d_ref[0, -1, s, 1]) + 0.1  # s2 jumps with q̇2
    assert eng.loops[0].X[1, 0] != ref.loops[0].X[1, 0]  # joint 1 moves too, through M(q)

    eng.set_load(2.5)
    ref.set_load(None)
    for e in (eng, ref):
        e.tick(6000)
    t, dk = eng.buffer.window(0.25)
    _, dr = ref.buffer.window(0.25)
    D, D_hat = SIGNALS.index("D"), SIGNALS.index("D_hat")
    # The heavier link shows up in the lumped disturbance, and within 0.6 s the observer follows it.
    assert np.abs(dk[0, :, D, 1] - dr[0, :, D, 1]).max() > 0.05
    assert np.abs(dk[0, :, D_hat, :] - dk[0, :, D, :]).max() < 0.01

    x2m = SIGNALS.index("e2")
    quiet = ref.buffer.window(0.1)[1][0, :, x2m, 0]
    ref.set_noise(0.01)
    ref.tick(1000)
    noisy = ref.buffer.window(0.1)[1][0, :, x2m, 0]
    assert np.std(np.diff(noisy)) > 10 * np.std(np.diff(quiet))
    assert ref.scenario.options.noise_std == 0.01
    with pytest.raises(ScenarioError):
        ref.set_noise(-1.0)
    with pytest.raises(ValueError):
        manual("vdp-test2").set_load(2.0)


def test_desired_trajectory_change_and_validation() -> None:
    eng = manual("arm-test1")
    eng.tick(30_000)
    xd1 = SIGNALS.index("xd1")
    before = eng.last_frame.latest[0]["xd1"].copy()
    eng.set_desired([[{"kind": "const", "amp": 0.3}], [{"kind": "const", "amp": -0.4}]])
    eng.tick(10)
    assert eng.last_frame.latest[0]["xd1"].tolist() == [0.3, -0.4] != before.tolist()
    eng.tick(40_000)  # 4 s later the arm holds the new target
    q = eng.last_frame.latest[0]["x1"]
    assert np.allclose(q, [0.3, -0.4], atol=0.02)
    with pytest.raises(ScenarioError):
        eng.set_desired([[{"kind": "wobble", "amp": 1}], []])
    eng.set_desired(None)
    f = eng.tick(1)
    t = f.t - eng.dt  # the newest sample is the state the last step started from
    assert f.latest[0]["xd1"][0] == pytest.approx(0.35 * np.exp(-4 * t) - 1.4 * np.exp(-t) + 1.25)  # the paper's q1d
    assert eng.k % eng.stride == 1  # that step was a recorded one (every 1 ms)
    assert eng.buffer.window(0.0)[1][0, -1, xd1, 0] == f.latest[0]["xd1"][0]


def test_pause_resume_reset_and_structure_changes() -> None:
    eng = manual("arm-test2")
    eng.tick(5000)
    assert eng.k == 5000
    eng.pause()
    eng.tick(5000)
    assert eng.k == 5000 and not eng.running
    eng.resume()
    eng.tick(100)
    assert eng.k == 5100
    epoch = eng.epoch
    eng.reset()
    f = eng.tick(0)
    assert eng.k == 0 and f.epoch == epoch + 1 and len(eng.buffer) == 0
    # Another plant, or another set of runs, restarts the loops.
    eng.tick(1000)
    eng.update(load_preset("vdp-test3"))
    eng.tick(0)
    assert eng.k == 0 and eng.channels == 1 and len(eng.loops) == 3
    many = apply_overrides(load_preset("vdp-test3"), ["runs[0].x0=1,0"])
    eng.update(replace(many, runs=many.runs * 2))
    eng.tick(0)
    assert len(eng.loops) == MAX_RUNS
    # dt is kept while running (k dt is the loop's clock); a new dt applies after reset.
    eng.update(replace(many, runs=eng.runs, dt=5e-5))
    eng.tick(10)
    assert eng.dt == 1e-4
    eng.reset()
    eng.tick(10)
    assert eng.dt == 5e-5 and eng.t == pytest.approx(5e-4)


def test_divergence_stops_the_loops_and_says_why() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["dt=0.01", "alpha2=300", "beta2=300"])
    eng = LiveEngine(sc, start=False)
    for _ in range(50):
        f = eng.tick(100)
        if f.status != "ok":
            break
    assert f.status == "diverged" and "diverged at t =" in f.message and not f.running
    k = eng.k
    eng.tick(100)
    assert eng.k == k
    eng.reset(load_preset("vdp-test1"))
    assert eng.tick(100).status == "ok"


def test_export_of_the_last_seconds_parses_back(tmp_path) -> None:
    eng = manual("arm-test2")
    eng.tick(35_000)  # 3.5 s, recorded every 1 ms
    traces = eng.traces(2.0)
    assert [tr.label for tr in traces] == ["NFNTSMC-ADO", "NFNTSMC"]
    tr = traces[0]
    assert tr.t[0] == pytest.approx(3.499 - 2.0) and tr.t[-1] == pytest.approx(3.499)
    assert np.allclose(np.diff(tr.t), 1e-3)
    for ext in ("csv", "npz"):
        path = tmp_path / f"live.{ext}"
        write_traces(path, traces)
        back = load_traces(path)
        assert list(back) == ["NFNTSMC-ADO", "NFNTSMC"]
        for label, orig in zip(back, traces):
            assert np.array_equal(back[label]["t"], orig.t)
            for name in SIGNALS:
                assert np.array_equal(back[label][name], orig[name]), (ext, name)
    assert len(traces_to_npz_bytes(traces)) > 1000
    # The buffer is bounded: asking for more than it holds returns what it holds.
    small = LiveEngine(load_preset("vdp-test2"), start=False, buffer_seconds=1.0)
    small.tick(25_000)
    t = small.traces(10.0)[0].t
    assert t[-1] - t[0] == pytest.approx(1.0, abs=2e-3)


# -- the pacing thread ----------------------------------------------------------------------------


@pytest.mark.serial  # paced by the wall clock, with a 5x real-time headroom asserted
def test_thread_keeps_pace_with_the_wall_clock_and_stops() -> None:
    frames = []
    sc = load_preset("arm-test2")
    LiveEngine(sc, lambda f: None, tick_hz=30).close()  # a process's first engine loads the kernel (~0.5 s)
    # The clock starts before the engine: its thread anchors simulated time at its first tick,
    # which may come before the constructor returns (a clock started after it saw t ahead by ms).
    t0 = time.perf_counter()
    eng = LiveEngine(sc, frames.append, tick_hz=30)
    try:
        time.sleep(1.5)
        f = eng.last_frame
        wall = time.perf_counter() - t0
        # Simulated time follows the wall clock: within two ticks of it, never ahead.
        assert wall - 2 / 30 - 0.1 < f.t <= wall + 1e-3
        assert f.stats.pacing == pytest.approx(1.0, abs=0.05)
        assert f.stats.realtime_factor > 5  # CPU headroom: at least 5x faster than real time
        assert 30 <= len(frames) <= 50
    finally:
        eng.close()
    assert not eng.alive
    n = len(frames)
    time.sleep(0.15)
    assert len(frames) == n  # nothing after close
    eng.kick(0, 1.0)  # commands after close are ignored, not an error


def test_thread_applies_commands_at_the_next_chunk() -> None:
    seen = []
    lock = threading.Lock()

    def on_frame(f):
        with lock:
            seen.append(f)

    sc = load_preset("vdp-test2")
    eng = LiveEngine(sc, on_frame)
    try:
        wait_until(lambda: eng.last_frame is not None and eng.last_frame.t > 0.3, what="first chunks")
        eng.update(apply_overrides(sc, ["alpha2=9"]))
        f = wait_until(lambda: eng.last_frame if eng.last_frame.revision == 1 else None, 15.0, "update applied")
        assert eng.scenario.gain("alpha2") == 9.0
        eng.pause()
        wait_until(lambda: not eng.last_frame.running, 15.0, "paused")
        k = eng.k
        time.sleep(0.2)
        assert eng.k == k
        eng.kick(0, 2.0)  # a kick while paused is applied and shown at once
        f = wait_until(lambda: eng.last_frame if eng.last_frame.seq > f.seq + 1 else None, 15.0, "kick frame")
        eng.resume()
        wait_until(lambda: eng.k > k + 1000, 15.0, "resumed")
        eng.reset()
        wait_until(lambda: eng.last_frame.epoch == 2, 15.0, "reset")
        assert eng.t < 0.5
        assert not eng.errors
    finally:
        eng.close()
    assert not eng.alive


# -- the Live tab of a served dashboard -----------------------------------------------------------


def test_live_tab_streams_takes_edits_exports_and_stops_with_the_tab() -> None:
    import csv
    import io

    from tests.support.viser_client import ViserClient

    with served("arm-test2") as dash:
        with ViserClient(dash.port, timeout=10.0) as client:
            app = dash.wait_for_client()
            live = app.live
            wait_until(lambda: app.published >= 1, 20.0, "first result")
            client.set_value(live.switch._impl.uuid, True)
            wait_until(lambda: live.active and live.frames > 15, 10.0, "frames")
            eng = live.engine
            assert eng.labels == ("NFNTSMC-ADO", "NFNTSMC")
            assert set(live.series.handles) == {"e1", "s", "u", "D", "v"}
            # The tab receives the rolling chart data, a few hundred points per line, and it keeps changing.
            s_uuid = live.series.handles["s"]._impl.uuid
            mark = client.mark()
            updates = client.wait_for(
                lambda c: (u := [m.data["updates"]["data"] for m in c.messages("GuiUpdateMessage", after=mark)
                                 if m.data["uuid"] == s_uuid and "data" in m.data["updates"]]) and len(u) >= 3 and u,
                timeout=5.0)
            first, last = updates[0], updates[-1]
            assert 2 * 40 <= len(last[0]) <= 2 * 100  # min/max pairs: a small payload
            assert last[0][-1] > first[0][-1]  # the time axis moves on
            # A gain moved in the Gains tab reaches the running loops.
            app.gains_panel.sliders[("alpha2", 0)].value = 6.0
            wait_until(lambda: eng.scenario.gain("alpha2", 0) == 6.0, 15.0, "gain in the live loops")
            # Kick and load from the buttons, as clicks.
            k = eng.k
            client.set_value(live.kick._impl.uuid, True)
            wait_until(lambda: live.kicks == 1, 15.0, "kick")
            client.set_value(live.load._impl.uuid, True)
            wait_until(lambda: eng.loops[0]._true_m2 == 2.5, 15.0, "load")
            # Export the last 2 s as CSV: a download that parses back to 2 s of both runs.
            live.seconds.value = 2.0
            # The export holds the samples recorded so far, which may trail eng.t by a frame.
            wait_until(lambda: eng.t > 2.6, 15.0, "2.6 s of live run")
            mark = client.mark()
            client.set_value(live.csv._impl.uuid, True)
            start = client.wait_for_message("FileTransferStartDownload", after=mark, timeout=10.0)
            assert start.data["filename"] == "arm-test2-live-last2s.csv"
            uuid, n = start.data["transfer_uuid"], start.data["part_count"]
            parts = client.wait_for(lambda c: (p := [m for m in c.messages("FileTransferPart", after=mark)
                                                     if m.data["transfer_uuid"] == uuid]) and len(p) == n and p,
                                    timeout=10.0)
            text = b"".join(m.data["content"] for m in sorted(parts, key=lambda m: m.data["part_index"])).decode()
            rows = list(csv.DictReader(io.StringIO(text)))
            labels = {r["run"] for r in rows}
            assert labels == {"NFNTSMC-ADO", "NFNTSMC"}
            ts = [float(r["t"]) for r in rows if r["run"] == "NFNTSMC-ADO"]
            assert ts[-1] - ts[0] == pytest.approx(2.0, abs=2e-3) and ts[-1] > 2.5
            assert eng.k > k
            # The desired trajectory, pause / resume and reset, from the widgets.
            live.target.value = (0.4, -0.3)
            live.des_mode.value = "hold"
            wait_until(lambda: eng.last_frame.latest[0]["xd1"].tolist() == [0.4, -0.3], 15.0, "hold target")
            client.set_value(live.pause._impl.uuid, True)
            wait_until(lambda: not eng.running and live.pause.label == "Resume", 15.0, "paused")
            k = eng.k
            time.sleep(0.2)
            assert eng.k == k
            client.set_value(live.pause._impl.uuid, True)
            wait_until(lambda: eng.running and eng.k > k, 15.0, "resumed")
            epoch = eng.epoch
            client.set_value(live.reset._impl.uuid, True)
            wait_until(lambda: eng.epoch == epoch + 1, 15.0, "reset")
            assert eng.scenario.gain("alpha2", 0) == 6.0  # reset keeps the current settings
            # Switching off stops the thread; switching on again starts a new one; closing the tab stops it.
            client.set_value(live.switch._impl.uuid, False)
            wait_until(lambda: not eng.alive and not live.active, 15.0, "stopped")
            client.set_value(live.switch._impl.uuid, True)
            wait_until(lambda: live.active and live.engine.alive, 15.0, "restarted")
            second = live.engine
        wait_until(lambda: not second.alive, 15.0, "live thread stopped with the tab")
        assert not app.live.active
