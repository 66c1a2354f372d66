"""The Explore tab on a served dashboard (headless tabs): a map, its picking, cancel, tab close, Dask."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from ftsmc.app.dashboard.panels.explore import axis_names, default_range
from ftsmc.app.dashboard.scene.heightfield import FLAT, ORIGIN, SIZE, axis_coordinate, build_field, pick_cell
from tests.support.dash_tabs import served, tab, wait_until

pytestmark = pytest.mark.timeout(300)


def _click(client, handle) -> None:
    """A button press as the browser sends it."""
    client.send({"type": "GuiUpdateMessage", "uuid": handle._impl.uuid, "updates": {"value": True}})


def _batch_threads() -> int:
    return sum(t.name.startswith("ftsmc-batch") for t in threading.enumerate())


def test_picking_finds_the_bar_under_the_ray() -> None:
    z = np.arange(12, dtype=float).reshape(3, 4)
    cat = np.zeros((3, 4), dtype=int)
    cat[2, 3] = 2  # a diverged cell: flat
    f = build_field(z, cat)
    assert f.heights[11] == FLAT and f.heights[10] > f.heights[0]
    for k in range(12):
        cx, cy = f.centres[k]
        assert pick_cell(f, np.array([cx, cy, 5.0]), np.array([0.0, 0.0, -1.0])) == (k % 4, k // 4)
    # a grazing ray from the front hits the first bar in its way, not the one behind it
    cx, _ = f.centres[1]
    assert pick_cell(f, np.array([cx, -10.0, 0.05]), np.array([0.0, 1.0, 0.0])) == (1, 0)
    assert pick_cell(f, np.array([10.0, 10.0, 5.0]), np.array([0.0, 0.0, -1.0])) is None
    # grid values sit on cell centres, the ends included; outside the range there is no marker
    assert axis_coordinate(1.0, 1.0, 4.0, 4, False) == pytest.approx(f.centres[0][0])
    assert axis_coordinate(4.0, 1.0, 4.0, 4, False) == pytest.approx(f.centres[3][0])
    assert axis_coordinate(10.0, 1.0, 100.0, 3, True) == pytest.approx(0.0)
    assert axis_coordinate(5.0, 1.0, 4.0, 4, False) is None and SIZE > 0


def test_axis_choices_and_default_ranges() -> None:
    assert "alpha4[1]" in axis_names(2) and "alpha4[1]" not in axis_names(1)
    assert default_range("alpha2", 2.0) == (pytest.approx(2 / 3, abs=1e-6), 6.0)
    lo, hi = default_range("phi1", 0.6)
    assert 0.0 < lo < 0.6 < hi < 1.0  # inside phi's open interval
    lo, hi = default_range("psi2", 2.0)
    assert 1.0 < lo < 2.0 < hi


@pytest.fixture(scope="module")
def dash():
    with served("arm-test1") as d:
        yield d


def test_a_map_is_drawn_and_a_cell_loads_its_gains(dash) -> None:
    with tab(dash) as (client, app):
        ex = app.explore
        ex.cells.value = 4
        ex.y_name.value = "beta4[1]"
        wait_until(lambda: ex.y_hi.value == default_range("beta4[1]", 1.0)[1], 5, "y range follows the gain")
        ex.run.value = "NFNTSMC"
        _click(client, ex.draw)
        wait_until(lambda: ex.maps_done == 1, 120, "the map")
        res = ex.result
        assert res.shape == (4, 4) and res.batch.runs == ("NFNTSMC",)
        heat = [t for t in ex.plot.figure.data if t.type == "heatmap"]
        assert heat and np.array(heat[0].z, dtype=float).shape == (4, 4)
        assert ex.field.field is not None and len(ex.field.field.heights) == 16
        assert "16 cells" in ex.status.content
        assert res.batch.base.runs[res.batch.run_indices[0]].label == "NFNTSMC"
        # the marker sits over the current gains (the map is centred on them)
        gx = axis_coordinate(app.model.gains["alpha2"][0], res.x.lo, res.x.hi, 4, False)
        assert ex.field.marker.visible and ex.field.marker.position[0] == pytest.approx(gx)
        # a click on the height field (the ray viser reports) loads the cell and simulates it
        published = app.published
        k = 2 + 4 * 1
        cx, cy = ex.field.field.centres[k]
        ray = type("E", (), {"ray_origin": (cx, cy + ORIGIN[1], ORIGIN[2] + 5.0), "ray_direction": (0.0, 0.0, -1.0)})()
        ex.field._clicked(ray)  # the first click names the cell
        assert ex.field.selected == (2, 1) and app.model.gains["alpha2"] != [res.x.values[2]] * 2
        ex.field._clicked(ray)  # the second loads it
        assert app.model.gains["alpha2"] == [res.x.values[2]] * 2
        assert app.model.gains["beta4"] == [7.0, res.y.values[1]]
        assert app.gains_panel.sliders[("alpha2", 0)].value == res.x.values[2]
        assert app.gains_panel.sliders[("beta4", 1)].value == res.y.values[1]
        wait_until(lambda: app.published > published and app.last.scenario.gain("alpha2", 1) == res.x.values[2],
                   60, "the loaded gains simulated")
        # moving a slider moves the marker
        app._gain_moved("alpha2", 0, float(res.x.values[3]))
        assert ex.field.marker.position[0] == pytest.approx(ex.field.field.centres[3][0])


@pytest.mark.serial  # the stop is timed (under 2 s)
def test_cancel_stops_a_running_map(dash) -> None:
    with tab(dash) as (client, app):
        ex = app.explore
        ex.cells.value = 30  # 900 cells of 3 runs' first: minutes of work
        _click(client, ex.draw)
        wait_until(lambda: ex.running and ex.progress.visible, 20, "the map started")
        time.sleep(0.5)
        t0 = time.monotonic()
        _click(client, ex.stop)
        wait_until(lambda: not ex.running, 10, "the map stopped")
        stopped = time.monotonic() - t0
        assert ex.maps_cancelled == 1 and ex.maps_done == 0 and ex.status.content == "Map cancelled."
        assert stopped < 2.0, stopped
        wait_until(lambda: _batch_threads() == 0, 5, "no batch thread left")


def test_closing_the_tab_stops_its_map(dash) -> None:
    with tab(dash) as (client, app):
        ex = app.explore
        ex.cells.value = 30
        _click(client, ex.draw)
        wait_until(lambda: ex.running, 20, "the map started")
        time.sleep(0.3)
    wait_until(lambda: not ex.running, 10, "the closed tab's map stopped")
    assert ex.maps_cancelled == 1 and ex.maps_done == 0
    wait_until(lambda: _batch_threads() == 0, 5, "no batch thread left")


def test_the_dashboard_maps_on_the_dask_cluster_of_its_environment(dash, dask_cluster, monkeypatch) -> None:
    monkeypatch.setenv("FTSMC_DASK_SCHEDULER", dask_cluster.scheduler.address)
    with tab(dash) as (client, app):
        ex = app.explore
        app.model.set_timing(t_final=0.5)
        ex.cells.value = 3
        ex.run.value = "NFNTSMC"
        _click(client, ex.draw)
        wait_until(lambda: ex.maps_done == 1, 120, "the map on the cluster")
        assert ex.result.batch.scheduler == dask_cluster.scheduler.address
        assert dask_cluster.scheduler.address in ex.status.content
