"""Dashboard latency in a real headless Chromium: first load, and slider release to updated plots.

Starts ``ftsmc serve`` as a subprocess (numba cache warm, as a user would), opens the page once
the server prints its URL, and reports

* first load: seconds from the URL line to the phase-plane plot holding the first results;
* slider latency: for each of ``--n`` drags of a gain slider (mouse down on the thumb, a few
  moves, release), milliseconds from the ``mouseup`` to the moment the plot in view holds the
  result for the released value, timed inside the page (``performance.now()``); p50 and p95;
  and the server's side of it as its status line reports it (simulation, then drawing the plots).

The phase plane (plotly) is detected through its ``layout.datarevision``, which the dashboard
sets to the simulation's revision; the uPlot charts (``--view series``) through viser's
``window.__viserTestpoints`` registry. Run:  python bench/latency.py --preset arm-test2 --n 30
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

from ftsmc.app.figures import CHROMIUM_FLAGS

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = list(CHROMIUM_FLAGS)

# Installed in the page before it loads: records every mouseup and every change of the watched
# plot, with performance.now() stamps, polled once per animation frame.
WATCH_JS = """
window.__lat = {ups: [], changes: [], last: null, view: "%VIEW%"};
window.addEventListener("mouseup", () => window.__lat.ups.push(performance.now()), true);
function __fingerprint() {
  if (window.__lat.view === "phase") {
    const el = document.querySelector(".js-plotly-plot");
    return el && el.layout && el.layout.datarevision !== undefined ? String(el.layout.datarevision) : null;
  }
  const reg = (window.__viserTestpoints || {}).uplots || {};
  const parts = [];
  for (const k of Object.keys(reg).sort()) {
    const d = reg[k].chart.data;
    if (d && d.length > 1 && d[1].length) parts.push(d.length + ":" + d[1][Math.floor(d[1].length / 3)]);
  }
  return parts.length ? parts.join("|") : null;
}
function __poll() {
  const f = __fingerprint();
  if (f !== window.__lat.last) { window.__lat.last = f; window.__lat.changes.push([performance.now(), f]); }
  requestAnimationFrame(__poll);
}
requestAnimationFrame(__poll);
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ftsmc_command() -> list[str]:
    exe = Path(sys.executable).with_name("ftsmc")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("ftsmc")
    if found:
        return [found]
    return [sys.executable, "-c", "import sys; from ftsmc.app.cli import main; sys.exit(main(sys.argv[1:]))"]


class Server:
    """``ftsmc serve`` in a subprocess; ``url_time`` is when its URL line appeared."""

    def __init__(self, preset: str, port: int) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(ftsmc_command() + ["serve", "--host", "127.0.0.1", "--port", str(port),
                                                        "--preset", preset],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        self.url: str | None = None
        self.url_time = 0.0
        self.lines: list[str] = []
        self._ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            if self.url is None and "ftsmc dashboard:" in line:
                self.url_time = time.perf_counter()
                self.url = line.split("ftsmc dashboard:")[1].split()[0]
                self._ready.set()
        self._ready.set()

    def wait(self, timeout: float) -> str:
        if not self._ready.wait(timeout) or self.url is None:
            raise RuntimeError("server did not print its URL:\n" + "\n".join(self.lines[-20:]))
        return self.url

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def slider_thumb(page, label: str, nth: int = 0):
    """The draggable part of the viser slider whose label reads ``label``."""
    target = page.locator("label", has_text=label).nth(nth).get_attribute("for")
    return page.locator(f'[id="{target}"]'), page.locator(f'[id="{target}"] [role="slider"]')


def drag(page, root, thumb, frac: float, steps: int = 4) -> None:
    """Press on the thumb, move to ``frac`` of the track in a few moves, release there."""
    box = root.bounding_box()
    tb = thumb.bounding_box()
    x0, y = tb["x"] + tb["width"] / 2, tb["y"] + tb["height"] / 2
    x1 = box["x"] + frac * box["width"]
    page.mouse.move(x0, y)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x0 + (x1 - x0) * k / steps, y)
        page.wait_for_timeout(30)
    page.mouse.up()


def settle(page, since_change: int, quiet_ms: float = 800.0, give_up_ms: float = 5_000.0) -> None:
    """Wait until the plot changed after change number ``since_change`` and then stayed quiet for
    ``quiet_ms``, or until ``give_up_ms`` after the last mouseup passed without any change."""
    page.wait_for_function(
        f"""() => {{
          const L = window.__lat, c = L.changes, now = performance.now();
          const up = L.ups.length ? L.ups[L.ups.length - 1] : 0;
          if (c.length > {since_change}) return now - c[c.length - 1][0] > {quiet_ms};
          return now - up > {give_up_ms};
        }}""", timeout=give_up_ms + 30_000, polling=50)


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    k = (len(s) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def run(preset: str, n: int, view: str, label: str, play: bool, seed: int, screenshot: str | None) -> dict:
    from playwright.sync_api import sync_playwright

    port = free_port()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1600, "height": 900})
        page.add_init_script(WATCH_JS.replace("%VIEW%", "phase"))
        server = Server(preset, port)
        try:
            url = server.wait(120)
            page.goto(url)
            page.wait_for_function("() => window.__lat.last !== null", timeout=30_000, polling="raf")
            first_load = time.perf_counter() - server.url_time
            if view == "series":
                page.get_by_role("tab", name="Time series").click()
                page.evaluate("() => { window.__lat.view = 'series'; }")
                page.wait_for_function("() => window.__lat.last !== null", timeout=30_000, polling="raf")
            page.get_by_role("tab", name="Gains").click()
            root, thumb = slider_thumb(page, label)
            thumb.wait_for(state="visible", timeout=10_000)
            if play:
                page.get_by_role("button", name="Play").click()
            page.wait_for_timeout(1500)
            rng = random.Random(seed)
            latencies = []
            server_side: list[tuple[float, float]] = []
            frac = 0.5
            for _ in range(n):
                frac = min(0.9, max(0.05, frac + rng.choice([-1, 1]) * rng.uniform(0.1, 0.3)))
                before = page.evaluate("() => [window.__lat.ups.length, window.__lat.changes.length]")
                drag(page, root, thumb, frac)
                settle(page, before[1])
                up, changes = page.evaluate(
                    f"() => [window.__lat.ups[{before[0]}], window.__lat.changes.slice({before[1]})]")
                if not changes:
                    continue  # the release landed on the value already shown: nothing to update
                latencies.append(max(0.0, changes[-1][0] - up))
                # the status line's own figures for the shown result (the server's side of the wait)
                said = page.evaluate("() => (document.body.innerText.match(/simulated in ([0-9.]+) s, drawn in "
                                     "([0-9.]+) s/) || []).slice(1).map(Number)")
                if len(said) == 2:
                    server_side.append((1e3 * said[0], 1e3 * said[1]))
            if screenshot:
                page.screenshot(path=screenshot)
        finally:
            browser.close()
            server.stop()
    return {"first_load_s": first_load, "latencies_ms": latencies, "server_ms": server_side}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="arm-test2")
    ap.add_argument("--n", type=int, default=30, help="number of slider drags")
    ap.add_argument("--view", choices=("phase", "series"), default="phase", help="which plot to watch")
    ap.add_argument("--slider", default="α2", help="label of the slider to drag (first match)")
    ap.add_argument("--play", action="store_true", help="keep the 3D playback running meanwhile")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--screenshot", default=None, help="save a screenshot at the end")
    args = ap.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} not found", file=sys.stderr)
        return 2
    res = run(args.preset, args.n, args.view, args.slider, args.play, args.seed, args.screenshot)
    lat = res["latencies_ms"]
    print(f"preset {args.preset}, view {args.view}, playback {'on' if args.play else 'off'}")
    print(f"first load with first results: {res['first_load_s']:.2f} s after the URL was printed")
    if lat:
        print(f"slider release -> updated plot, {len(lat)} drags: p50 {statistics.median(lat):.0f} ms, "
              f"p95 {percentile(lat, 0.95):.0f} ms, max {max(lat):.0f} ms")
        sim = [a for a, _ in res["server_ms"]]
        drawn = [b for _, b in res["server_ms"]]
        if sim:
            print(f"the server's status line (simulated / drawn, 10 ms resolution): simulated p50 "
                  f"{statistics.median(sim):.0f} ms, p95 {percentile(sim, 0.95):.0f} ms; drawn p50 "
                  f"{statistics.median(drawn):.0f} ms, p95 {percentile(drawn, 0.95):.0f} ms")
    else:
        print("no slider drag changed the plot")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
