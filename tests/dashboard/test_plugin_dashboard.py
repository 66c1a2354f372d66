"""A plug-in plant in the dashboard: its parameters in the Scenario tab, its own drawing (or the
valley) in 3D, its symbols and units on the charts; an upload naming a kind the server never
registered is refused with one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import ftsmc
from ftsmc.app.dashboard import Dashboard, warm_up
from ftsmc.app.dashboard.panels.timeseries import build_plots
from ftsmc.app.dashboard.scene.chain import ChainScene
from ftsmc.app.dashboard.scene.views import VdpScene
from ftsmc.app.views.phase import phase_spec
from ftsmc.core.plugins import load_plugin, unload_plugin
from tests.support.dash_tabs import WAIT, refused_upload, settled, tab, upload, wait_until

pytestmark = pytest.mark.timeout(180)

ROOT = Path(__file__).parents[2]
PENDULUM = ROOT / "examples" / "plugins" / "pendulum.py"
VDP_AFFINE = ROOT / "tests" / "support" / "plugins" / "vdp_affine.py"


@pytest.fixture(scope="module")
def pendulum_dash():
    for path in (PENDULUM, VDP_AFFINE):
        load_plugin(path)
    warm_up()
    dash = Dashboard("127.0.0.1", 0, ftsmc.load(str(PENDULUM.with_suffix(".json"))))
    try:
        yield dash
    finally:
        dash.stop()
        for path in (PENDULUM, VDP_AFFINE):
            unload_plugin(path)


def test_the_pendulum_tab_shows_its_parameters_its_drawing_and_its_units(pendulum_dash) -> None:
    with tab(pendulum_dash) as (client, app):
        settled(app, scene=True)
        assert app.preset_label == "file: pendulum"
        assert isinstance(app._scene, ChainScene) and app._scene.kind == "pendulum" and app._scene.lane_count == 3
        w = app.scenario_panel.widgets
        assert {f"plant.params.{n}" for n in "mlbg"} | {f"plant.nominal.{n}" for n in "mlbg"} <= set(w)
        assert w["plant.params.l"].value == pytest.approx(0.5)
        # the charts name the plant's coordinate and units, and no figure of the paper
        sc, traces = app.current_traces()
        fig = phase_spec(sc, traces)
        assert "θ" in fig["layout"]["xaxis"]["title"]["text"] and "(rad)" in fig["layout"]["xaxis"]["title"]["text"]
        titles = [p.title for p in build_plots(sc, traces)]
        assert titles[0] == "θ against the desired θ,d" and not any("Fig." in t for t in titles), titles
        # a parameter edited in the tab reaches the simulated plant, not the controller's model
        before = app.published
        client.set_value(w["plant.params.l"]._impl.uuid, 0.6)
        wait_until(lambda: app.published > before and app.last is not None
                   and app.last.scenario.plant.params.l == pytest.approx(0.6), WAIT, "a run with l = 0.6")
        assert app.last.scenario.plant.nominal.l == pytest.approx(0.5)


def test_a_plug_in_without_a_drawing_shows_the_lyapunov_valley(pendulum_dash) -> None:
    d = ftsmc.load("vdp-test1").to_dict()
    d["plant"] = {"kind": "vdp_affine", "params": {"a": 2.0, "b": 3.0}}
    with tab(pendulum_dash) as (client, app):
        mark = client.mark()
        upload(client, app.export_panel.upload._impl.uuid, "affine.json", json.dumps(d).encode())
        client.wait_for_message("NotificationShowMessage", after=mark, timeout=WAIT)
        wait_until(lambda: app.last is not None and app.last.scenario.plant.kind == "vdp_affine", WAIT, "the upload's run")
        settled(app, scene=True)
        assert isinstance(app._scene, VdpScene) and app._scene.kind == "vdp_affine"


def test_an_upload_naming_an_unregistered_plant_is_refused_in_one_line(pendulum_dash) -> None:
    d = ftsmc.load("vdp-test1").to_dict()
    d["plant"] = {"kind": "spring", "params": {"k": 1.0}}
    with tab(pendulum_dash) as (client, app):
        body = refused_upload(client, app, "spring.json", d)
        assert "plant.kind" in body and "spring" in body and "pendulum" in body, body
