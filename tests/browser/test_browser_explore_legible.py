"""Issue 25 in a real headless Chromium: on both plants a drawn map brings the camera to a height
field at least a third of the 3D view wide; a cell clicked at its screen position is named, then
loaded (the sliders at its gains); the heatmap is drawn without the seconds of dead time the 3D
field's first drawing used to add (that drawing's own main-thread task is printed, not bounded:
it depends on the GPU, and headless Chromium has none). Screenshots at 1600x900 and 1280x720 go to artifacts/."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.browser.test_browser_explore import _pixel
from tests.support.chromium import open_dashboard, shot
from tests.support.dash_tabs import served, wait_until

# serial: the heatmap's delay after the map's end is timed (under 1 s)
pytestmark = [pytest.mark.browser, pytest.mark.serial, pytest.mark.timeout(400)]

#: The 3D view: the canvas's part between the controls and the plots panel (both overlay it).
VIEW_JS = """() => {
  let best = null, area = 0;
  for (const c of document.querySelectorAll('canvas')) {
    const r = c.getBoundingClientRect();
    if (r.width * r.height > area) { area = r.width * r.height; best = r; }
  }
  return {x: best.x, y: best.y, width: best.width, height: best.height};
}"""
LONG_TASKS_JS = """() => { window.__ftsmcLong = [];
  new PerformanceObserver(l => { for (const e of l.getEntries()) window.__ftsmcLong.push([e.startTime, e.duration]); })
    .observe({entryTypes: ['longtask']}); window.__ftsmcHeat = null;
  const poll = () => { if (window.__ftsmcHeat === null && [...document.querySelectorAll('.js-plotly-plot')].some(
      el => el.data && el.data.some(t => t.type === 'heatmap'))) window.__ftsmcHeat = performance.now();
    setTimeout(poll, 10); }; poll(); }"""


# Each plant once, at the two screen sizes (the arm at 1600x900 repeated the Van der Pol case).
@pytest.mark.parametrize("preset,size", [("vdp-test1", (1600, 900)), ("arm-test1", (1280, 720))])
def test_the_map_is_framed_large_clickable_and_without_dead_time(browser, preset, size) -> None:
    from ftsmc.app.dashboard.scene.heightfield import ORIGIN, SIZE

    with served(preset) as dash:
        context, page = open_dashboard(browser, dash.url, width=size[0], height=size[1])
        app = dash.apps[max(dash.apps)]
        ex = app.explore
        page.get_by_role("tab", name="Explore").click()
        ex.cells.value = 5
        page.evaluate(LONG_TASKS_JS)
        page.wait_for_timeout(300)
        t0_page = page.evaluate("() => performance.now()")
        t0 = time.monotonic()
        page.get_by_role("button", name="Draw map").click()
        wait_until(lambda: ex.maps_done == 1, 180, "the map")
        t_done = time.monotonic() - t0
        page.wait_for_function("() => window.__ftsmcHeat !== null", timeout=30_000)
        wait_until(lambda: ex.field_pose is not None, 15, "the map framed")
        pos, _ = ex.field_pose
        wait_until(lambda: np.allclose(app.client.camera.position, pos, atol=1e-3), 15, "the camera over the map")
        page.wait_for_timeout(2500)  # the bars and labels render
        heat_after = (page.evaluate("() => window.__ftsmcHeat") - t0_page) / 1000 - t_done
        longest = max([d for s, d in page.evaluate("() => window.__ftsmcLong") if s > t0_page] or [0.0]) / 1000
        print(f"{preset} {size}: heatmap drawn {heat_after:+.2f} s after the map's end; longest main-thread task {longest:.2f} s")
        # the heatmap used to wait for the 3D field's first drawing (seconds of the browser's main
        # thread, under software WebGL more): it is sent first now and drawn as the last cell ends
        assert heat_after < 1.0
        shot(page, f"browser-explore-legible-{preset}-{size[0]}x{size[1]}")
        # the field's on-screen size: its front corners projected through the browser's camera
        box = page.evaluate(VIEW_JS)
        h = SIZE / 2
        corners = [ORIGIN + np.array([sx * h, sy * h, 0.0]) for sx in (-1, 1) for sy in (-1, 1)]
        px = np.array([_pixel(app.client.camera, c, box) for c in corners])
        width = px[:, 0].max() - px[:, 0].min()
        panel = page.evaluate("() => { const p = [...document.querySelectorAll('.js-plotly-plot')]"
                              ".map(e => e.getBoundingClientRect()).filter(r => r.width > 0); "
                              "return p.length ? Math.min(...p.map(r => r.x)) : innerWidth; }")
        visible = box["width"] if panel <= box["x"] else min(box["width"], panel - box["x"])
        print(f"field {width:.0f} px wide of a {box['width']:.0f} px canvas ({visible:.0f} px left of the plots)")
        assert width >= box["width"] / 3
        assert 0 <= px[:, 0].min() and px[:, 0].max() <= panel + 1, "the field is not hidden under the plots panel"
        # a click at a cell's screen position names it, a second loads it; the sliders follow
        res, field = ex.result, ex.field.field
        ix, iy = 2, 0
        k = iy * field.nx + ix
        top = ORIGIN + np.array([field.centres[k][0], field.centres[k][1], field.heights[k] * 0.999])
        x, y = _pixel(app.client.camera, top, box)
        page.mouse.click(x, y)
        wait_until(lambda: ex.field.selected == (ix, iy), 15, "the cell named")
        assert f"{res.x.name} = {res.x.values[ix]:.4g}" in ex.field.selection.text
        page.wait_for_timeout(800)
        shot(page, f"browser-explore-legible-{preset}-{size[0]}x{size[1]}-named")
        page.mouse.click(x, y)
        want_x, want_y = float(res.x.values[ix]), float(res.y.values[iy])
        wait_until(lambda: app.gains_panel.sliders[(res.x.name, 0)].value == want_x
                   and app.gains_panel.sliders[(res.y.name, 0)].value == want_y, 15, "the sliders at the cell's gains")
        context.close()
