"""One tab must not hurt the others: input sizes capped before any work, bounded uploads per tab,
live-mode caps (issue 14, items 5, 7, 8). The step budget and the fair share: tests/test_fairshare.py."""

from __future__ import annotations

import json
import time

import pytest

import ftsmc.core.scenario as scenario_mod
from ftsmc.app.dashboard.client import MAX_UPLOADS, UPLOAD_PREFIX
from ftsmc.app.dashboard.model.state import MAX_X0_TEXT, EditableScenario, parse_x0_list
from ftsmc.core.export import scenario_to_json
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import MAX_RUNS, ScenarioError, scenario_from_dict
from dash_tabs import WAIT, served, settled, tab, upload, wait_until

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def dash():
    with served("vdp-test1") as d:
        yield d


# -- item 5: sizes capped before any work ---------------------------------------------------------


def test_initial_states_text_is_capped_before_it_is_parsed() -> None:
    with pytest.raises(ValueError, match=f"characters; at most {MAX_X0_TEXT:,}"):
        parse_x0_list("5, -2; " * 170_000, 1)  # about 1.2 MB: took 6 - 20 s to refuse, every tab waiting
    with pytest.raises(ValueError, match=f"17 given; at most {MAX_RUNS}"):
        parse_x0_list("; ".join(["5, -2"] * 17), 1)  # counted before any is parsed
    with pytest.raises(ValueError) as err:
        parse_x0_list("x" * 3000, 1)
    assert len(str(err.value)) < 120  # the entry is quoted cut short, never whole
    assert len(parse_x0_list("; ".join(["5, -2"] * MAX_RUNS), 1)) == MAX_RUNS


def test_runs_are_counted_before_they_are_built() -> None:
    m = EditableScenario.from_scenario(load_preset("vdp-test1"))
    m.variants = ["NFNTSMC-ADO", "NFNTSMC", "FNTSMC", "NTSMC"]
    m.x0s = [(float(i), 0.0) for i in range(5)]
    with pytest.raises(ScenarioError, match=r"4 controllers × 5 initial states = 20 runs; at most 16"):
        m.to_scenario()


def test_an_error_message_never_serializes_the_whole_input(monkeypatch) -> None:
    d = load_preset("vdp-test1").to_dict()
    d["runs"] = d["runs"] * 100_000  # 300 000 runs
    serialized: list[int] = []
    dumps = json.dumps

    def spy(obj, *args, **kwargs):
        out = dumps(obj, *args, **kwargs)
        serialized.append(len(out))
        return out

    monkeypatch.setattr(scenario_mod.json, "dumps", spy)
    with pytest.raises(ScenarioError, match="at most 16 items") as err:
        scenario_from_dict(d)
    assert len(str(err.value)) < 200
    assert max(serialized, default=0) < 1000  # was the whole list: about 30 MB of JSON


def test_a_megabyte_of_initial_states_from_a_tab_is_refused_at_once(dash) -> None:
    with tab(dash) as (client, app):
        before, requests = app.model.to_dict(), app.requests
        mark = client.mark()
        client.set_value(app.scenario_panel.widgets["more"]._impl.uuid, "5, -2; " * 150_000)
        warning = app.scenario_panel.warning
        wait_until(lambda: warning.visible and "characters" in warning.content, timeout=WAIT, what="the warning")
        assert f"at most {MAX_X0_TEXT:,}" in warning.content and len(warning.content) < 300
        assert app.model.to_dict() == before and app.requests == requests
        # The tab still answers: a short list is taken.
        client.set_value(app.scenario_panel.widgets["more"]._impl.uuid, "5, -2; 8, -1")
        settled(app, app.published + 1)
        assert [r.x0 for r in app.last.scenario.runs][-2:] == [(5.0, -2.0), (8.0, -1.0)]
        assert client.mark() > mark


# -- item 8: what a tab keeps of its uploads ------------------------------------------------------


def test_a_tab_keeps_its_last_uploads_only(dash) -> None:
    with tab(dash) as (client, app):
        button = app.export_panel.upload._impl.uuid
        base = json.loads(scenario_to_json(load_preset("vdp-test1")))
        base["t_final"] = 0.2
        n = MAX_UPLOADS + 4
        for i in range(n):
            upload(client, button, f"u{i}.json", json.dumps({**base, "name": f"u{i}"}).encode())
            wait_until(lambda: app.preset_label == f"{UPLOAD_PREFIX}u{i}", timeout=WAIT, what=f"upload {i}")
        settled(app, app.published + 1)
        assert list(app.uploaded) == [f"{UPLOAD_PREFIX}u{i}" for i in range(n - MAX_UPLOADS, n)]
        options = list(app.scenario_panel.preset.options)
        assert options == list(preset_names()) + list(app.uploaded)
        assert app.scenario_panel.preset.value == f"{UPLOAD_PREFIX}u{n - 1}"
        assert app.last.scenario.name == f"u{n - 1}"
        # Uploading a kept one again makes it the newest, nothing is dropped.
        upload(client, button, "again.json", json.dumps({**base, "name": f"u{n - MAX_UPLOADS}"}).encode())
        wait_until(lambda: app.preset_label == f"{UPLOAD_PREFIX}u{n - MAX_UPLOADS}", timeout=WAIT, what="re-upload")
        assert len(app.uploaded) == MAX_UPLOADS and list(app.uploaded)[-1] == f"{UPLOAD_PREFIX}u{n - MAX_UPLOADS}"
