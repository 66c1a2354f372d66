"""The guided tour: every step loads a valid scenario, every quoted number is computed, and walking
the tour in a served dashboard applies each step."""

from __future__ import annotations

import re
import string

import numpy as np
import pytest

from ftsmc.app.dashboard.panels.timeseries import CHART_ORDER, build_plots
from ftsmc.app.dashboard.tour import facts as tour_facts
from ftsmc.app.dashboard.tour.charts import figure_table, step_figures
from ftsmc.app.dashboard.tour.facts import signal_text
from ftsmc.app.dashboard.tour.model import TourStep, as_shown, shown, shown_step
from ftsmc.app.dashboard.tour.notes import section, sections
from ftsmc.app.dashboard.tour.panel import sweep_figure
from ftsmc.app.dashboard.tour.steps import STEPS, step_index
from ftsmc.app.dashboard.tour.worksheet import answer_key_html, worksheet_html
from ftsmc.app.views.mathml import math_segments, strip_math
from ftsmc.app.views.metrics import cell, run_metrics
from ftsmc.app.views.style import COLOUR_NAMES
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import scenario_from_dict, scenario_to_dict
from tests.support.dash_tabs import served, wait_until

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
    r"step \d+",  # a reference to another step of the tour
]
#: Colour words a text might use; each one a step uses must be drawn in that step.
_COLOUR_WORDS = r"\b(pink|blue|green|red|orange|purple|gold|grey|gray|black|yellow|brown|violet)\b"


def _placeholders(template: str) -> set[str]:
    return {name for _, name, _, _ in string.Formatter().parse(strip_math(template, " ")) if name}


def _stray_numbers(template: str) -> list[str]:
    # Formulas may hold indices and small constants only (x_1, psi - 1, 0 < phi < 1).
    maths = " ".join(math_segments(template))
    bad = [x for x in re.findall(r"\d+(?:\.\d+)?", re.sub(r"[_^]\{*\d+", "", maths)) if not (x.isdigit() and int(x) <= 2)]
    text = re.sub(r"\{[^}]*\}", "", strip_math(template, " "))
    for pat in _ALLOWED:
        text = re.sub(pat, "", text)
    found = re.findall(r"\d+(?:\.\d+)?", text)
    return bad + [x for x in found if not (x.isdigit() and int(x) <= 2)]


def test_steps_are_unique_and_name_real_presets() -> None:
    keys = [s.key for s in STEPS]
    assert len(set(keys)) == len(keys) >= 12
    assert all(s.preset in preset_names() for s in STEPS)
    assert step_index("critical") == keys.index("critical")
    # The errata are one step, the reality checks have the room.
    assert sum("printed" in s.title.lower() for s in STEPS) == 0
    assert {"effort", "sampling", "noise", "observer_init"} <= set(keys)


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.key)
def test_every_step_applies_to_a_valid_scenario(step: TourStep) -> None:
    for version in range(len(step.versions) + 1):
        sc = step.scenario(version)
        assert scenario_from_dict(scenario_to_dict(sc)) == sc  # a preset file would load it the same
        assert sc.runs
        if version:
            assert sc != step.scenario(0)


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.key)
def test_every_step_asks_first_and_names_only_what_is_drawn(step: TourStep) -> None:
    facts = step.numbers()
    question, answer = step.render_question(facts)
    assert question.strip() and answer.strip() and "{" not in answer
    for template in (step.predict, step.answer):
        assert _stray_numbers(template) == [], template
    assert _placeholders(step.predict) | _placeholders(step.answer) <= set(facts)
    # Every colour word of the text is declared, and each declared one is drawn in this step.
    words = {w.lower() for t in (step.text, step.look, step.predict, step.answer) for w in re.findall(_COLOUR_WORDS, t, re.I)}
    assert words == set(step.colours), (words, step.colours)
    if step.colours:
        from ftsmc.app.views.phase import phase_figure
        sh = shown_step(step)
        fig = phase_figure(sh.scenario, list(sh.traces), 0, 1)
        drawn = {str(v).lower() for v in re.findall(r"#[0-9a-fA-F]{6}", fig.to_json())}
        for w in step.colours:
            assert {c.lower() for c in COLOUR_NAMES[w]} & drawn, w
    # The charts a step names exist in its Time series tab.
    sh = shown_step(step)
    keys = {spec.key for spec in build_plots(sh.scenario, list(sh.traces), 0)}
    assert set(step.charts) <= keys, (step.charts, keys)


@pytest.mark.parametrize("step", [s for s in STEPS if s.facts is not None], ids=lambda s: s.key)
def test_quoted_metrics_are_the_metrics_tabs_cells(step: TourStep) -> None:
    """A number the Metrics tab shows is quoted as the tab shows it, from the scenario the tab simulates."""
    facts = step.numbers()
    for name, (version, label, key, joint, unit) in facts.cells.items():
        sh = shown_step(step, version)
        assert sh.scenario == as_shown(step.scenario(version))
        rows = [r for r in run_metrics(sh.scenario, list(sh.traces)) if r["label"] == label and r["joint"] == joint]
        assert len(rows) == 1, (name, label)
        assert facts[name] == cell(rows[0], key, unit=unit), name


def test_step_notes_exist_and_the_worksheet_prints() -> None:
    for step in STEPS:
        for prefix in step.notes:
            assert section(prefix), (step.key, prefix)
    crit = STEPS[step_index("critical")]
    assert "logarithmic term" in sections(crit.notes) and "Remark 4" in sections(("### 7.",))
    page = worksheet_html(STEPS[step_index("effort")], figures=False)
    assert page.startswith("<!DOCTYPE html>") and "<math" in page and "@media print" in page
    assert "Predict first" in page and "Pass criteria" in page and "Answer key" not in page
    assert "{" not in page.split("<style>")[1].split("</style>")[1]
    key = answer_key_html(crit)
    assert key.startswith("<!DOCTYPE html>") and "Answer to the prediction" in key
    assert "Paper notes" in key and "logarithmic term" in key


@pytest.mark.parametrize("step", STEPS, ids=lambda s: s.key)
def test_the_worksheet_asks_and_the_answer_key_answers(step: TourStep) -> None:
    """Predict first: the explanation's numbers answer the question, so the sheet that asks it holds
    neither them nor the answer; the answer key, a file of its own, holds both (once each)."""
    from ftsmc.app.dashboard.tour.worksheet import _md

    sheet, key = worksheet_html(step, figures=False), answer_key_html(step)
    text, _ = step.render()
    question, answer = step.render_question()
    assert _md(question) in sheet and _md(answer) not in sheet and _md(text) not in sheet
    assert key.index(_md(question)) < key.index(_md(answer)) < key.index(_md(text))
    assert key.count(_md(text)) == 1 and key.count(_md(answer)) == 1


def _checked(sh):
    return sh.scenario, list(sh.traces)


def test_challenges_pass_and_fail_on_the_metrics() -> None:
    effort = STEPS[step_index("effort")]
    ok, lines = effort.challenge.check(*_checked(shown_step(effort)))
    assert not ok and "not simulated" in lines[-1]  # the far start is the menu's version
    sh = shown_step(effort, 1)
    ok, lines = effort.challenge.check(sh.scenario, list(sh.traces))
    assert not ok and any(line.startswith("✗ max |u|") for line in lines)  # the paper's gains: too much effort
    tuned = shown("vdp-test1", tour_facts.EFFORT_OVERRIDES + ("psi2=1.3",))
    ok, lines = effort.challenge.check(tuned.scenario, list(tuned.traces))
    assert ok, lines
    init = STEPS[step_index("observer_init")]
    ok, lines = init.challenge.check(*_checked(shown_step(init)))
    assert any(line.endswith(" s against T_r = 0.744 s") and "measured 0.906 s" in line for line in lines), lines
    # Every criterion carries the unit of what it measures (the charts' axis units).
    from ftsmc.app.dashboard.panels.timeseries import unit_of

    keys = {"max_u": "u", "observer_rmse": "D"}
    for step in STEPS:
        for c in step.challenge.criteria if step.challenge else ():
            want = "s" if c.metric in ("reaching", "settling") else unit_of(step.scenario(), keys[c.metric])
            assert c.unit.strip() == want, (step.key, c.metric)
    # Not the challenge of step 4 again (issue 23): another run, other criteria.
    test1 = STEPS[step_index("test1")].challenge
    assert (effort.challenge.label, effort.challenge.criteria) != (test1.label, test1.criteria)
    sh = shown_step(init)
    assert not init.challenge.check(sh.scenario, list(sh.traces))[0]
    fixed = shown("vdp-test2", tour_facts.OBS_INIT_OVERRIDES + ("alpha4=2", "beta4=2"))
    assert init.challenge.check(fixed.scenario, list(fixed.traces))[0]
    dodged = shown("vdp-test2", ("alpha4=2", "beta4=2"))  # D̂(0) put back to 0: not allowed
    ok, lines = init.challenge.check(dodged.scenario, list(dodged.traces))
    assert not ok and any("keep D_hat" in line for line in lines)


def test_the_arm_charts_keep_their_order_and_mark_the_load_change() -> None:
    sh = shown("arm-load")
    specs = build_plots(sh.scenario, list(sh.traces), 0)
    keys = [s.key for s in specs]
    assert keys == sorted(keys, key=CHART_ORDER.index) and keys[0] == "q"
    for spec in specs:
        if spec.key in ("e1", "s", "u"):
            assert any(str(se.get("label", "")).startswith("load change (t = 2 s)") for se in spec.series), spec.key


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
    # Step 2 shows reaching, then sliding: R entered well after |s| is within the tolerance (not so
    # with the preset's surface gains, the menu's version, where the phases overlap).
    rg = tour_facts.facts_regions()
    for i in range(3):
        assert float(rg[f"settle{i}"]) > float(rg[f"reach{i}"]) + 0.5
        assert float(rg[f"settle_p{i}"]) < float(rg[f"reach_p{i}"])
    w = tour_facts.facts_welcome()
    # Bound (42) is nearly tight for the arm (on s = 0 at 90-100 % of T_r), (47) is not (under 60 % of T).
    assert all(90 <= int(w[k]) <= 100 for k in ("pz1", "pz2")) and all(80 <= int(w[k]) < 90 for k in ("pr1", "pr2"))
    assert int(w["pset"]) < 60 and float(w["r1"]) < float(w["z1"]) < float(w["Tr"])
    f = tour_facts.facts_test1()
    # The issue's and the notes' figures, at the Metrics tab's precision (from every step).
    assert (f["r_nfntsmc"], f["r_fntsmc"], f["r_ntsmc"]) == ("0.683", "0.741", "0.872")
    assert (f["u_nfntsmc"], f["u_fntsmc"], f["u_ntsmc"]) == ("1339", "309.9", "309.9")
    assert all(float(f[f"r_{c}"]) < float(f[f"z_{c}"]) < float(f[f"b_{c}"]) for c in ("nfntsmc", "fntsmc", "ntsmc"))
    # With the observer, far starts are on s = 0 just after T_r but before T* + T_r (Theorem 2's T* term).
    ft = tour_facts.facts_fixed_time()
    assert int(ft["n_late"]) >= 1 and float(ft["Tr_test3"]) < float(ft["zero_max"]) < float(ft["t_star_tr"])
    o = tour_facts.facts_omega()
    assert (o["slope1"], o["slope0"]) == ("7.42", "3.52")  # Fig. 1 check in the notes
    assert float(o["s0"]) > 0.5 and float(o["x1_end"]) < 1e-12  # starts off the surface; no steady-state error
    c = tour_facts.facts_critical()
    assert float(c["Tr_p"]) < float(c["log_reach"]) < float(c["Tr_d"])  # printed bound broken, derived holds
    assert (c["Tr_d"], c["Tr_p"], c["ratio"]) == ("0.811", "0.296", "8")  # the whole T_r is not off by beta/alpha
    assert float(c["log_d"]) / float(c["log_p"]) == pytest.approx(8, rel=1e-2)
    assert float(c["od_p"]) > float(c["Tr1"]) > float(c["od_d"])
    assert c["above"] == c["n3"] == c["pass_l2"] == "3" and c["Tr_l2"] == "0.911"  # the Metrics tab's pass, pass, pass
    assert float(c["drift_ok"]) < 1e-8 and int(c["drift_c"]) > 10 and int(c["drift_g"]) > 10
    ch = tour_facts.facts_chattering()
    assert float(ch["share"]) < 1.0  # neither chatters: under 1 % of u above 20 Hz (the honest claim)
    assert float(ch["cv_ado"]) < 1e-2 * float(ch["uv"])
    assert float(ch["sv_no"]) > 1000 * float(ch["sv_ado"])  # the clear difference is the offset
    e = tour_facts.facts_effort()
    assert float(e["u_far"]) > 1e6 and float(e["r_far"]) < float(e["Tr"])
    n = tour_facts.facts_noise()
    assert n["rmse_noisy"] == "0.47" and float(n["rmse_ideal"]) < 0.1
    i = tour_facts.facts_observer_init()
    assert float(i["reach"]) > float(i["Tr"]) == pytest.approx(0.744) and float(i["reach_paper"]) < float(i["Tr"])
    # Once v > |D'|, Lemma 1 (4) bounds Lambda: t0 + 1/(a4 (psi4 - 1)) + 1/(b4 (1 - phi4)) + T_r bounds the reaching.
    assert float(i["T_lam"]) == pytest.approx(1 / (0.5 * 1) + 1 / (0.5 * 0.5))
    assert float(i["T_all"]) == pytest.approx(6.93, abs=0.01) and float(i["reach"]) < float(i["T_all"])
    # Noise: v sits at its floor eta1 while |D'| is far above it; Theorem 1's premise never holds.
    assert float(n["v_hi"]) < 1.1 * float(n["eta1"]) and float(n["ddot"]) > 5 and n["gain_noisy"] == "never"
    assert float(n["chi_noisy"]) < 0.05 * float(n["chi_clean"])
    # The torque limit flips the ranking: NTSMC first with it, NFNTSMC without.
    a = tour_facts.facts_actuator()
    assert (a["first_lim"], a["first_free"]) == ("NTSMC", "NFNTSMC") and float(a["r_lim"]) > float(a["Tr"])
    assert float(a["t_sat2"]) > 1.0 > 0.1 > float(a["t_sat1"]) and float(a["t_sat2_nt"]) < 0.3 * float(a["t_sat2"])
    assert float(a["u_free2"]) > 500  # NFNTSMC asks joint 2 for over 30 times its 15 N m
    # Sampling: at dt = 1e-2 reaching later, settling earlier, NTSMC first, V levelling in a wider band.
    sm = tour_facts.facts_sampling()
    assert float(sm["r2"]) > float(sm["r_base"]) and float(sm["s2"]) < float(sm["s_base"])
    assert (sm["first_base"], sm["first2"]) == ("NFNTSMC", "NTSMC") and float(sm["V2"]) > 1e6 * float(sm["V0"])
    assert abs(float(sm["x2_held"])) > 1.5 * abs(float(sm["x2_fast"])) and float(sm["x1_held"]) < float(sm["x1_fast"])
    assert int(sm["flip2"]) > 80  # on the surface the held law overshoots: s changes sign almost every step


def test_fixed_time_sweep_saturates_and_the_finite_time_one_grows() -> None:
    fixed, finite = tour_facts.sweep(), tour_facts.sweep(tour_facts.FINITE_TIME)
    assert all(s == "ok" for s in fixed.status + finite.status)
    assert fixed.norm.max() / fixed.norm.min() >= 999  # three decades
    assert np.nanmax(fixed.reaching) < fixed.bound_reaching
    assert np.nanmax(fixed.settling) < fixed.bound_total
    # From |x(0)| = 3 to 10 NFNTSMC's reaching time stays put; super-twisting's keeps growing,
    # monotonically in |x(0)| in each direction, by a factor of over 50 across the sweep.
    far = fixed.norm >= 3.0
    assert np.ptp(fixed.reaching[far]) < 0.05
    n = len(tour_facts.SWEEP_RADII)
    for k in range(len(tour_facts.SWEEP_DIRECTIONS)):
        assert np.all(np.diff(finite.reaching[k * n:(k + 1) * n]) > 0)
    assert finite.reaching[np.argmax(finite.norm)] > 50 * finite.reaching[np.argmin(finite.norm)]
    assert finite.reaching.max() > 4 * fixed.bound_reaching and np.isnan(finite.bound_reaching)
    fig = sweep_figure()
    # Two laws in two directions, T_r and the limit line; every point of both sweeps drawn.
    assert len(fig.data) == 6 and all(len(tr.x) > 0 for tr in fig.data)
    assert sum(len(tr.x) for tr in fig.data[:4]) == fixed.norm.size + finite.norm.size
    assert fig.layout.xaxis.type == "log" and fig.layout.legend.y > 0.5  # inside the plot: the axis label stays clear


def test_the_largest_initial_state_matches_direct_runs() -> None:
    import dataclasses

    from ftsmc.core.simulate import simulate

    ft = tour_facts.facts_fixed_time()
    lim = tour_facts.largest_x0()
    assert lim.dt == load_preset(tour_facts.SWEEP_PRESET).dt and lim.failed_status == "diverged"
    assert lim.largest < lim.smallest_failed < 1.01 * lim.largest
    assert (ft["x_lim"], ft["x_fail"]) == (f"{lim.largest:.3g}", f"{lim.smallest_failed:.3g}")
    # Both sides of the limit, simulated directly: the one below reaches the surface within T_r, the one above diverges.
    sc = apply_overrides(load_preset(tour_facts.SWEEP_PRESET), ["t_final=6", "options.max_samples=3000"])
    below = simulate(sc, dataclasses.replace(sc.runs[0], x0=(lim.largest, 0.0)))
    above = simulate(sc, dataclasses.replace(sc.runs[0], x0=(lim.smallest_failed, 0.0)))
    assert below.status == "ok" and float(np.abs(below["s"][-1, 0])) < 1e-3
    assert above.status == "diverged"
    assert float(ft["x_lim_fine"]) > 2 * float(ft["x_lim"])  # a finer step takes a farther start
    # The sweep's farthest start on the x1 axis, simulated directly under each law: the same reaching times
    # (to the recorded samples' spacing) as the sweep and the step's text.
    from ftsmc.core.metrics import reaching_time

    far = len(tour_facts.SWEEP_RADII) - 1
    for overrides, key in (((), "f_large"), (tour_facts.FINITE_TIME, "l_large")):
        sc_l = apply_overrides(sc, list(overrides))
        tr = simulate(sc_l, dataclasses.replace(sc_l.runs[0], x0=(tour_facts.SWEEP_RADII[far], 0.0)))
        direct = float(reaching_time(tr)[0])
        assert direct == pytest.approx(tour_facts.sweep(overrides).reaching[far], abs=5e-3)
        assert direct == pytest.approx(float(ft[key]), abs=5e-3)
    assert float(ft["jump"]) < -1000  # the first held step alone throws x2 by over a thousand


def test_signal_text_reads_like_the_paper() -> None:
    assert signal_text(load_preset("vdp-test2").disturbance) == "3 sin(0.5πt) + 0.5 sin(2πt)"
    arm = load_preset("arm-test2").disturbance
    assert (signal_text(arm, 0), signal_text(arm, 1)) == ("5 cos(πt)", "2 sin(πt)")


# -- the tour in a served dashboard ------------------------------------------------------------------


def test_walking_the_tour_applies_each_step() -> None:
    from dataclasses import asdict

    from tests.support.viser_client import ViserClient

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
                wait_until(lambda: tour.text.content == text and tour.reveal.visible, 30.0, f"step {i + 1} text")
                # Predict first: the explanation (its numbers answer the question) waits for Reveal.
                assert not tour.text.visible and not tour.answer.visible and not tour.figure.visible
                assert not tour.tables_folder.visible  # the charts' numbers answer too
                client.set_value(tour.reveal._impl.uuid, True)
                wait_until(lambda: tour.text.visible and tour.answer.visible, 10.0, f"step {i + 1} revealed")
                assert tour.figure.visible == (step.figure is not None)
                # Every chart the step names has a text alternative (issue 23, item 17).
                assert tour.tables_folder.visible == bool(step_figures(step)), step.key
                assert tour.tables.content.count("as a table") == len(step_figures(step)), step.key
                assert tour.back.disabled == (i == 0) and tour.next.disabled == (i == len(STEPS) - 1)
                if step.versions:
                    shown_n = tour.shown
                    client.set_value(tour.versions._impl.uuid, step.versions[-1].label)
                    wait_until(lambda: tour.shown > shown_n, 10.0, f"step {i + 1} alternative")
                    alt = step.scenario(len(step.versions))
                    assert app.model.options == alt.options
                    assert {k: tuple(v) for k, v in app.model.gains.items()} == dict(alt.gains)
                    assert asdict(app.model.options) != asdict(want.options) or alt.gains != want.gains or \
                        alt.runs != want.runs or alt.dt != want.dt or alt.name != want.name or alt.loop != want.loop
                    client.set_value(tour.versions._impl.uuid, "as in the step")
                    wait_until(lambda: app.model.options == want.options and tour.shown > shown_n + 1, 10.0, "back")
            # Back goes one step back and loads it again.
            shown = tour.shown
            client.set_value(tour.back._impl.uuid, True)
            wait_until(lambda: tour.index == len(STEPS) - 2 and tour.shown > shown, 10.0, "back")
            assert app.model.base.name == STEPS[-2].scenario().name
            wait_until(lambda: tour.text.content == STEPS[-2].render()[0], 30.0, "text of the step gone back to")
            sweep_step = STEPS[step_index("fixed_time")]
            assert sweep_step.figure == "sweep"


def test_the_learn_text_is_mathml_with_a_notation_box_and_gain_effects() -> None:
    from ftsmc.app.dashboard.model.ranges import EFFECTS, SPECS, hint
    from ftsmc.app.dashboard.tour.learn import learn_markdown

    for name in ("vdp-test1", "arm-test2"):
        text = learn_markdown(load_preset(name))
        assert text.count("<math") > 20 and "$" not in re.sub(r"<math.*?</math>", "", text, flags=re.S)
        assert "#### Notation" in text and "switched" in text and "equivalent control" in text
        assert "#### What each gain does" in text
    # Each slider's hint says what raising the gain does and what it costs.
    for n, spec in SPECS.items():
        h = hint(spec)
        assert (EFFECTS[n] in h) if n in EFFECTS else (spec.meaning in h), n
    assert "cost" in EFFECTS["alpha2"] and "peak |u|" in EFFECTS["alpha2"]
    # Any psi2 > 1 is fixed time (Lemma 3): raising it does not make the time independent of s(0), it
    # shrinks the bound; the sweep measures it (reaching times of the paper's psi2 from |x(0)| = 2 to 12).
    assert EFFECTS["psi2"].startswith("any psi2 > 1") and "only shrinks" in EFFECTS["psi2"]


#: A formula written as Unicode text: a Greek letter, a relation, a dot or hat accent, sig(, x1, T_r.
UNICODE_FORMULA = re.compile(r"[α-ωΑ-Ωϖ≤≥≠−^\u0302\u0307\u0308]|\bsig\(|\b[xqe][12]\b|\bT_[rs]\b")


def _learn_sections(sc) -> dict[str, str]:
    """Each Learn section's own text (LaTeX before MathML), without the scenario's own words."""
    from ftsmc.app.dashboard.tour import learn

    fig = learn.figure_section(sc)
    out = {"figures": fig.split("Paper figures reproduced here:", 1)[1] if sc.figures else "",
           "real loop": learn.real_loop_section(sc).split("\n\n", 1)[0],  # then the scenario's note
           "phases": learn.phases_section(), "surface": learn.surface_section(sc),
           "bound": learn.bound_section(sc), "observer": learn.observer_section(sc),
           "printed": learn.printed_section(),
           # The gains table: its symbol column (the effects are the sliders' plain-text hints).
           "gains": "\n".join(r.split("|")[1] for r in learn.gains_section().splitlines()[1:])}
    return {k: v for k, v in out.items() if v}


@pytest.mark.parametrize("name", ["vdp-test1", "arm-test2", "vdp-1khz-adc", "arm-torque-limit"])
def test_every_learn_section_writes_its_formulas_as_mathml(name: str) -> None:
    from ftsmc.app.dashboard.tour.learn import learn_markdown

    sc = load_preset(name)
    for key, text in _learn_sections(sc).items():
        assert math_segments(text), key
        left = UNICODE_FORMULA.findall(strip_math(text))
        assert not left, (key, left)  # a formula outside $...$ would reach the page as plain text
    md = learn_markdown(sc)
    for part in md.split("#### ")[1:]:
        if part.startswith("What this scenario shows") and not sc.figures:
            continue  # only the scenario's own (escaped) words: nothing to typeset
        assert "<math" in part, part[:60]  # every section, with its equation numbers, in MathML
    for n in ("(42)", "(45)", "(47)", "(18)-(25)", "(22)-(23)", "(24)-(25)"):
        assert n in md


@pytest.mark.parametrize("overrides", [[], ["gains.alpha2=4", "gains.beta2=2.5", "options.bounds_as_printed=true"],
                                       ["gains.alpha1=3", "gains.psi1=2.2", "gains.phi2=0.7"]])
def test_learn_bounds_are_the_current_gains_theorem2_bounds(overrides: list[str]) -> None:
    from ftsmc.app.dashboard.tour.learn import learn_markdown
    from ftsmc.core.bounds import scenario_bounds

    sc = apply_overrides(load_preset("vdp-test1"), overrides)
    b = scenario_bounds(sc)[0]
    md = learn_markdown(sc)
    shown = {eq: re.search(rf"\({eq}\)\*\* = (?:<math.*?</math> = )?([0-9.e+-]+) s", md, re.S) for eq in (42, 45, 47)}
    assert all(shown.values()), shown
    for eq, want in ((42, b.reaching), (45, b.sliding), (47, b.total)):
        text = shown[eq].group(1)
        assert text == f"{want:.3g}" and float(text) == pytest.approx(want, rel=5e-3), (eq, text, want)


def test_learn_builds_no_mathml_from_scenario_text() -> None:
    from dataclasses import replace

    from ftsmc.app.dashboard.tour.learn import learn_markdown

    sc = load_preset("arm-torque-limit")
    plain = learn_markdown(sc)
    evil = replace(sc, title="$<b>x</b>$", description="a $\\alpha$ b <img src=x> $y$",
                   notes={**sc.notes, "real_loop": "$\\beta$ <script>1</script>"})
    md = learn_markdown(evil)
    assert md.count("<math") == plain.count("<math")  # the scenario's $...$ stays text
    assert "<b>x" not in md and "<img" not in md and "<script" not in md
    assert "&#36;&#60;b&#62;x&#60;/b&#62;&#36;" in md and "&#36;&#92;beta&#36;" in md


def test_the_concept_steps_measure_what_they_claim() -> None:
    """Issue 23, item 13: the reaching condition, the equivalent control, matched/unmatched, the singularity."""
    rc = tour_facts.facts_reaching_condition()
    # The sign law meets s s' <= -eta |s| with eta = K - max|D|; (37) has no such eta near s = 0 but
    # meets |s|' <= -beta2 |s|^phi2 (39) once the observer has converged.
    assert rc["share_smc"] == rc["share_ado"] == "100"
    assert float(rc["slowest_smc"]) >= float(rc["eta"]) > 0 and float(rc["z_smc"]) <= float(rc["t_eta"])
    assert float(rc["slowest_ado"]) < 0.1 * float(rc["eta"])
    assert float(rc["ratio_min"]) == pytest.approx(float(rc["beta2"]), rel=0.05)
    eq = tour_facts.facts_equivalent_control()
    # Averaged over the window, the switching u is the continuous law's u (u_eq) to about 1 % of K.
    assert float(eq["rms_avg"]) < 0.02 * float(eq["K"]) < 0.05 * float(eq["rms_raw"])
    m = tour_facts.facts_matched()
    assert float(m["x1_ado"]) < 1e-6 < 1e-2 < float(m["x1_no"])
    # The unmatched offset solves (15) on s = 0: alpha1 x1 + beta1 omega(x1) = d_u (inside the linear region).
    from ftsmc.core.functions import omega, omega_coeffs

    sc = load_preset("vdp-test2")
    g = {k: sc.gain(k) for k in ("alpha1", "beta1", "psi1", "phi1", "delta", "theta")}
    vp, sg = omega_coeffs(g["phi1"], g["delta"], g["theta"])
    for i, d_u in enumerate(tour_facts.UNMATCHED_D):
        x = tour_facts.sliding_offset(sc, d_u)
        assert g["alpha1"] * x + g["beta1"] * omega(x, g["psi1"], g["phi1"], g["delta"], g["theta"], vp, sg) == \
            pytest.approx(d_u, rel=1e-9)
        assert m[f"xs{i}"] == f"{x:.3g}"
    # Without the patch the peak at the crossing grows with a finer step (a singularity at the
    # integrator's resolution); with it the peak stays within 2 %, and far below.
    s = tour_facts.facts_singularity()
    on = [tour_facts.crossing(load_preset("vdp-test1").gain("delta"), dt).u_peak for dt in tour_facts.SING_DTS]
    off = [tour_facts.crossing(tour_facts.PATCH_OFF_DELTA, dt).u_peak for dt in tour_facts.SING_DTS]
    assert off[1] > 1.3 * off[0] > 3 * on[0] and on[1] == pytest.approx(on[0], rel=0.02)
    assert s["term_formula"] == s["term_off1"]  # the measured term is beta1 phi1 |x1|^(phi1 - 1) |x2|
    assert float(s["u_cell_off"]) > float(s["u_cell_on"]) == pytest.approx(float(s["u0_on"]), rel=1e-3)


@pytest.mark.parametrize("step", [s for s in STEPS if s.charts or s.figure], ids=lambda s: s.key)
def test_every_tour_chart_has_a_text_alternative(step: TourStep) -> None:
    """Item 17: a table per chart (each named curve with its least, largest and last value, as drawn),
    and on the worksheet an alt text that names the curves without their numbers."""
    from ftsmc.app.dashboard.tour.charts import figure_alt

    for caption, fig in step_figures(step):
        table = figure_table(caption, fig)
        named = [tr for tr in fig.data if tr.name and tr.x is not None and
                 np.isfinite(np.array([np.nan if v is None else v for v in tr.y], dtype=float)).any()]
        rows = [r for r in table.splitlines() if r.startswith("| ") and not r.startswith(("| chart", "| ---"))]
        assert len(rows) == len(named) > 0
        for tr, row in zip(named, rows):
            y = np.array([np.nan if v is None else v for v in tr.y], dtype=float)
            x = np.array([np.nan if v is None else v for v in tr.x], dtype=float)
            y = y[np.isfinite(y) & np.isfinite(x)]
            cells = [c.strip() for c in row.strip("|").split(" | ")]
            assert cells[-3:] == [f"{y.min():.4g}", f"{y.max():.4g}", f"{y[-1]:.4g}"], (step.key, tr.name)
        alt = figure_alt(caption, fig)
        assert all(str(tr.name) in alt for tr in named)
    # Dashed curves (the second of a pair in one colour) carry markers too.
    if step.charts:
        from ftsmc.app.dashboard.tour.charts import timeseries_figure

        for tr in timeseries_figure(step).data:
            if tr.line.dash == "dash" and tr.x is not None and tr.x[0] is not None:
                assert "markers" in tr.mode and tr.marker.symbol, (step.key, tr.name)
