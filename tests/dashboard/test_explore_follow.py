"""The Explore tab's follow switch: a moved off-axis gain redraws the map and cancels the stale one."""

from __future__ import annotations

import threading

import pytest

from ftsmc.app.dashboard.panels import explore
from ftsmc.core.simulate import Cancelled
from tests.support.dash_tabs import served, tab, wait_until

pytestmark = pytest.mark.timeout(120)


def test_follow_redraws_on_an_off_axis_gain_and_cancels_the_stale_map(monkeypatch: pytest.MonkeyPatch) -> None:
    real = explore.run_map_refined
    calls: list[dict] = []

    def gated(sc, x, y, *, cancel, **kw):
        # Each map waits at this gate until the test opens it: what happens meanwhile is exact.
        entry = {"alpha1": sc.gains["alpha1"][0], "cancel": cancel, "go": threading.Event()}
        calls.append(entry)
        if not entry["go"].wait(60):
            raise TimeoutError("the test never opened the gate")
        if cancel():
            raise Cancelled("map")
        return real(sc, x, y, cancel=cancel, **kw)

    monkeypatch.setattr(explore, "run_map_refined", gated)
    with served("vdp-test1") as dash, tab(dash) as (_client, app):
        ex = app.explore
        ex.cells.value = 4
        ex.follow.value = True
        old = app.model.gains["alpha1"][0]
        app._gain_moved("alpha1", 0, old * 1.5)  # before any map: nothing to follow
        assert ex.maps_started == 0
        ex.start()
        wait_until(lambda: len(calls) == 1, 30, "the first map at its gate")
        app._gain_moved("alpha2", 0, app.model.gains["alpha2"][0] * 1.2)  # an axis: the marker only
        assert ex.maps_started == 1 and not calls[0]["cancel"]()
        app._gain_moved("alpha1", 0, old * 2.0)  # off the axes: a new map, the running one cancelled
        assert ex.maps_started == 2 and calls[0]["cancel"]()
        wait_until(lambda: len(calls) == 2, 30, "the second map at its gate")
        assert calls[1]["alpha1"] == old * 2.0 and not calls[1]["cancel"]()
        calls[0]["go"].set()
        wait_until(lambda: ex.maps_cancelled == 1, 30, "the stale map cancelled")
        assert ex.result is None and ex.maps_done == 0  # the stale map drew nothing
        calls[1]["go"].set()
        wait_until(lambda: ex.maps_done == 1, 120, "the followed map")
        assert ex.result.batch.base.gains["alpha1"][0] == old * 2.0 and ex.result.shape == (4, 4)
        ex.follow.value = False
        app._gain_moved("alpha1", 0, old * 2.5)
        assert ex.maps_started == 2  # follow off: nothing redrawn
