"""The last message wins (issue 14, items 9 and 10): a preset picked while another loads, and live
mode switched fast, end on the last message's value, in the model, the plots and the widget."""

from __future__ import annotations

import threading
import time

import pytest

from ftsmc.core.presets import load_preset
from tests.support.dash_tabs import WAIT, served, settled, tab, wait_until

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def dash():
    with served("arm-test2") as d:
        yield d


def _shows(client, app, label: str) -> bool:
    """Model, dropdown (server and tab), drawn result and downloadable scenario all name ``label``."""
    last = app.last
    return (app.preset_label == label and app.scenario_panel.preset.value == label
            and client.value_of("Preset") == label and last is not None
            and last.scenario.name == load_preset(label).name and not app.worker.is_stale(last.rev)
            and app.current_scenario().name == load_preset(label).name)


def test_a_pick_that_arrives_while_another_preset_loads_wins(dash, monkeypatch) -> None:
    with tab(dash) as (client, app):
        panel = app.scenario_panel
        entered, release = threading.Event(), threading.Event()
        show = panel.show

        def slow_show(m, label, **kw):  # hold the first preset in the middle of being shown
            if label == "vdp-test1" and not entered.is_set():
                entered.set()
                release.wait(WAIT)
            show(m, label, **kw)

        monkeypatch.setattr(panel, "show", slow_show)
        uuid = panel.preset._impl.uuid
        client.set_value(uuid, "vdp-test1")
        wait_until(entered.is_set, timeout=WAIT, what="vdp-test1 loading")
        client.set_value(uuid, "arm-test1")  # the user picks again while vdp-test1 loads
        wait_until(lambda: panel.preset.value == "arm-test1", timeout=WAIT, what="the second pick received")
        time.sleep(0.3)  # its callback has run (and, before the fix, dropped the pick)
        release.set()
        wait_until(lambda: _shows(client, app, "arm-test1"), timeout=WAIT, what="arm-test1 everywhere")
        settled(app)
        time.sleep(0.3)
        assert _shows(client, app, "arm-test1")


def _pick_at_a_browsers_pace(client, app) -> str:
    """Fourteen preset picks 60 ms apart, each sent before the last is shown; waits until the last
    one is shown everywhere and the tab has settled, and returns it."""
    uuid = app.scenario_panel.preset._impl.uuid
    picks = ["vdp-test1", "arm-test1", "vdp-test3", "arm-load", "vdp-test2", "arm-test3", "arm-test1"] * 2
    for label in picks:
        client.set_value(uuid, label)
        time.sleep(0.06)
    wait_until(lambda: _shows(client, app, picks[-1]), timeout=WAIT, what="the last pick everywhere")
    settled(app)
    return picks[-1]


def test_picks_at_a_browsers_pace_end_on_the_last_one(dash) -> None:
    with tab(dash) as (client, app):
        last = _pick_at_a_browsers_pace(client, app)
        assert _shows(client, app, last)


def test_a_pick_is_never_written_back_to_the_tabs_dropdown(dash) -> None:
    # A write-back of a pick that a newer one has superseded can reach the tab after the tab sent
    # the newer pick; viser then sends nothing when the newer one is shown (the server already
    # holds that value), and the dropdown stays on the older preset (seen once in twelve runs).
    with tab(dash) as (client, app):
        uuid = app.scenario_panel.preset._impl.uuid
        mark = client.mark()
        _pick_at_a_browsers_pace(client, app)
        written = [m.data["updates"]["value"] for m in client.messages("GuiUpdateMessage", after=mark)
                   if m.data.get("uuid") == uuid and "value" in m.data.get("updates", {})]
        assert written == []


class _FirstWaits:
    """The live panel's lock, except that the first caller ever waits (up to 1 s) until a second
    caller has been through: the interleaving where an earlier message's callback acts last."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._first: int | None = None
        self.first_waiting = threading.Event()
        self.second_done = threading.Event()

    def __enter__(self) -> _FirstWaits:
        if self._first is None:
            self._first = threading.get_ident()
            self.first_waiting.set()
            self.second_done.wait(1.0)
        self._lock.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self._lock.release()
        if threading.get_ident() != self._first:
            self.second_done.set()


def test_the_last_live_switch_message_wins(dash, monkeypatch) -> None:
    with tab(dash) as (client, app):
        live = app.live
        uuid = live.switch._impl.uuid
        gate = _FirstWaits()
        monkeypatch.setattr(live, "_lock", gate)
        client.set_value(uuid, True)
        wait_until(gate.first_waiting.is_set, timeout=WAIT, what="the 'on' message being handled")
        client.set_value(uuid, False)  # the last message: off
        wait_until(lambda: live.switch.value is False, timeout=WAIT, what="the 'off' message received")
        wait_until(lambda: not live.active and live.switch.value is False and client.value_of("Live mode") is False
                   and live._switches.idle(), timeout=WAIT, what="live mode off, as the last message said")
        time.sleep(1.2)  # past the gate's wait: nothing switches it back on
        assert not live.active and live.switch.value is False and client.value_of("Live mode") is False
        monkeypatch.setattr(live, "_lock", threading.RLock())
        client.set_value(uuid, True)  # and a single message still switches it on, and off
        wait_until(lambda: live.active, timeout=WAIT, what="live mode on")
        client.set_value(uuid, False)
        wait_until(lambda: not live.active, timeout=WAIT, what="live mode off")


def test_applying_a_switch_message_never_writes_over_a_newer_one(dash) -> None:
    # The interleaving CI hit: "on" is being applied when "off" arrives; viser puts "off" on the
    # switch and then runs its coroutine, which posts what the switch holds. Had the "on" thread
    # written its own value back in between, the coroutine would post "on" and live mode stay on.
    with tab(dash) as (_, app):
        live = app.live
        live.switch.value = False  # the newer message's value, already on the switch
        live._switches._apply(True)  # the older message, applied as the drain thread does
        try:
            assert live.active and live.switch.value is False
        finally:
            live._switches._apply(False)
        assert not live.active and live.switch.value is False


def test_a_live_switch_message_applied_after_the_tab_closed_starts_nothing(dash) -> None:
    from ftsmc.app.dashboard.runtime.live_engine import LIVE_BUDGET

    with tab(dash) as (_, app):
        running = LIVE_BUDGET.running
        app.close()
        app.live.set_live(True)  # the last "on" of a tab that went away, handed on late
        assert not app.live.active and LIVE_BUDGET.running == running
