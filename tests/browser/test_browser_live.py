"""Live mode and the tour in a real headless Chromium (Playwright), clicked like a user would.

* the live switch streams: the 3D view changes between two screenshots and the live chart's data
  in the page changes;
* Kick knocks the sliding variable off zero (seen in the chart data the page holds);
* the tour's Next loads another scenario and shows another text.

Screenshots go to artifacts/ (gitignored). Without /usr/bin/chromium the tests are skipped,
unless FTSMC_REQUIRE_BROWSER is set: then they fail.
"""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

from ftsmc.app.dashboard.tour.steps import STEPS
from tests.support.chromium import shot
from tests.support.dash_tabs import served

# serial: the live run is paced by the wall clock; beside another test it fell behind (the kick's
# transient was missed)
pytestmark = [pytest.mark.browser, pytest.mark.serial, pytest.mark.timeout(180)]

# Data of one uPlot chart in the page, by element uuid (viser's e2e testpoint registry).
UPLOT_JS = """(uuid) => {
  const reg = (window.__viserTestpoints || {}).uplots || {};
  const c = reg[uuid];
  if (!c || !c.chart.data || c.chart.data.length < 2) return null;
  return c.chart.data.map((col) => Array.from(col, (v) => (v === null || Number.isNaN(v) ? null : v)));
}"""


@pytest.fixture(scope="module")
def dash(browser):
    with served("arm-test2") as d:
        yield d


@pytest.fixture(scope="module")
def page(dash, browser):
    """One tab for the module's tests, in order (a page load under software WebGL takes seconds)."""
    context = browser.new_context(viewport={"width": 1600, "height": 900}, accept_downloads=True)
    pg = context.new_page()
    before = set(dash.apps)
    pg.goto(dash.url)
    end = time.monotonic() + 30
    while not set(dash.apps) - before:
        assert time.monotonic() < end, "no tab connected"
        time.sleep(0.05)
    app = dash.apps[next(iter(set(dash.apps) - before))]
    pg.get_by_role("tab", name="Live").first.wait_for(timeout=30_000)
    pg.wait_for_timeout(1000)  # the first results and the 3D scene
    yield pg, app
    context.close()


def canvas_shot(page, name: str) -> np.ndarray:
    """Save a screenshot to artifacts/ and return the 3D canvas's pixels cut out of it."""
    from PIL import Image  # noqa: PLC0415 - Pillow comes with viser

    png = shot(page, name)
    box = page.locator("canvas").first.bounding_box()
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    x0, y0 = int(box["x"]), int(box["y"])
    return img[y0:y0 + int(box["height"]), x0:x0 + int(box["width"])]


def start_live(page, app) -> None:
    page.get_by_role("tab", name="Live", exact=True).click()
    page.get_by_role("tab", name="Live charts").click()
    if not app.live.active:
        page.get_by_text("Live mode", exact=True).click()
    end = time.monotonic() + 10
    while not (app.live.active and app.live.frames > 10):
        assert time.monotonic() < end, "live mode did not start streaming"
        time.sleep(0.05)


def chart(page, app, key: str, timeout_ms: float = 10_000) -> list:
    uuid = app.live.series.handles[key]._impl.uuid if key in app.live.series.handles else None
    page.wait_for_function(f"() => {{ const f = {UPLOT_JS}; return f({uuid!r}) !== null; }}", timeout=timeout_ms)
    return page.evaluate(UPLOT_JS, uuid)


def test_live_switch_streams_the_arm_and_the_charts(page) -> None:
    pg, app = page
    start_live(pg, app)
    pg.wait_for_timeout(300)
    first = chart(pg, app, "e1")
    a = canvas_shot(pg, "live-streaming-1")
    pg.wait_for_timeout(1200)
    b = canvas_shot(pg, "live-streaming-2")
    second = chart(pg, app, "e1")
    changed = np.any(np.abs(a - b) > 30, axis=-1)
    assert changed.sum() > 200, "the 3D view did not change while live"
    assert first[0][-1] is not None and second[0][-1] > first[0][-1] + 0.8  # the time axis moved on
    assert second[1] != first[1]
    assert "running" in app.live.status.content and "pacing" in app.live.status.content


def test_kick_knocks_s_off_the_surface(page) -> None:
    pg, app = page
    start_live(pg, app)
    end = time.monotonic() + 10
    while app.live.engine.t < 2.5:  # past the reaching phase: s is near zero
        assert time.monotonic() < end, "the live run did not reach t = 2.5 s"
        time.sleep(0.05)
    s_before = chart(pg, app, "s")
    tail_before = np.nanmax(np.abs(np.array(s_before[1][-20:], dtype=float)))
    pg.get_by_role("button", name="Kick").click()
    end = time.monotonic() + 5
    while app.live.kicks == 0:
        assert time.monotonic() < end, "the Kick click did not arrive"
        time.sleep(0.02)
    pg.wait_for_timeout(600)
    s_after = chart(pg, app, "s")
    canvas_shot(pg, "live-after-kick")
    tail_after = np.nanmax(np.abs(np.array(s_after[1][-40:], dtype=float)))
    assert tail_after > 10 * tail_before + 0.05, (tail_before, tail_after)
    pg.get_by_text("Live mode", exact=True).click()  # off again: the batch scene comes back
    end = time.monotonic() + 5
    while app.live.active:
        assert time.monotonic() < end, "live mode did not switch off"
        time.sleep(0.02)


def test_tour_next_changes_the_scenario_and_the_text(page) -> None:
    pg, app = page
    pg.get_by_role("tab", name="Tour").click()
    pg.get_by_role("button", name="Start the tour").click()
    pg.get_by_text(f"step 1 of {len(STEPS)}").wait_for(timeout=10_000)
    # The explanation waits for the prediction (predict first): reveal it, then it shows.
    pg.get_by_role("button", name="Reveal the answer").click(timeout=20_000)
    pg.get_by_text("one time bound for every initial state", exact=False).first.wait_for(timeout=20_000)
    assert app.model.base.name == STEPS[0].preset
    pg.get_by_role("button", name="Next").click()
    pg.get_by_text(f"step 2 of {len(STEPS)}").wait_for(timeout=10_000)
    pg.get_by_role("button", name="Reveal the answer").click(timeout=20_000)
    pg.get_by_text("three laws", exact=False).first.wait_for(timeout=20_000)
    end = time.monotonic() + 10
    while app.model.base.name != STEPS[1].preset:
        assert time.monotonic() < end, "Next did not load step 2's preset"
        time.sleep(0.05)
    pg.wait_for_timeout(1500)
    canvas_shot(pg, "tour-step-2")
    assert pg.get_by_text("one time bound for every initial state", exact=False).count() == 0
