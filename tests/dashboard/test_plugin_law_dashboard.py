"""A plug-in law in the dashboard: its variant in the Scenario tab, its own gains' sliders in the
Gains tab (a move reaches its runs), its surface on the phase plane; an upload naming a law the
server never registered is refused with one line."""

from __future__ import annotations

from pathlib import Path

import pytest

import ftsmc
from ftsmc.app.dashboard import Dashboard, warm_up
from ftsmc.app.views.phase import phase_spec
from ftsmc.core.plugins import load_plugin, unload_plugin
from tests.support.dash_tabs import WAIT, refused_upload, settled, tab, wait_until

pytestmark = pytest.mark.timeout(180)

ROOT = Path(__file__).parents[2]
GSTA = ROOT / "examples" / "plugins" / "gsta.py"


@pytest.fixture(scope="module")
def gsta_dash():
    load_plugin(GSTA)
    warm_up()  # the plug-in law's kernel among the warm-up's
    dash = Dashboard("127.0.0.1", 0, ftsmc.load(str(ROOT / "examples" / "plugins" / "vdp-gsta.json")))
    try:
        yield dash
    finally:
        dash.stop()
        unload_plugin(GSTA)


def test_the_plug_in_law_has_its_variant_its_sliders_and_its_surface(gsta_dash) -> None:
    with tab(gsta_dash) as (client, app):
        settled(app)
        boxes = app.scenario_panel.variants
        assert "GSTA" in boxes and boxes["GSTA"].value and boxes["STA"].value
        assert ("gsta_k3", 0) in app.gains_panel.sliders and ("gsta_k4", 0) in app.gains_panel.sliders
        assert app.gains_panel.sliders[("gsta_k3", 0)].label == "k3"
        sc, traces = app.current_traces()
        assert [tr.label for tr in traces] == ["NFNTSMC-ADO", "STA", "GSTA"]
        names = [t.get("name", "") for t in phase_spec(sc, traces)["data"]]
        assert any(n.startswith("GSTA surface") for n in names), names
        # the plug-in's own gain, moved in the tab, reaches the next run
        before = app.published
        client.set_value(app.gains_panel.sliders[("gsta_k3", 0)]._impl.uuid, 5.0)
        wait_until(lambda: app.published > before and app.last is not None
                   and app.last.scenario.gains["gsta_k3"] == (5.0,), WAIT, "a run with k3 = 5")


def test_an_upload_naming_an_unregistered_law_is_refused_in_one_line(gsta_dash) -> None:
    d = ftsmc.load("vdp-test1").to_dict()
    d["runs"][0]["controller"] = "pid_law"
    with tab(gsta_dash) as (client, app):
        body = refused_upload(client, app, "pid.json", d)
        assert "controller" in body and "pid_law" in body and "gsta" in body, body
