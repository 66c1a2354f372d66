"""In Chromium: before the kernel is ready the page reads (Learn tab, tour, presets, the preparing
line) and shows no plot; once it is ready the first plot appears (issue 24, item 1).

Deterministic, not timed: the kernel's preparation is a step the test blocks and releases
(:func:`ftsmc.app.dashboard.server.start`'s ``prepare``)."""

from __future__ import annotations

import io
import threading

import pytest

from ftsmc.app.dashboard import server
from ftsmc.app.dashboard.runtime.kernel_gate import KERNEL
from tests.support.chromium import REVISION_JS, shot

# serial: a start-up, timed against the kernel's warm-up
pytestmark = [pytest.mark.browser, pytest.mark.serial, pytest.mark.timeout(180)]


def test_the_page_reads_before_the_kernel_and_plots_once_it_is_ready(browser) -> None:
    server.warm_kernel()  # numba itself is warm: the gate is what is under test
    go, entered = threading.Event(), threading.Event()

    def prepare(cached: bool | None) -> float:
        entered.set()
        assert go.wait(120)
        return 0.1

    dash, thread = server.start("127.0.0.1", 0, "arm-test2", prepare=prepare, out=io.StringIO())
    context = browser.new_context(viewport={"width": 1600, "height": 900})
    try:
        assert entered.wait(10)
        page = context.new_page()
        page.goto(dash.url)
        page.get_by_text("Compiling the simulation kernel").or_(page.get_by_text("Loading the simulation kernel")) \
            .first.wait_for(timeout=60_000)
        assert "so far" in page.get_by_text("simulation kernel").first.inner_text()
        page.get_by_role("tab", name="Learn").first.click()
        page.get_by_text("three regions").first.wait_for(timeout=30_000)  # the Learn text, before any result
        page.get_by_role("tab", name="Tour").first.click()
        page.get_by_role("button", name="Start the tour").first.wait_for(timeout=30_000)
        page.get_by_role("tab", name="Scenario").first.click()
        assert page.get_by_text("Preset", exact=True).first.is_visible()
        assert page.evaluate(REVISION_JS) is None  # no plot yet
        shot(page, "browser-startup-preparing")
        go.set()
        page.wait_for_function(f"() => ({REVISION_JS})() !== null", timeout=60_000)
        assert KERNEL.ready
        page.get_by_text("simulated in").first.wait_for(timeout=30_000)
        shot(page, "browser-startup-ready")
    finally:
        go.set()
        context.close()
        thread.join(30)
        dash.stop()
        KERNEL.open()
