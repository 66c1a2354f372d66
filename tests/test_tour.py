"""The guided tour: every step loads a valid scenario, every quoted number is computed, and walking
the tour in a served dashboard applies each step."""

from __future__ import annotations

import re
import string

import numpy as np
import pytest

from ftsmc.app.dashboard.tour import steps as tour_steps
from ftsmc.app.dashboard.tour.panel import sweep_figure
from ftsmc.app.dashboard.tour.steps import STEPS, TourStep, signal_text
from ftsmc.core.metrics import reaching_time
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import scenario_from_dict, scenario_to_dict
from dash_tabs import served, wait_until

pytestmark = pytest.mark.timeout(120)

#: Number-like text that may stay in a template: equation, figure, lemma, section and reference
#: numbers, subscripts (α1, x2, q̇d), and the constants 0, 1, 2 of the formulas.
_ALLOWED = [
    r"\(\d+\)",  # (15)
    r"Figs?\. \d+[a-c]?(?:(?:, |-)\d+[a-c]?)*",  # Fig. 2, Figs. 4, 5, Figs. 11-12
    r"(?i:Lemma|Theorem|Proposition|Assumption|Remark|Definition|test|Section) [\dIVX.]+",
    r"3D",
    r"\[\d+\]",  # [37]
    r"(?m)^\d+\. ",  # a numbered list
    r"[A-Za-zα-ωΑ-Ωϖ̂̇ξ]\d",  # α1, ψ2, x1, V3
]


def _placeholders(template: str) -> set[str]:
    return {name for _, name, _, _ in string.Formatter().parse(template) if name}


def _stray_numbers(template: str) -> list[str]:
    text = re.sub(r"\{[^}]*\}", "", template)
    for pat in _ALLOWED:
        text = re.sub(pat, "", text)
    found = re.findall(r"\d+(?:\.\d+)?", text)
    return [x for x in found if not (x.isdigit() and int(x) <= 2)]


def test_steps_are_unique_and_name_real_presets() -> None:
    keys = [s.key for s in STEPS]
    assert len(set(keys)) == len(keys) >= 12
    assert all(s.preset in preset_names() for s in STEPS)
    assert tour_steps.step_index("log_term") == keys.index("log_term")


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.key)
def test_every_step_applies_to_a_valid_scenario(step: TourStep) -> None:
    for alt in (False, True) if step.alt else (False,):
        sc = step.scenario(alt)
        assert scenario_from_dict(scenario_to_dict(sc)) == sc  # a preset file would load it the same
        assert sc.runs
    if step.alt:
        assert step.scenario(True) != step.scenario(False)


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.key)
def test_every_quoted_number_is_computed(step: TourStep) -> None:
    """The template holds no number of its own; every placeholder is filled by running the code."""
    for template in (step.text, step.look):
        assert _stray_numbers(template) == [], template
    facts = step.numbers()
    assert _placeholders(step.text) | _placeholders(step.look) <= set(facts)
    text, look = step.render(facts)
    assert "{" not in text and "n/a" not in text, text
    assert re.search(r"\d\.\d", text) or not facts, "a step with facts quotes at least one measured number"


def test_numbers_agree_with_the_metrics_and_the_notes() -> None:
    # Spot checks against independent computations (and docs/paper-notes.md's figures).
    f = tour_steps.facts_test1()
    _, trs = tour_steps.run("vdp-test1")
    for tr in trs:
        assert f[f"r_{tr.controller}"] == f"{reaching_time(tr)[0]:.3f}"
    assert (f["r_nfntsmc"], f["r_fntsmc"], f["r_ntsmc"]) == ("0.683", "0.741", "0.872")  # the notes' Test 1 line
    o = tour_steps.facts_omega()
    assert (o["slope1"], o["slope0"]) == ("7.42", "3.52")  # Fig. 1 check in the notes
    log = tour_steps.facts_log_term()
    assert float(log["Tr_p"]) < float(log["reach"]) < float(log["Tr_d"])  # printed bound broken, derived holds
    od = tour_steps.facts_omega_dot()
    assert float(od["p_nfntsmc"]) > float(od["Tr"]) > float(od["d_nfntsmc"])
    rx = tour_steps.facts_reaching_exponent()
    assert rx["above"] == rx["n"] == "3"
    cg = tour_steps.facts_coriolis_gravity()
    assert float(cg["drift_ok"]) < 1e-8 and int(cg["drift_c"]) > 10 and int(cg["drift_g"]) > 10
    ch = tour_steps.facts_chattering()
    assert float(ch["share"]) < 1.0  # neither chatters: under 1 % of u above 20 Hz (the honest claim)
    assert float(ch["cv_ado"]) < 1e-2 * float(ch["uv"])
    assert float(ch["sv_no"]) > 1000 * float(ch["sv_ado"])  # the clear difference is the offset


def test_fixed_time_sweep_saturates_and_the_near_linear_one_grows() -> None:
    fixed, linear = tour_steps.sweep(), tour_steps.sweep(tour_steps.NEAR_LINEAR)
    assert all(s == "ok" for s in fixed.status + linear.status)
    assert np.nanmax(fixed.reaching) < fixed.bound_reaching
    assert np.nanmax(fixed.settling) < fixed.bound_total
    # From |x(0)| = 2 to 12 the fixed-time reaching time stays put; the near-linear one keeps growing.
    far = fixed.norm >= 2.0
    assert np.ptp(fixed.reaching[far]) < 0.05
    assert np.ptp(linear.reaching[far]) > 0.2
    assert np.corrcoef(np.log(linear.norm[far]), linear.reaching[far])[0, 1] > 0.9
    fig = sweep_figure()
    assert len(fig.data) == 4 and all(len(tr.x) > 0 for tr in fig.data)


def test_signal_text_reads_like_the_paper() -> None:
    assert signal_text(load_preset("vdp-test2").disturbance) == "3 sin(0.5πt) + 0.5 sin(2πt)"
    arm = load_preset("arm-test2").disturbance
    assert (signal_text(arm, 0), signal_text(arm, 1)) == ("5 cos(πt)", "2 sin(πt)")


# -- the tour in a served dashboard ------------------------------------------------------------------


def test_walking_the_tour_applies_each_step() -> None:
    from dataclasses import asdict

    from viser_client import ViserClient

    with served("arm-test2") as dash:
        with ViserClient(dash.port, timeout=10.0) as client:
            app = dash.wait_for_client()
            tour = app.tour
            client.wait_for(lambda c: c.try_find("Start the tour", type="button"), timeout=20.0)
            for i, step in enumerate(STEPS):
                shown = tour.shown
                client.set_value(tour.next._impl.uuid, True)  # "Start the tour", then "Next"
                wait_until(lambda: tour.shown > shown, 10.0, f"step {i + 1} applied")
                want = step.scenario()
                assert tour.index == i
                assert app.model.base.name == want.name == load_preset(step.preset).name
                assert {k: tuple(v) for k, v in app.model.gains.items()} == dict(want.gains), step.key
                assert [r.x0 for r in app.model.runs()] == [r.x0 for r in want.runs], step.key
                assert app.model.options == want.options
                # The tab received the step's header and, once computed, its text with the numbers.
                header = f"step {i + 1} of {len(STEPS)}"
                client.wait_for(lambda c: any(header in (e.content or "") for e in c.elements(type="markdown")),
                                timeout=10.0)
                text, _ = step.render()
                wait_until(lambda: tour.text.content == text, 30.0, f"step {i + 1} text")
                assert tour.back.disabled == (i == 0) and tour.next.disabled == (i == len(STEPS) - 1)
                if step.alt is not None:
                    shown = tour.shown
                    client.set_value(tour.alt._impl.uuid, True)
                    wait_until(lambda: tour.shown > shown, 10.0, f"step {i + 1} alternative")
                    alt = step.scenario(True)
                    assert app.model.options == alt.options
                    assert {k: tuple(v) for k, v in app.model.gains.items()} == dict(alt.gains)
                    assert asdict(app.model.options) != asdict(want.options) or alt.gains != want.gains
                    client.set_value(tour.alt._impl.uuid, False)
                    wait_until(lambda: app.model.options == want.options and tour.shown > shown + 1, 10.0, "back")
            # Back goes one step back and loads it again.
            shown = tour.shown
            client.set_value(tour.back._impl.uuid, True)
            wait_until(lambda: tour.index == len(STEPS) - 2 and tour.shown > shown, 10.0, "back")
            assert app.model.base.name == STEPS[-2].scenario().name
            wait_until(lambda: tour.text.content == STEPS[-2].render()[0], 30.0, "text of the step gone back to")
            sweep_step = STEPS[tour_steps.step_index("fixed_time")]
            assert sweep_step.figure == "sweep"
