"""The dashboard server without a browser: a real viser server on a free port, tabs opened by the
headless websocket client of tests/support/viser_client.py, assertions on both the server's handles and
what the tab received.
"""

from __future__ import annotations

import base64
import json
import time
import urllib.request
import uuid as uuid_mod
from dataclasses import fields, replace

import numpy as np
import pytest

from ftsmc.app.dashboard.model.ranges import GAIN_GROUPS, RANGES, SPECS
from ftsmc.app.dashboard.model.state import EditableScenario, parse_x0_list, variants
from ftsmc.app.dashboard.panels.timeseries import build_plots, minmax_decimate
from ftsmc.app.dashboard.runtime.worker import SimWorker
from ftsmc.app.views.phase import phase_figure, region_bounds
from ftsmc.core.bounds import BOUND_GAINS, theorem2_bounds
from ftsmc.core.export import scenario_to_json
from ftsmc.core.model import GAIN_NAMES, GAIN_SPECS, LAMBDA_FORMS, Options
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import parse_scenario_json, scenario_from_dict
from ftsmc.core.simulate import simulate_all
from tests.support.dash_tabs import served, settled, tab, wait_until

pytestmark = pytest.mark.timeout(120)

WAIT = 20.0  # s: a first simulation plus drawing, with room for a loaded CI machine


@pytest.fixture(scope="module")
def dash():
    with served("arm-test2") as d:
        yield d


def _arr(v) -> np.ndarray:
    """A plotly JSON array: a list, or the typed-array form {"dtype", "bdata" (base64)}."""
    if isinstance(v, dict):
        return np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
    return np.asarray(v, dtype=float)


def _phase_traces(app) -> dict[str, list]:
    fig = json.loads(app.results.phase_plot._plotly_json_str)
    return {t.get("name"): t for t in fig["data"]}


def test_page_is_served_on_a_free_port(dash) -> None:
    assert dash.port > 0
    with urllib.request.urlopen(dash.url, timeout=10) as r:
        assert r.status == 200
        assert b"<html" in r.read(2000).lower()


def test_gui_holds_every_gain_per_joint(dash) -> None:
    with tab(dash) as (client, app):
        keys = set(app.gains_panel.sliders)
        assert keys == {(name, c) for name in GAIN_NAMES for c in range(2)}
        for (name, c), handle in app.gains_panel.sliders.items():
            spec = SPECS[name]
            assert handle.label == spec.symbol
            assert spec.contains(handle.min) and spec.contains(handle.max), name  # strictly inside (lo, hi)
            assert handle.value == pytest.approx(app.model.gains[name][c])
            assert spec.equation.split()[0] in handle.hint
        # The tab received the sliders too: each symbol once per joint.
        client.wait_for(lambda c: len(c.elements(type="slider")) >= 2 * len(GAIN_NAMES), timeout=WAIT)
        for spec in GAIN_SPECS:
            assert len(client.elements(type="slider", label=spec.symbol)) == 2, spec.symbol


def test_slider_update_changes_the_plotted_data(dash) -> None:
    with tab(dash) as (client, app):
        before_phase = _phase_traces(app)["NFNTSMC-ADO"]
        s_before = app.results.series.handles["s"].data
        published = app.published
        mark = client.mark()
        app.gains_panel.sliders[("alpha2", 0)].value = 6.0  # as a moved slider would
        settled(app, published + 1)
        assert app.model.gains["alpha2"] == [6.0, 2.0]
        assert app.last.scenario.gain("alpha2", 0) == 6.0
        after_phase = _phase_traces(app)["NFNTSMC-ADO"]
        y0, y1 = _arr(before_phase["y"]), _arr(after_phase["y"])
        assert y0.size > 100 and y1.size > 100
        assert y0.size != y1.size or not np.allclose(y0, y1)
        s_after = app.results.series.handles["s"].data
        assert not np.allclose(s_before[1], s_after[1])
        # ... and the new figure reached the tab, tagged with the simulation's revision.
        uuid = app.results.phase_plot._impl.uuid
        rev = app.last.rev

        def got_new_figure(c) -> bool:
            el = c.element(uuid)
            return el is not None and json.loads(el.props["_plotly_json_str"])["layout"].get("datarevision") == rev

        client.wait_for(got_new_figure, timeout=WAIT)
        assert client.messages("GuiUpdateMessage", after=mark)


def test_value_sent_by_the_tab_is_simulated(dash) -> None:
    with tab(dash) as (client, app):
        handle = app.gains_panel.sliders[("beta2", 1)]
        published = app.published
        client.set_value(handle._impl.uuid, 3.5)
        settled(app, published + 1)
        assert app.last.scenario.gain("beta2", 1) == 3.5
        assert app.last.scenario.gain("beta2", 0) == 2.0


def test_preset_switch_applies_every_value_with_one_simulation(dash) -> None:
    with tab(dash) as (client, app):
        requests, started = app.requests, app.worker.simulations_started
        client.set_value(app.scenario_panel.preset._impl.uuid, "vdp-test3")
        settled(app, app.published + 1)
        sc = load_preset("vdp-test3")
        assert app.requests == requests + 1
        assert app.worker.simulations_started == started + 1
        assert set(app.gains_panel.sliders) == {(name, 0) for name in GAIN_NAMES}
        for (name, c), h in app.gains_panel.sliders.items():
            assert h.value == pytest.approx(sc.gain(name, c)), name
        assert app.last.scenario.runs == sc.runs
        assert app.last.scenario.gains == sc.gains
        assert {v.label for v in variants() if app.scenario_panel.variants[v.label].value} == {"NFNTSMC-ADO"}
        assert tuple(app.scenario_panel.widgets["x0"].value) == (2.5, -0.5)
        assert parse_x0_list(app.scenario_panel.widgets["more"].value, 1) == [(5.0, -2.0), (8.0, -1.0)]
        client.wait_for(lambda c: c.try_find("x(0)") is not None and c.try_find("q(0) rad") is None, timeout=WAIT)
        # And back to an arm preset: again exactly one simulation.
        requests = app.requests
        client.set_value(app.scenario_panel.preset._impl.uuid, "arm-test1")
        settled(app, app.published + 1)
        assert app.requests == requests + 1
        assert app.last.scenario.runs == load_preset("arm-test1").runs


def test_out_of_range_edit_is_refused_and_explained(dash) -> None:
    with tab(dash) as (client, app):
        requests = app.requests
        dt_box = app.scenario_panel.widgets["dt"]
        dt_box.value = 1e-6  # 10 s / 1e-6 = 1e7 steps, over MAX_STEPS
        assert app.requests == requests
        assert app.model.dt == 1e-4
        assert app.scenario_panel.warning.visible
        assert "steps" in app.scenario_panel.warning.content
        dt_box.value = 2e-4  # a valid value clears the warning and simulates
        settled(app, app.published + 1)
        assert app.requests == requests + 1
        assert app.last.scenario.dt == 2e-4
        assert not app.scenario_panel.warning.visible


def _upload(client, button_uuid: str, filename: str, content: bytes) -> None:
    """Upload a file the way the browser does: a start message, then the content in one part."""
    transfer = uuid_mod.uuid4().hex
    client.send({"type": "FileTransferStartUpload", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "filename": filename, "mime_type": "application/json", "part_count": 1, "size_bytes": len(content)})
    client.send({"type": "FileTransferPart", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "part_index": 0, "content": content})


def test_bad_upload_changes_nothing_and_good_upload_loads(dash) -> None:
    with tab(dash) as (client, app):
        before = app.model.to_dict()
        requests = app.requests
        mark = client.mark()
        button = app.export_panel.upload._impl.uuid
        _upload(client, button, "bad.json", b'{"plant": {"kind": "vdp"}, "gains": 3}')
        msg = client.wait_for_message("NotificationShowMessage", after=mark, timeout=WAIT)
        assert "bad.json" in msg.data["props"]["title"]
        assert msg.data["props"]["body"]
        assert app.requests == requests and app.model.to_dict() == before
        good = json.loads(scenario_to_json(load_preset("vdp-test1")))
        good["name"] = "my-test"
        _upload(client, button, "mine.json", json.dumps(good).encode())
        settled(app, app.published + 1)
        assert "upload: my-test" in app.scenario_panel.preset.options
        assert app.last.scenario.name == "my-test"
        assert app.requests == requests + 1


def test_downloads_are_valid_files(dash) -> None:
    with tab(dash) as (client, app):
        mark = client.mark()
        client.set_value(app.export_panel.preset_button._impl.uuid, True)
        name, content = client.receive_download(mark, WAIT)
        assert name == "arm-test2.json"
        assert parse_scenario_json(content) == app.model.to_scenario()
        mark = client.mark()
        client.set_value(app.export_panel.csv_button._impl.uuid, True)
        name, content = client.receive_download(mark, WAIT)
        assert name.endswith(".csv")
        lines = content.decode().splitlines()
        assert lines[0].startswith("run,t,x1_1,x1_2")
        assert len(lines) - 1 == sum(tr.t.size for tr in app.last.traces)
        mark = client.mark()
        client.set_value(app.export_panel.json_button._impl.uuid, True)
        name, content = client.receive_download(mark, WAIT)
        doc = json.loads(content)
        assert name.endswith(".json") and doc["format"] == "ftsmc-traces"
        assert [r["label"] for r in doc["runs"]] == [tr.label for tr in app.last.traces]


def test_two_tabs_explore_independently(dash) -> None:
    with tab(dash) as (_, first), tab(dash) as (_, second):
        assert first is not second
        figure = second.results.phase_plot._plotly_json_str
        first.gains_panel.sliders[("alpha1", 0)].value = 4.0
        settled(first, first.published + 1)
        time.sleep(0.3)
        assert first.model.gains["alpha1"][0] == 4.0
        assert second.model.gains["alpha1"][0] == 1.5
        assert second.results.phase_plot._plotly_json_str == figure


def test_worker_collapses_a_burst_to_the_latest_request() -> None:
    sc = load_preset("arm-test2")
    sc = replace(sc, options=replace(sc.options, max_samples=2000))
    results = []
    worker = SimWorker(lambda r: results.append(r))
    try:
        for rev in range(1, 11):
            worker.request(rev, scenario_from_dict({**sc.to_dict(), "gains": {**sc.to_dict()["gains"], "alpha2": 1.0 + rev}}))
        assert worker.wait_idle(WAIT)
        assert results and results[-1].rev == 10
        assert results[-1].scenario.gain("alpha2") == 11.0
        assert len(results) < 10 and worker.simulations_started < 10
        worker.request(5, sc)  # an older revision is ignored
        assert worker.wait_idle(WAIT) and results[-1].rev == 10
    finally:
        worker.close()


@pytest.mark.parametrize("name", preset_names())
def test_editable_scenario_round_trips_every_preset(name: str) -> None:
    sc = load_preset(name)
    assert EditableScenario.from_scenario(sc).to_scenario() == sc


def test_slider_groups_cover_every_gain_once_inside_its_range() -> None:
    names = [n for _, _, group in GAIN_GROUPS for n in group]
    assert sorted(names) == sorted(GAIN_NAMES)
    for name, r in RANGES.items():
        assert SPECS[name].contains(r.lo) and SPECS[name].contains(r.hi) and r.lo < r.hi


def test_phase_plane_draws_the_surface_region_by_region() -> None:
    sc = load_preset("fig2-surface")
    traces = simulate_all(replace(sc, options=replace(sc.options, max_samples=1000)))
    fig = phase_figure(sc, traces, 0, rev=7)
    assert fig.layout.datarevision == 7
    pieces = [t for t in fig.data if t.name and t.name.startswith("s = 0")]
    delta, a1, b1, phi1, psi1 = (sc.gain(k) for k in ("delta", "alpha1", "beta1", "phi1", "psi1"))
    x_lo, x_hi = fig.layout.xaxis.range
    assert len(pieces) == len(region_bounds(delta, x_lo, x_hi)) == 5
    for piece in pieces:
        x, y = np.asarray(piece.x), np.asarray(piece.y)
        mid = len(x) // 2
        xm, ym = x[mid], y[mid]
        if abs(xm) > 1:  # (17), first line
            expected = -(a1 + b1) * abs(xm) ** psi1 * np.sign(xm)
        elif abs(xm) > delta:  # (17), second line
            expected = -(a1 * xm + b1 * abs(xm) ** phi1 * np.sign(xm))
        else:  # the sine patch: continuous, and below the unpatched curve's slope at 0
            expected = ym
            assert abs(ym) <= a1 * delta + b1 * delta**phi1
        assert ym == pytest.approx(expected, rel=1e-9)
    assert len(fig.layout.shapes) == 5  # the shaded regions
    assert {t.name for t in fig.data} >= {tr.label for tr in traces}


def test_time_series_mark_theorem2_bounds() -> None:
    sc = load_preset("vdp-test3")
    traces = simulate_all(replace(sc, t_final=3.0, options=replace(sc.options, max_samples=1500)))
    specs = {s.key: s for s in build_plots(sc, traces)}
    b = theorem2_bounds(*(sc.gain(k) for k in BOUND_GAINS))
    assert b.reaching == pytest.approx(0.744, abs=1e-3) and b.total == pytest.approx(1.86, abs=1e-2)
    for key, t_mark in (("s", b.reaching), ("x1", b.total)):
        spec = specs[key]
        labels = [s["label"] for s in spec.series]
        k = next(i for i, lab in enumerate(labels) if "(42)" in lab or "(47)" in lab)
        x, m = spec.data[0], spec.data[k]
        hit = np.flatnonzero(np.isfinite(m))
        assert len(hit) == 2 and x[hit[0]] <= t_mark <= x[hit[1]]
    assert [s["label"] for s in specs["x1"].series][1:4] == [tr.label for tr in traces]


def test_minmax_decimation_keeps_the_extremes() -> None:
    t = np.linspace(0.0, 1.0, 10_001)
    y = np.sin(2 * np.pi * 400 * t)  # far faster than the buckets: chattering
    y[5000:5100] = np.nan
    x, (yd,) = minmax_decimate(t, [y], 200)
    assert x.size == yd.size and 380 <= x.size <= 400
    assert np.all(np.isfinite(x)) and np.all(np.diff(x) >= 0)  # a real, sorted time axis for uPlot
    assert np.nanmax(yd) == pytest.approx(np.nanmax(y)) and np.nanmin(yd) == pytest.approx(np.nanmin(y))
    k = -(-t.size // 200)  # samples per bucket
    assert np.nanmax(yd[:40]) == np.nanmax(y[: 20 * k]) and np.nanmin(yd[:40]) == np.nanmin(y[: 20 * k])
    assert np.all(np.isnan(yd[x >= t[5100]]) == False)  # noqa: E712 - the gap does not spread past itself


def test_long_request_shows_progress_then_hides_it(dash) -> None:
    with tab(dash) as (client, app):
        seen = []
        original = app._progress

        def spy(p) -> None:
            original(p)
            seen.append((p.slow, p.finished, app.progress.visible))

        app.worker._on_progress = spy
        app.scenario_panel.widgets["dt"].value = 2e-5  # 5e5 steps per run: estimated well over SLOW_SECONDS
        settled(app, app.published + 1, timeout=60)
        assert any(slow and visible for slow, finished, visible in seen if not finished)
        assert not app.progress.visible
        assert app.last.scenario.dt == 2e-5


def test_joint_choice_redraws_the_plots_for_that_joint(dash) -> None:
    with tab(dash) as (client, app):
        assert app.results.joint_phase.visible and app.results.joint_series.visible
        published = app.published
        client.set_value(app.results.joint_series._impl.uuid, "2")
        end = time.monotonic() + WAIT
        while app.published == published and time.monotonic() < end:
            time.sleep(0.01)
        fig = json.loads(app.results.phase_plot._plotly_json_str)
        assert "joint 2" in fig["layout"]["title"]["text"]
        assert app.results.joint_phase.value == "2"  # the two selectors stay in step
        assert "q2 against the desired q2,d" in app.results.series.handles["q"].title


def test_disturbance_and_load_widgets_edit_the_scenario(dash) -> None:
    with tab(dash) as (client, app):
        kind, amp, freq = app.scenario_panel.widgets["term1.0"]
        amp.value = 4.0
        freq.value = 1.0
        settled(app, app.published + 1)
        term = app.last.scenario.disturbance[1][0]
        assert (term.kind, term.amp, term.freq_hz) == ("sin", 4.0, 1.0)
        on, t_load, m2 = app.scenario_panel.widgets["load"]
        on.value = True
        settled(app, app.published + 1)
        assert app.last.scenario.plant.load_change is not None
        assert app.last.scenario.plant.load_change.m2 == 2.5
        box = app.scenario_panel.variants["NTSMC"]
        box.value = True
        settled(app, app.published + 1)
        assert [r.controller for r in app.last.scenario.runs] == ["nfntsmc", "nfntsmc", "ntsmc"]
        assert len(app.last.traces) == 3


def test_a_paused_redraw_keeps_the_value_the_user_just_dragged_in(dash) -> None:
    """The race CI once hit: the redraw after a pause read a fresh user value and wrote the old t."""
    with tab(dash) as (client, app):
        settled(app, scene=True)
        app.playback_panel.frame(0.213)  # the clock draws t = 0.213 ...
        assert app.playback_panel.time_slider.value == pytest.approx(0.213)
        app.playback_panel.time_slider.value = 3.0  # ... the user's 3.0 lands before its callback runs ...
        app.playback_panel.frame(0.213)  # ... and the pause redraws the same t
        assert app.playback_panel.time_slider.value == 3.0
        app.playback_panel.frame(1.5)  # a clock that moved (a seek, a clamp) still moves the slider
        assert app.playback_panel.time_slider.value == pytest.approx(1.5)


def test_the_animation_holds_while_a_new_result_is_computed(dash, monkeypatch) -> None:
    """Frames would take CPU from the simulation whose result replaces them."""
    from types import SimpleNamespace

    with tab(dash) as (client, app):
        settled(app, scene=True)
        # A playing clock, without the real one's own frames racing the calls below.
        monkeypatch.setattr(app.playback_panel, "clock", SimpleNamespace(playing=True))
        before = app.playback_panel.time_slider.value
        monkeypatch.setattr(app.worker, "idle", lambda: False)  # a simulation is running
        app.playback_panel.frame(before + 1.25)
        assert app.playback_panel.time_slider.value == before
        monkeypatch.setattr(app.worker, "idle", lambda: True)
        app.playback_panel.frame(before + 1.25)
        assert app.playback_panel.time_slider.value == pytest.approx(before + 1.25)
        monkeypatch.undo()  # the tab's own clock back before the tab closes (close() stops it)


def test_playback_plays_and_the_scrubber_seeks(dash) -> None:
    with tab(dash) as (client, app):
        settled(app, scene=True)
        client.set_value(app.playback_panel.play._impl.uuid, True)  # a click
        end = time.monotonic() + WAIT
        while app.playback.t < 0.2 and time.monotonic() < end:
            time.sleep(0.02)
        assert app.playback.playing and app.playback.t >= 0.2
        assert app.playback_panel.play.label == "Pause"
        client.set_value(app.playback_panel.play._impl.uuid, True)  # a second click pauses
        end = time.monotonic() + WAIT
        while app.playback.playing and time.monotonic() < end:
            time.sleep(0.01)
        assert not app.playback.playing and app.playback_panel.play.label == "Play"
        client.set_value(app.playback_panel.time_slider._impl.uuid, 3.0)
        end = time.monotonic() + WAIT
        while abs(app.playback.t - 3.0) > 1e-9 and time.monotonic() < end:
            time.sleep(0.01)
        assert app.playback.t == pytest.approx(3.0)
        lane = app._scene._lanes[0]
        k = int(np.searchsorted(lane["t"], 3.0))
        end = time.monotonic() + WAIT
        while not np.allclose(lane["arm"].j1.wxyz, lane["w1"][k]) and time.monotonic() < end:
            time.sleep(0.01)
        assert np.allclose(lane["arm"].j1.wxyz, lane["w1"][k])  # the arm shows q(3 s)


def test_learn_text_follows_the_scenario_and_gains(dash) -> None:
    with tab(dash) as (client, app):
        settled(app, scene=True)
        text = app.results.learn_md.content
        assert "Fig. 11" in text and "(42)** = 1.12 s" in text and "<math" in text
        for name in ("alpha2", "beta2"):
            app.gains_panel.sliders[(name, 0)].value = 4.0
        settled(app, app.published + 1, scene=True)
        b = theorem2_bounds(1.5, 1.5, 3.0, 0.6, 4.0, 4.0, 2.0, 0.6)
        assert f"(42)** = {b.reaching:.3g} s" in app.results.learn_md.content
        assert f"{b.reaching:.3g} s" in app.results.bounds_html.content


def test_scenario_panel_offers_every_option_and_applies_it(dash) -> None:
    with tab(dash) as (client, app):
        w = app.scenario_panel.widgets
        bools = [f.name for f in fields(Options) if f.type in ("bool", bool)]
        assert bools and all(name in w for name in bools)
        assert tuple(w["lam"].options) == LAMBDA_FORMS
        assert {"noise", "seed", "dt", "tf", "din", "load", "more"} <= set(w)
        assert [v.label for v in variants()] == list(app.scenario_panel.variants)
        w["reaching_as_printed"].value = True
        settled(app, app.published + 1)
        assert app.last.scenario.options.reaching_as_printed
        w["lam"].value = "difference"
        w["noise"].value = 0.01
        settled(app, app.published + 1)
        opts = app.last.scenario.options
        assert opts.lambda_form == "difference" and opts.noise_std == 0.01 and opts.reaching_as_printed


def test_real_loop_folder_edits_refuses_and_studies(dash) -> None:
    with tab(dash) as (client, app):
        w = app.scenario_panel.widgets
        w["loop.u_max"].value = "-5"  # a negative limit: refused with the validator's one line
        assert app.model.loop.u_max is None
        assert "loop.u_max" in app.scenario_panel.warning.content
        w["loop.u_max"].value = "40, 15"
        settled(app, app.published + 1)
        assert app.last.scenario.loop.u_max == (40.0, 15.0)
        assert (np.abs(app.last.traces[0]["u"]) <= np.array([40.0, 15.0])).all()
        w["loop.ts"].value = 1.5e-4  # not a multiple of dt = 1e-4
        assert app.model.loop.ts is None and "loop.ts" in app.scenario_panel.warning.content
        w["loop.ts"].value = 1e-3
        settled(app, app.published + 1)
        assert app.last.scenario.ts == pytest.approx(1e-3)
        # The Metrics tab: no pass/fail against the bound, but what the loop did.
        wait_until(lambda: "u saturated for" in app.results.metrics_html.content, WAIT, "real-loop verdict")
        html = app.results.metrics_html.content
        assert ">no verdict<" in html and "no verdict: Theorem 2's premises did not hold" in html
        assert ">pass<" not in html and ">fail<" not in html
        sp = app.scenario_panel
        sp._ts_study(sp.study_button)  # what the button's click does
        wait_until(lambda: sp.study_plot.visible, 60.0, "Ts study figure")
        assert "O(Ts^2)" in sp.study_plot._plotly_json_str and "log-log slope" in sp.study_text.content


def test_a_result_made_stale_while_drawn_stops_after_the_phase_plane(dash) -> None:
    """A newer request arriving while a result is drawn: the rest of that result is not drawn, so
    the newer simulation starts at once."""
    with tab(dash) as (client, app):
        res = app.last
        series_before = {k: h.data for k, h in app.results.series.handles.items()}
        phase_before = app.results.phase_plot.figure
        sc2 = replace(res.scenario, gains={**res.scenario.gains, "alpha2": (4.5, 2.0)})
        traces2 = simulate_all(sc2)
        done = app.results.draw(sc2, traces2, 0, res.rev + 100, app.client.atomic, app.client.flush,
                                stale=lambda: True)
        assert done is False
        assert app.results.phase_plot.figure is not phase_before  # the plot in view is drawn first
        assert all(app.results.series.handles[k].data is v for k, v in series_before.items())
