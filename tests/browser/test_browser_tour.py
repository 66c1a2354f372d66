"""The tour in a real headless Chromium, step by step: what each step's text names is on the screen.

For every step: the tabs, Time series charts and menus the step declares exist and show; the colour
words it uses are drawn on the phase plane (as plotly renders them); its formulas arrive as MathML;
its explanation and the text alternative of its charts are on screen only after "Reveal the answer"
(predict first), which, like Start, Next and Back, is reached and pressed from the keyboard (Tab,
Enter); and every number it
quotes from the Metrics tab equals the table's cell as the browser shows it, for
the version of the step that the number belongs to (chosen in the tour's Version menu).
"""

from __future__ import annotations

import re
import time

import pytest

from ftsmc.app.dashboard.tour.model import as_shown
from ftsmc.app.dashboard.tour.steps import STEPS
from ftsmc.app.views.style import COLOUR_NAMES, hex_to_rgb
from tests.support.chromium import shot
from tests.support.dash_tabs import served, wait_until

pytestmark = [pytest.mark.browser, pytest.mark.timeout(1200)]

#: ms a page action may take: software WebGL on a shared 2-core machine stalls the page for seconds.
UI_WAIT = 60_000

#: The Metrics table's header text for each quoted key (the table is read as the browser shows it).
HEADERS = {"reaching": "reach |s|", "settling": "settle in R", "iae": "IAE", "chattering": "chatter",
           "observer_rmse": "RMSE", "gain_condition": "v > |Ḋ|", "max_u": "max |u|"}

TABLE_JS = """() => {
  const tables = Array.from(document.querySelectorAll('table')).filter(
      (t) => t.offsetParent !== null && t.innerText.includes('IAE'));
  if (!tables.length) return null;
  return Array.from(tables[0].rows, (r) => Array.from(r.cells, (c) => c.innerText.trim()));
}"""

VISIBLE_TEXT_JS = """(text) => Array.from(document.querySelectorAll('body *')).some(
  (e) => e.offsetParent !== null && e.children.length === 0 && e.textContent.trim() === text)"""
#: The top (px) of the visible element showing exactly ``text``.
TOP_JS = """(text) => Array.from(document.querySelectorAll('body *')).filter(
  (e) => e.offsetParent !== null && e.children.length === 0 && e.textContent.trim() === text)[0]
  .getBoundingClientRect().top"""


@pytest.fixture(scope="module")
def page(browser):
    with served("vdp-test1") as dash:
        context = browser.new_context(viewport={"width": 1600, "height": 1000}, accept_downloads=True)
        pg = context.new_page()
        pg.goto(dash.url)
        end = time.monotonic() + 30
        while not dash.apps:
            assert time.monotonic() < end, "no tab connected"
            time.sleep(0.05)
        app = dash.apps[next(iter(dash.apps))]
        pg.get_by_role("tab", name="Tour").first.wait_for(timeout=30_000)
        note = pg.locator("#webgl-software-rendering button")  # headless Chromium's notice covers the screenshots
        if note.count():
            note.first.click()
        yield pg, app
        context.close()


#: Whether the page shows ``text`` (innerText leaves out what is hidden).
SHOWS_JS = "(text) => document.body.innerText.replace(/\\s+/g, ' ').includes(text)"
#: The size the screenshots are taken at (a projector's).
SHOT_SIZE = {"width": 1280, "height": 720}


def _snippet(step) -> str:
    """The explanation's longest run of plain words (no markup, no formula), which no other part
    of the step (title, question, answer, what to look at) contains: a witness of the text on screen."""
    text, look = step.render()
    question, answer = step.render_question()
    others = " ".join((step.title, look, question, answer))
    plain = re.sub(r"<math.*?</math>", "|", text, flags=re.S)
    runs = sorted(re.findall(r"[A-Za-z][A-Za-z ,]{24,}[A-Za-z]", plain), key=len, reverse=True)
    return next(r for r in runs if r not in others)


#: Whether the focused element is the visible button labelled ``name``.
FOCUSED_JS = """(name) => { const e = document.activeElement;
  return !!e && e.tagName === 'BUTTON' && e.offsetParent !== null && e.innerText.trim() === name; }"""
#: Tab presses allowed to reach a button (the left panel's controls, then the right panel's tabs).
TAB_LIMIT = 400
#: The tour panel's folder with the text alternative of the step's charts.
TABLES = "The step's charts as tables (text)"


def _press_from_keyboard(pg, name: str) -> None:
    """Reach the button ``name`` with Tab from where the focus is and press it with Enter, as a
    keyboard user does (no mouse)."""
    for _ in range(TAB_LIMIT):
        pg.keyboard.press("Tab")
        if pg.evaluate(FOCUSED_JS, name):
            pg.keyboard.press("Enter")
            return
    raise AssertionError(f"the button {name!r} is not reached with Tab")


def _choose_joint(pg, app, joint: int) -> None:
    """Choose ``joint`` (0-based) in the Time series tab's Joint menu, as a user does."""
    menu = app.results.joint_series
    pg.get_by_label("Joint", exact=True).locator("visible=true").first.click(timeout=UI_WAIT, no_wait_after=True)
    pg.get_by_role("option", name=str(joint + 1), exact=True).click(timeout=UI_WAIT, no_wait_after=True)
    wait_until(lambda: str(menu.value) == str(joint + 1), 20.0, f"joint {joint + 1} chosen")
    handles = app.results.series.handles
    wait_until(lambda: "u" in handles and f"u{joint + 1}" in handles["u"].title, 30.0, f"joint {joint + 1}'s charts")


def _cell(table: list[list[str]], label: str, joint: int, key: str, arm: bool) -> str | None:
    head = table[0]
    col = next(i for i, h in enumerate(head) if HEADERS[key] in h)
    for row in table[1:]:
        if row[0].lstrip("■ ").strip() == label and (not arm or row[1] == str(joint + 1)):
            return row[col]
    return None


def _settled_on(app, sc) -> None:
    wait_until(lambda: app.last is not None and app.last.scenario == sc and app.worker.idle(), 60.0,
               f"the tab shows {sc.name}")


def test_each_step_names_what_the_screen_shows(page) -> None:
    pg, app = page
    pg.get_by_role("tab", name="Tour").first.click(timeout=UI_WAIT, no_wait_after=True)
    for i, step in enumerate(STEPS):
        try:
            _check_step(pg, app, i, step)
        except Exception:
            shot(pg, f"tour-step-{i + 1}-failed")
            raise
        size = pg.viewport_size
        pg.set_viewport_size(SHOT_SIZE)
        pg.wait_for_timeout(800)  # the panels lay out again
        shot(pg, f"tour-step-{i + 1}")
        pg.set_viewport_size(size)
    # Back, from the keyboard: the step before the last, loaded again.
    pg.get_by_role("button", name="Reveal the answer").or_(pg.get_by_role("button", name="Back")).first.wait_for(
        timeout=UI_WAIT)
    pg.get_by_role("button", name="Back").focus()
    pg.keyboard.press("Shift+Tab")
    _press_from_keyboard(pg, "Back")
    pg.get_by_text(f"step {len(STEPS) - 1} of {len(STEPS)}").wait_for(timeout=UI_WAIT)


def _check_step(pg, app, i: int, step) -> None:
    tour = app.tour
    if True:
        button = "Start the tour" if i == 0 else "Next"
        if i < 2:  # the first two from the keyboard: Tab from the Tour tab (then from Reveal's place), Enter
            _press_from_keyboard(pg, button)
        else:
            pg.get_by_role("button", name=button).click(timeout=UI_WAIT, no_wait_after=True)
        pg.get_by_text(f"step {i + 1} of {len(STEPS)}").wait_for(timeout=UI_WAIT)
        text, _ = step.render()
        wait_until(lambda: tour.text.content == text, 60.0, f"step {i + 1} text")
        _settled_on(app, as_shown(step.scenario(0)))
        # Formulas are MathML in the left panel, next to the plots.
        if "$" in step.text:
            pg.wait_for_function("() => document.querySelectorAll('math').length > 0", timeout=UI_WAIT)
        # Predict first: the question is there, the explanation (whose numbers answer it) is not.
        witness = _snippet(step)
        reveal = pg.get_by_role("button", name="Reveal the answer")
        reveal.wait_for(timeout=UI_WAIT)
        assert not pg.evaluate(SHOWS_JS, witness), (step.key, "explanation shown before Reveal", witness)
        assert not pg.get_by_text("Answer:", exact=False).first.is_visible(), step.key
        assert not pg.get_by_text(TABLES, exact=True).first.is_visible(), step.key
        _press_from_keyboard(pg, "Reveal the answer")  # from Next, a few Tabs on
        pg.get_by_text("Answer:", exact=False).first.wait_for(timeout=UI_WAIT)
        pg.wait_for_function(SHOWS_JS, arg=witness, timeout=UI_WAIT)
        if tour.tables.content:  # each chart the step names has its text alternative, now
            pg.get_by_text(TABLES, exact=True).first.wait_for(timeout=UI_WAIT)
        for tab in step.tabs:
            assert pg.get_by_role("tab", name=tab, exact=True).first.is_visible(), (step.key, tab)
        if step.colours:
            pg.get_by_role("tab", name="Phase plane", exact=True).click(timeout=UI_WAIT, no_wait_after=True)
            for word in step.colours:
                rgbs = ["rgb({}, {}, {})".format(*hex_to_rgb(c)) for c in COLOUR_NAMES[word]]
                pg.wait_for_function("(rgbs) => rgbs.some((c) => document.body.innerHTML.includes(c))", arg=rgbs,
                                     timeout=UI_WAIT)
        if step.charts or step.menus:
            pg.get_by_role("tab", name="Time series", exact=True).click(timeout=UI_WAIT, no_wait_after=True)
            if step.joint:  # the text names another joint's charts: choose it as the text says
                _choose_joint(pg, app, step.joint)
            tops = []
            for key in step.charts:
                title = app.results.series.handles[key].title
                assert f"“{title.split(' (')[0]}”" in tour.look.content + tour.text.content, (step.key, key)
                pg.wait_for_function(VISIBLE_TEXT_JS, arg=title, timeout=UI_WAIT)
                tops.append(pg.evaluate(TOP_JS, title))
            lc = step.scenario(0).plant.load_change
            if lc is not None:  # the text points to the load change: the charts mark it
                pg.wait_for_function(VISIBLE_TEXT_JS, arg=f"load change (t = {lc.t:g} s)", timeout=UI_WAIT)
            for menu in step.menus:
                # The menu's own label (the step's text names it in bold too).
                label = pg.locator("label").filter(has_text=re.compile(f"^{re.escape(menu)}$")).locator(
                    "visible=true").first
                label.wait_for(timeout=UI_WAIT)
                # The menu sits above the charts it switches (not at the bottom of the tab).
                assert label.bounding_box()["y"] < min(tops), (step.key, menu)
            if step.joint:
                _choose_joint(pg, app, 0)
        facts = step.numbers()
        versions = sorted({v for v, *_ in facts.cells.values()})
        for version in versions:
            if version:
                pg.get_by_role("tab", name="Tour").first.click(timeout=UI_WAIT, no_wait_after=True)
                pg.get_by_label("Version").first.click(timeout=UI_WAIT, no_wait_after=True)
                option = pg.get_by_role("option", name=step.versions[version - 1].label, exact=True)
                option.click(timeout=UI_WAIT, no_wait_after=True)
                wait_until(lambda: tour.version == version, 20.0, f"{step.key} version {version}")
            sc = as_shown(step.scenario(version))
            _settled_on(app, sc)
            pg.get_by_role("tab", name="Metrics", exact=True).click(timeout=UI_WAIT, no_wait_after=True)
            for name, (v, label, key, joint, unit) in facts.cells.items():
                if v != version:
                    continue
                want = facts[name] if unit else None
                end = time.monotonic() + UI_WAIT / 1000
                while True:
                    table = pg.evaluate(TABLE_JS)
                    got = _cell(table, label, joint, key, sc.channels > 1) if table else None
                    shown = got if unit or got is None else got.removesuffix(" s")
                    if shown == (want or facts[name]):
                        break
                    assert time.monotonic() < end, (step.key, name, label, key, got, facts[name])
                    time.sleep(0.2)
        pg.get_by_role("tab", name="Tour").first.click(timeout=UI_WAIT, no_wait_after=True)
        if step.challenge is not None:
            # The challenge, checked by the app on what the tab shows (the last version chosen): the
            # verdict on screen is the one the criteria give for that result.
            ok, lines = step.challenge.check(app.last.scenario, list(app.last.traces))
            pg.get_by_role("button", name="Check", exact=True).click(timeout=UI_WAIT, no_wait_after=True)
            pg.get_by_text("Passed." if ok else "Not yet.", exact=True).first.wait_for(timeout=UI_WAIT)
            for line in lines:
                pg.wait_for_function(SHOWS_JS, arg=line, timeout=UI_WAIT)
