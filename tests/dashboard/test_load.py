"""Load and faults: ten tabs storm a gain slider while a fresh tab connects and another drops.

The real dashboard (``warm_up()`` then ``Dashboard(...)``, what ``ftsmc serve`` runs) starts in a
subprocess on a free loopback port, so its memory is its own (``/proc/<pid>/status`` VmRSS) and
everything it prints is captured. A few lines around it print the per-tab counters the test
reads (requests, results drawn, simulations started and abandoned) a few times per second.

Ten headless tabs (tests/support/viser_client.py, each sends the camera so its per-tab GUI is built)
start on ``vdp-test1`` with the duration set to 2 s (dt 1e-4: 20 000 steps, three runs, about
60 ms of kernel time per simulation). Each then sends 100 updates per second of the alpha2
slider for 10 s (a browser sends at most 20: it throttles to 50 ms), ending on a value of its
own. During the storm a fresh tab connects twice (3 s and 7 s in), and an eleventh storming tab
drops without a close frame (5 s in). Checked: the fresh tabs get their GUI within 2 s; the
server's RSS grows by less than 100 MB; it logs no exception; every tab ends showing the
metrics and bounds of its own last value (compared with the same scenario simulated here: the
kernel is deterministic); the dropped tab's state is released and the others still get results.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ftsmc.app.dashboard.model.state import EditableScenario
from ftsmc.app.views.metrics import bounds_html, metrics_html
from ftsmc.core import load_preset, simulate_all
from tests.support.chromium import ARTIFACTS
from tests.support.viser_client import ViserClient

# serial: the storm measures latency, CPU and memory; another test beside it would be in the numbers
pytestmark = [pytest.mark.load, pytest.mark.serial, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
PRESET = "vdp-test1"
T_FINAL = 2.0
CLIENTS = 10
RATE = 100.0  # updates per second per tab
STORM = 10.0  # seconds
FRESH_AT = (3.0, 7.0)  # s into the storm: a new tab connects
DROP_AT = 5.0  # s into the storm: the extra storming tab drops
FRESH_LIMIT = 2.0  # s: the requirement
RSS_LIMIT_MB = 100.0  # the requirement
GAIN = "alpha2"
SYMBOL = "α2"

DRIVER = r"""
import faulthandler, json, signal, sys, threading, time
from ftsmc.app.dashboard.server import Dashboard, warm_up

faulthandler.register(signal.SIGUSR1, all_threads=True)  # the test asks for stacks when a tab is late

warm_up()
dash = Dashboard("127.0.0.1", int(sys.argv[1]), sys.argv[2])
print(f"READY {dash.port}", flush=True)
stop = threading.Event()
threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()

def status():
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "Threads"):
                out[key] = int(value.split()[0])
    return out

end = time.monotonic() + float(sys.argv[3])
while not stop.is_set() and time.monotonic() < end:
    apps = {}
    for cid, app in list(dash.apps.items()):
        last = app.last
        apps[str(cid)] = {
            "requests": app.requests, "published": app.published, "idle": app.worker.idle(),
            "started": app.worker.simulations_started, "abandoned": app.worker.abandoned,
            "t_final": last.scenario.t_final if last else None,
            "gain": last.scenario.gain(sys.argv[4], 0) if last else None,
            "current": last is not None and not app.worker.is_stale(last.rev),
        }
    s = status()
    queued = dash.server._thread_executor._work_queue.qsize()  # viser's callback pool (private; a diagnostic)
    print("STATS " + json.dumps({"t": time.monotonic(), "rss_kb": s["VmRSS"], "threads": s["Threads"],
                                 "queued": queued, "apps": apps}),
          flush=True)
    stop.wait(0.2)
dash.stop()
print("STOPPED", flush=True)
"""


def cpu_seconds(pid: int) -> float:
    """User plus system CPU time of a process so far."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """The dashboard in a subprocess; ``stats`` holds every STATS sample, ``lines`` everything else."""

    def __init__(self) -> None:
        self.port = free_port()
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-c", DRIVER, str(self.port), PRESET, "600", GAIN], cwd=ROOT, env=env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self.stats: list[dict] = []
        self._ready = threading.Event()
        self._cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            with self._cond:
                if line.startswith("STATS "):
                    self.stats.append(json.loads(line[6:]))
                else:
                    self.lines.append(line)
                    if line.startswith("READY"):
                        self._ready.set()
                self._cond.notify_all()
        self._ready.set()

    def wait_ready(self, timeout: float) -> None:
        if not self._ready.wait(timeout) or self.proc.poll() is not None:
            raise RuntimeError("dashboard did not start:\n" + "\n".join(self.lines[-30:]))

    def latest(self) -> dict:
        with self._cond:
            return self.stats[-1]

    def wait_stats(self, predicate, timeout: float, what: str) -> dict:
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                if self.stats and predicate(self.stats[-1]):
                    return self.stats[-1]
                left = end - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    raise TimeoutError(f"server: no {what} within {timeout} s; last: {self.stats[-1:]}")
                self._cond.wait(min(left, 0.5))

    def rss_mb(self, since: float = 0.0) -> list[float]:
        with self._cond:
            return [s["rss_kb"] / 1024 for s in self.stats if s["t"] >= since]

    def stop(self) -> None:
        try:
            if self.proc.stdin:
                self.proc.stdin.close()
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)


def metrics_element(c: ViserClient):
    for el in c.elements(type="html"):
        if "Measured against the bounds" in (el.content or ""):
            return el
    return None


def bounds_element(c: ViserClient):
    for el in c.elements(type="html"):
        if "Theorem 2 bounds" in (el.content or ""):
            return el
    return None


def gui_built(c: ViserClient) -> bool:
    """The tab's controls and plot panels exist: gain slider, timing box, metrics and bounds."""
    return (c.try_find(SYMBOL, type="slider") is not None and c.try_find("duration (s)") is not None
            and bounds_element(c) is not None and any(el.kind == "html" for el in c.elements()))


def expected_views(value: float) -> tuple[str, str]:
    """The metrics and bounds HTML a tab should show for ``alpha2 = value`` (simulated here)."""
    m = EditableScenario.from_scenario(load_preset(PRESET))
    m.set_timing(t_final=T_FINAL)
    m.set_gain(GAIN, 0, value)
    sc = m.to_scenario(for_ui=True)
    return metrics_html(sc, simulate_all(sc)), bounds_html(sc)


def storm_values(k: int, n: int) -> float:
    return round(1.0 + ((7 * n + 13 * k) % 150) / 10.0, 1)


def final_value(k: int) -> float:
    return 1.55 + 0.5 * k  # distinct per tab and never drawn by storm_values (one decimal)


@pytest.fixture(scope="module")
def storm():
    """Run the whole scenario once; the tests below check what it measured."""
    server = Server()
    clients: list[ViserClient] = []
    fresh: list[ViserClient] = []
    res: dict = {"fresh_gui_s": []}
    try:
        server.wait_ready(180)
        for _ in range(CLIENTS + 1):
            c = ViserClient(server.port, timeout=30)
            clients.append(c)
            c.wait_for(gui_built, timeout=60, what="the tab's GUI")
        for c in clients:
            c.set_value("duration (s)", T_FINAL)
        server.wait_stats(lambda s: len(s["apps"]) == CLIENTS + 1 and all(
            a["idle"] and a["current"] and a["t_final"] == T_FINAL for a in s["apps"].values()),
            timeout=120, what="first results at the short duration")
        for c in clients:
            c.wait_for(lambda c: metrics_element(c) is not None, timeout=60, what="the first metrics")
        time.sleep(1.5)  # idle samples for the baseline
        res["rss_before_mb"] = max(server.rss_mb(since=time.monotonic() - 1.0))
        before = server.latest()
        res["threads_before"] = before["threads"]
        requests_before = sum(a["requests"] for a in before["apps"].values())
        victim = clients[-1]
        stormers = clients[:CLIENTS]
        metrics_uuid = {id(c): metrics_element(c).uuid for c in stormers}
        updates_before = {id(c): c.element(metrics_uuid[id(c)]).update_count for c in stormers}

        sent = [0] * (CLIENTS + 1)
        last_value: list[float | None] = [None] * (CLIENTS + 1)
        errors: list[str] = []
        stop = threading.Event()
        drop = threading.Event()
        t_start = time.monotonic()
        cpu_start = (time.process_time(), cpu_seconds(server.proc.pid), os.getloadavg()[0])

        def pump(k: int, c: ViserClient) -> None:
            slider = c.find(SYMBOL, type="slider").uuid
            n, t_next = 0, time.monotonic()
            try:
                while not stop.is_set() and not (c is victim and drop.is_set()):
                    v = storm_values(k, n)
                    c.set_value(slider, v)
                    sent[k] += 1
                    last_value[k] = v
                    n += 1
                    t_next += 1.0 / RATE
                    delay = t_next - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
                if c is not victim:
                    c.set_value(slider, final_value(k))  # the storm's last update: a value of its own
                    sent[k] += 1
                    last_value[k] = final_value(k)
            except Exception as exc:  # reported by the test, not swallowed
                errors.append(f"tab {k}: {type(exc).__name__}: {exc}")

        threads = [threading.Thread(target=pump, args=(k, c), daemon=True) for k, c in enumerate(clients)]
        for t in threads:
            t.start()
        events = sorted([(at, "fresh") for at in FRESH_AT] + [(DROP_AT, "drop")])
        for at, what in events:
            time.sleep(max(0.0, t_start + at - time.monotonic()))
            if what == "drop":
                drop.set()
                victim.close(abrupt=True)
                res["drop_t"] = time.monotonic()
                res["marks_at_drop"] = {id(c): c.mark() for c in stormers}
                continue
            t0 = time.monotonic()
            late = threading.Timer(FRESH_LIMIT, lambda: server.proc.send_signal(signal.SIGUSR1))
            late.start()  # stacks of every server thread land in the log if the tab is late
            f = ViserClient(server.port, timeout=30)
            fresh.append(f)
            f.wait_for(gui_built, timeout=60, what="the fresh tab's GUI")
            late.cancel()
            res["fresh_gui_s"].append(time.monotonic() - t0)
            res.setdefault("fresh_alpha2", []).append(f.find(SYMBOL, type="slider").value)
        time.sleep(max(0.0, t_start + STORM - time.monotonic()))
        stop.set()
        for t in threads:
            t.join(30)
        t_end = time.monotonic()
        res["storm_s"] = t_end - t_start
        # Who used the two cores during the storm: this process (the eleven tabs), the server, the rest.
        res["cpu_tabs_s"] = time.process_time() - cpu_start[0]
        res["cpu_server_s"] = cpu_seconds(server.proc.pid) - cpu_start[1]
        res["load_avg_1min"] = [cpu_start[2], os.getloadavg()[0]]
        res["sent"] = sent[:CLIENTS]
        res["victim_sent"] = sent[CLIENTS]
        res["errors"] = errors
        res["rss_storm_peak_mb"] = max(server.rss_mb(since=t_start))
        with server._cond:
            res["pool_queue_max"] = max(st["queued"] for st in server.stats if st["t"] >= t_start)

        # Every tab ends on its own last value: the server's counters, then what the tab shows.
        finals = {final_value(k) for k in range(CLIENTS)}
        after = server.wait_stats(
            lambda s: sorted(a["gain"] for a in s["apps"].values() if a["gain"] in finals) == sorted(finals)
            and all(a["idle"] and a["current"] for a in s["apps"].values()),
            timeout=120, what="every tab's last update simulated")
        res["drain_s"] = time.monotonic() - t_end
        res["apps_after"] = len(after["apps"])
        res["handled"] = sum(a["requests"] for a in after["apps"].values()) - requests_before
        res["abandoned"] = sum(a["abandoned"] for a in after["apps"].values())
        res["shown"] = []
        for k, c in enumerate(stormers):
            want_metrics, want_bounds = expected_views(final_value(k))
            uuid = metrics_uuid[id(c)]
            c.wait_for(lambda c: (c.element(uuid).content == want_metrics
                                  and bounds_element(c) is not None and bounds_element(c).content == want_bounds),
                       timeout=60, what=f"tab {k}'s own last result")
            res["shown"].append(k)
        res["show_s"] = time.monotonic() - t_end
        res["results_received"] = [c.element(metrics_uuid[id(c)]).update_count - updates_before[id(c)]
                                   for c in stormers]
        res["results_after_drop"] = [
            sum(1 for m in c.messages("GuiUpdateMessage", after=res["marks_at_drop"][id(c)])
                if m.data.get("uuid") == metrics_uuid[id(c)]) for c in stormers]
        res["alive_after"] = [not c.closed for c in stormers + fresh]
        time.sleep(1.0)
        res["rss_after_mb"] = server.rss_mb()[-1]
        res["rss_max_mb"] = max(server.rss_mb(since=t_start))
        res["threads_after"] = server.latest()["threads"]
    finally:
        for c in clients + fresh:
            try:
                c.close()
            except Exception:
                pass
        server.stop()
    res["log"] = list(server.lines)
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "load-server.log").write_text("\n".join(res["log"]) + "\n")  # stacks if a tab was late
    res["closed_tab_notes"] = sum("Warning" in line for line in res["log"])
    res["exit_code"] = server.proc.returncode
    figures = json.dumps({k: v for k, v in res.items() if k not in ("log", "marks_at_drop")}, default=str)
    (ARTIFACTS / "load-figures.json").write_text(figures + "\n")
    print("\nload figures: " + figures)
    return res


def test_every_tab_storms_at_the_full_rate(storm) -> None:
    assert storm["errors"] == []
    for n in storm["sent"]:
        assert n >= 0.9 * RATE * STORM  # ~1000 updates per tab in 10 s
    assert storm["storm_s"] < STORM + 5
    assert storm["handled"] >= 1  # the server simulated the storm's updates (counted in the report)


def test_a_fresh_tab_gets_its_gui_within_2_s_during_the_storm(storm) -> None:
    assert len(storm["fresh_gui_s"]) == len(FRESH_AT)
    assert max(storm["fresh_gui_s"]) < FRESH_LIMIT, (storm["fresh_gui_s"], "server log with stacks: artifacts/load-server.log")
    # Its own state: the preset's value, untouched by the ten storming tabs.
    assert storm["fresh_alpha2"] == [load_preset(PRESET).gain(GAIN)] * len(FRESH_AT)


def test_server_memory_stays_bounded(storm) -> None:
    growth = storm["rss_max_mb"] - storm["rss_before_mb"]
    assert growth < RSS_LIMIT_MB, (storm["rss_before_mb"], storm["rss_max_mb"])


def test_each_tab_ends_showing_the_result_of_its_own_last_update(storm) -> None:
    assert storm["shown"] == list(range(CLIENTS))
    assert all(n >= 1 for n in storm["results_received"])


def test_a_tab_that_drops_mid_storm_does_not_disturb_the_others(storm) -> None:
    assert storm["victim_sent"] > 0.9 * RATE * DROP_AT * 0.9
    assert all(storm["alive_after"])
    assert all(n >= 1 for n in storm["results_after_drop"])  # the others still got results
    assert storm["apps_after"] == CLIENTS + len(FRESH_AT)  # the dropped tab's state was released


#: viser's one-shot note (per tab) when a handle of a tab that has just gone is written to. A tab
#: that drops mid-storm can be inside an edit when viser closes its buffer, a moment before the
#: disconnect callback marks the app closed; the write is dropped, nothing leaks (the app is
#: removed, its worker stopped). Any other warning, and any exception, fails.
CLOSED_TAB_NOTE = "UserWarning: Queued a GuiUpdateMessage on a closed connection"


def test_the_server_logs_no_exception(storm) -> None:
    log = "\n".join(storm["log"])
    for word in ("Traceback", "Exception", "Error"):
        assert word not in log, log[-3000:]
    notes = [line for line in storm["log"] if "Warning" in line]
    assert all(CLOSED_TAB_NOTE in line for line in notes), notes
    assert len(notes) <= CLIENTS + 1 + len(FRESH_AT)  # at most once per tab that closed
    assert storm["exit_code"] == 0
