"""The Explore tab's gain map in a real headless Chromium: click to coarse map drawn, and to the full map.

Starts ``ftsmc serve --preset vdp-test1`` (numba cache warm, as a user would), opens the Explore
tab, sets *cells per axis* to ``--cells`` (20), and for each of ``--n`` maps clicks *Draw map*
(``--no-3d``: with the 3D height field hidden) and reports, timed inside the page
(``performance.now()``) from the click:

* coarse: the heatmap first holds the new map's values (the coarse pass, every cell drawn from
  its nearest simulated one: core/gainmap.py's ``run_map_refined``);
* full: the heatmap holds the refined map (its values changed a second time, and the status line
  says the map finished).

Targets (the issue "instant feel", part 3): a 20x20 vdp-test1 map first drawn in full within 1 s
and finished within 3 s. Run:  python bench/explore.py --n 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.latency import CHROMIUM, CHROMIUM_ARGS, Server, free_port  # noqa: E402

# Records every change of the Explore heatmap's z values (the plot whose first trace is a heatmap).
WATCH_JS = """
window.__map = {changes: [], last: null};
function __heat() {
  for (const el of document.querySelectorAll(".js-plotly-plot")) {
    const d = el.data;
    if (d && d.length && d[0].type === "heatmap" && d[0].z) return JSON.stringify(d[0].z).length + ":" +
      JSON.stringify(d[0].z).slice(0, 400);
  }
  return null;
}
function __poll() {
  const f = __heat();
  if (f !== window.__map.last) { window.__map.last = f; window.__map.changes.push(performance.now()); }
  requestAnimationFrame(__poll);
}
requestAnimationFrame(__poll);
"""


def run(n: int, cells: int, preset: str, field: bool = True) -> list[tuple[float, float]]:
    from playwright.sync_api import sync_playwright

    port = free_port()
    out: list[tuple[float, float]] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1600, "height": 900})
        page.add_init_script(WATCH_JS)
        server = Server(preset, port)
        try:
            page.goto(server.wait(120))
            page.wait_for_function("() => document.querySelector('.js-plotly-plot') !== null", timeout=60_000)
            page.get_by_role("tab", name="Explore").click()
            label = page.locator("label", has_text="cells per axis").first
            thumb = page.locator(f'[id="{label.get_attribute("for")}"] [role="slider"]')
            thumb.click()
            thumb.press("Home")
            for _ in range(cells - 4):  # the slider's minimum is 4 cells, one step per press
                thumb.press("ArrowRight")
            if not field:
                page.get_by_label("Height field in 3D").uncheck()
            page.wait_for_timeout(500)
            button = page.get_by_role("button", name="Draw map")
            for k in range(n):
                seen = page.evaluate("() => window.__map.changes.length")
                t0 = page.evaluate("() => performance.now()")
                button.click()
                page.wait_for_function(f"() => window.__map.changes.length >= {seen + 2}", timeout=120_000)
                page.wait_for_function("() => /cells, [0-9,]+ steps in/.test(document.body.innerText)",
                                       timeout=120_000)
                page.wait_for_timeout(300)
                changes = page.evaluate(f"() => window.__map.changes.slice({seen})")
                out.append((changes[0] - t0, changes[-1] - t0))
                print(f"  map {k + 1}: coarse drawn after {out[-1][0]:.0f} ms, full after {out[-1][1]:.0f} ms "
                      f"(load average {os.getloadavg()[0]:.2f})", flush=True)
                page.wait_for_timeout(1000)
        finally:
            browser.close()
            server.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=5, help="maps to draw")
    ap.add_argument("--cells", type=int, default=20, help="cells per axis (4 to 40)")
    ap.add_argument("--preset", default="vdp-test1")
    ap.add_argument("--no-3d", action="store_true", help="untick *Height field in 3D* first")
    args = ap.parse_args(argv)
    if not Path(CHROMIUM).exists():
        print(f"{CHROMIUM} not found", file=sys.stderr)
        return 2
    print(f"{args.preset}, {args.cells} x {args.cells} maps in the Explore tab, load average {os.getloadavg()[0]:.2f}")
    t0 = time.perf_counter()
    res = run(args.n, args.cells, args.preset, field=not args.no_3d)
    coarse, full = [a for a, _ in res], [b for _, b in res]
    print(f"coarse map drawn: median {statistics.median(coarse):.0f} ms (target 1000); full map: median "
          f"{statistics.median(full):.0f} ms (target 3000); {time.perf_counter() - t0:.0f} s in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
