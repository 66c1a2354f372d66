"""The guided tour in the Learn tab: step k of n, Back / Next, the step's text, an optional toggle.

Each step (:mod:`ftsmc.app.dashboard.tour.steps`) loads its scenario into the tab through the host's
``show_scenario`` (the same path a preset takes), then its numbers are computed on a background
thread (cached per process: simulations and a small sweep) and filled into the text. The step opens
with its question and where to look; the answer and the explanation (whose numbers would give the
answer away) appear together on "Reveal the answer". The Version menu
of a step with alternatives loads another version; a challenge is checked on the tab's current
result; the worksheet downloads as HTML or PDF (printed by Chromium), its answer key apart.
"""

from __future__ import annotations

import threading
import traceback
from typing import Protocol

import plotly.graph_objects as go
import viser

from ftsmc.app.dashboard.tour.charts import figure_table, step_figures, sweep_figure
from ftsmc.app.dashboard.tour.model import TourStep, fill
from ftsmc.app.dashboard.tour.notes import sections
from ftsmc.app.dashboard.tour.steps import STEPS
from ftsmc.app.dashboard.tour.worksheet import answer_key_html, worksheet_html, worksheet_name, worksheet_pdf
from ftsmc.app.figures import chromium_path, no_pdf_renderer_message
from ftsmc.app.text import escape_text
from ftsmc.app.views.mathml import NOTATION, tex
from ftsmc.core.model import Scenario
from ftsmc.core.trace import Trace

_PLOTLY_CONFIG = {"displaylogo": False, "modeBarButtonsToRemove": ["select2d", "lasso2d"]}


class Host(Protocol):
    def show_scenario(self, sc: Scenario, label: str) -> None: ...

    def notify(self, title: str, body: str, error: bool = False) -> None: ...

    def current_traces(self) -> tuple[Scenario, list[Trace]] | None: ...

    def download(self, name: str, data: bytes) -> None: ...

    def point_at(self, charts: tuple[str, ...]) -> None: ...


DEFAULT_VERSION = "as in the step"


class TourPanel:
    """The tour widgets, built into the current GUI container (the left panel's Tour tab, so the
    step's text sits beside the plots it names)."""

    def __init__(self, gui: viser.GuiApi, host: Host) -> None:
        self._gui = gui
        self._host = host
        self._lock = threading.Lock()
        self.index = -1  # -1: not started
        self.revealed = False  # the current step's answer (and explanation) shown
        self._has_figure = self._has_notes = self._has_tables = False
        self.shown = 0  # steps applied so far (tests)
        self.version = 0  # the step's version shown (0: the default)
        self._generation = 0
        self.header = gui.add_markdown(
            f"### Guided tour\nA path through the paper in {len(STEPS)} steps: each loads a scenario, asks "
            "you to predict, says where to look in the plots on the right and explains it with numbers "
            "computed here. Your current settings are replaced.")
        self.back = gui.add_button("Back", icon=viser.Icon.ARROW_LEFT, disabled=True, hint="The previous step.")
        self.next = gui.add_button("Start the tour", icon=viser.Icon.ARROW_RIGHT, hint="Load the next step.")
        self.versions = gui.add_dropdown("Version", (DEFAULT_VERSION,), visible=False,
                                         hint="Load another version of this step (a formula as printed, other gains).")
        self.predict = gui.add_markdown("")
        self.reveal = gui.add_button("Reveal the answer", icon=viser.Icon.EYE, visible=False,
                                     hint="Make your prediction first: this shows the answer and the explanation.")
        self.answer = gui.add_markdown("", visible=False)
        self.look = gui.add_markdown("")
        self.text = gui.add_markdown("", visible=False)
        self.figure = gui.add_plotly(go.Figure(), aspect=0.75, config=_PLOTLY_CONFIG, visible=False)
        # A text alternative of every chart the step names (item 17 of issue 23): the curves' numbers,
        # so it waits for Reveal like the explanation.
        self.tables_folder = gui.add_folder("The step's charts as tables (text)", expand_by_default=False, visible=False)
        with self.tables_folder:
            self.tables = gui.add_markdown("")
        self.challenge = gui.add_markdown("", visible=False)
        self.check = gui.add_button("Check", icon=viser.Icon.CHECK, visible=False,
                                    hint="Check the challenge on the current result (the Metrics tab's numbers).")
        self.verdict = gui.add_markdown("", visible=False)
        self.notes_folder = gui.add_folder("Paper notes for this step", expand_by_default=False, visible=False)
        with self.notes_folder:
            self.notes = gui.add_markdown("")
        self.worksheet = gui.add_button("Worksheet (HTML, printable)", icon=viser.Icon.PRINTER, visible=False,
                                        hint="Download this step as a printable page: question, charts, task, "
                                             "criteria (the answers are in the answer key).")
        self.worksheet_pdf = gui.add_button("Worksheet (PDF)", icon=viser.Icon.FILE_DOWNLOAD, visible=False,
                                            hint="The worksheet printed to PDF by a headless Chromium.")
        self.answer_key = gui.add_button("Answer key (HTML)", icon=viser.Icon.KEY, visible=False,
                                         hint="Download the answer, the explanation and the paper notes of this step.")
        self.notation = gui.add_markdown(tex(NOTATION))
        gui.add_divider()
        self.back.on_click(lambda _: self.go(self.index - 1))
        self.next.on_click(lambda _: self.go(self.index + 1))
        self.versions.on_update(lambda _: self._version_chosen())
        self.reveal.on_click(lambda _: self._reveal())
        self.check.on_click(lambda _: self._check_clicked())
        self.worksheet.on_click(lambda _: self._worksheet("html"))
        self.worksheet_pdf.on_click(lambda _: self._worksheet("pdf"))
        self.answer_key.on_click(lambda _: self._worksheet("answers"))
        self._suppress = False

    @property
    def step(self) -> TourStep | None:
        return STEPS[self.index] if 0 <= self.index < len(STEPS) else None

    def go(self, index: int) -> None:
        """Show step ``index`` (clamped) and load its scenario."""
        index = max(0, min(index, len(STEPS) - 1))
        with self._lock:
            self.index = index
            self._generation += 1
            gen = self._generation
        step = STEPS[index]
        n = len(STEPS)
        self.header.content = f"### Guided tour · step {index + 1} of {n}\n**{step.title}**"
        self.back.disabled = index == 0
        self.next.disabled = index == n - 1
        self.next.label = "Next"
        self._suppress = True
        try:
            self.versions.options = (DEFAULT_VERSION, *(v.label for v in step.versions))
            self.versions.value = DEFAULT_VERSION  # type: ignore[misc]  # viser's value setter, which mypy misses
        finally:
            self._suppress = False
        self.versions.visible = bool(step.versions)
        self.version = 0
        self.predict.content = "*Computing this step's numbers…*"
        self.revealed = False
        self._has_figure = self._has_notes = self._has_tables = False
        for w in (self.reveal, self.answer, self.text, self.challenge, self.check, self.verdict, self.notes_folder,
                  self.tables_folder):
            w.visible = False
        self.text.content = ""
        self.look.content = ""
        self.answer.content = ""
        self.verdict.content = ""
        self.figure.visible = False
        self.worksheet.visible = self.worksheet_pdf.visible = self.answer_key.visible = True
        self._load(step, 0)
        threading.Thread(target=self._fill, args=(step, gen), name="ftsmc-tour", daemon=True).start()

    def _load(self, step: TourStep, version: int) -> None:
        try:
            sc = step.scenario(version)
        except Exception as exc:  # a broken step must not break the tab
            self._host.notify("Tour step not loaded", f"{type(exc).__name__}: {exc}", error=True)
            return
        self._host.show_scenario(sc, step.preset)
        self._host.point_at(step.charts)  # in a lecture layout: the named charts first, highlighted
        with self._lock:
            self.version = version
            self.shown += 1

    def choose_version(self, version: int) -> None:
        """Load version ``version`` of the current step (0: the default); the menu follows."""
        step = self.step
        if step is None:
            return
        labels = (DEFAULT_VERSION, *(v.label for v in step.versions))
        self._suppress = True
        try:
            self.versions.value = labels[version]  # type: ignore[misc]  # viser's value setter, which mypy misses
        finally:
            self._suppress = False
        self._load(step, version)
        self.verdict.visible = False

    def _version_chosen(self) -> None:
        step = self.step
        if self._suppress or step is None or not step.versions:
            return
        labels = [DEFAULT_VERSION, *(v.label for v in step.versions)]
        value = str(self.versions.value)
        if value in labels:
            self._load(step, labels.index(value))
            self.verdict.visible = False

    def _reveal(self) -> None:
        """Show the answer and, with it, the explanation: its numbers answer the question, so they
        stay hidden until the prediction is made (a step without a question shows them at once)."""
        with self._lock:
            self.revealed = True
        self.answer.visible = True
        self.reveal.visible = False
        self._show_explanation()

    def _show_explanation(self) -> None:
        # the text last: whoever sees it (a test, another thread) sees the figure, notes and tables too
        self.figure.visible = self._has_figure
        self.notes_folder.visible = self._has_notes
        self.tables_folder.visible = self._has_tables
        self.text.visible = True

    def _check_clicked(self) -> None:
        """The Check button (a viser callback returns nothing; the verdict is shown)."""
        self.check_challenge()

    def check_challenge(self) -> tuple[bool, list[str]] | None:
        """Check the step's challenge on the tab's current result and show the verdict."""
        step = self.step
        if step is None or step.challenge is None:
            return None
        cur = self._host.current_traces()
        if cur is None:
            self.verdict.content = "*No result yet: wait for the simulation.*"
            self.verdict.visible = True
            return None
        ok, lines = step.challenge.check(cur[0], cur[1])
        head = ("<span style='color:#1a7f37;font-weight:600'>Passed.</span>" if ok else
                "<span style='color:#cf222e;font-weight:600'>Not yet.</span>")
        self.verdict.content = head + "\n\n" + "\n".join(f"- {escape_text(x)}" for x in lines)
        self.verdict.visible = True
        return ok, lines

    def _worksheet(self, kind: str) -> None:
        """Download the step's worksheet (``"html"``, ``"pdf"``) or its answer key (``"answers"``)."""
        step = self.step
        if step is None:
            return
        if kind == "pdf" and chromium_path() is None:
            self._host.notify("No PDF", no_pdf_renderer_message() + "; the HTML worksheet prints from the browser.",
                              error=True)
            return
        if kind != "answers":  # the charts take a Chromium run each: seconds, so say it has started
            self._host.notify("Worksheet", "Rendering the step's charts; the download follows in a few seconds.")
        try:
            if kind == "answers":
                name, data = worksheet_name(step, "answers"), answer_key_html(step).encode("utf-8")
            elif kind == "pdf":
                name, data = worksheet_name(step, ext="pdf"), worksheet_pdf(step)
            else:
                name, data = worksheet_name(step), worksheet_html(step).encode("utf-8")
        except Exception as exc:
            self._host.notify("Worksheet not made", f"{type(exc).__name__}: {exc}", error=True)
            return
        self._host.download(name, data)

    def _fill(self, step: TourStep, gen: int) -> None:
        try:
            facts = step.numbers()
            text, look = step.render(facts)
            question, answer = step.render_question(facts)
            fig = sweep_figure() if step.figure == "sweep" else None
            task = fill(step.challenge.task, facts) if step.challenge is not None else ""
            notes = sections(step.notes) if step.notes else ""
            tables = "\n\n".join(figure_table(cap, f) for cap, f in step_figures(step))
        except Exception as exc:
            traceback.print_exc()
            text = f"*The numbers of this step could not be computed: {type(exc).__name__}: {escape_text(exc)}*"
            look, question, answer, fig, task, notes, tables = "", "", "", None, "", "", ""
        with self._lock:
            if gen != self._generation:
                return  # the user moved on meanwhile
        self.predict.content = f"**Predict first:** {question}" if question else ""
        self.answer.content = f"**Answer:** {answer}" if answer else ""
        self.look.content = f"**Look at:** {look}" if look else ""
        self.text.content = text
        if fig is not None:
            self.figure.figure = fig
        self._has_figure, self._has_notes, self._has_tables = fig is not None, bool(notes), bool(tables)
        self.tables.content = tables
        if step.challenge is not None:
            crit = "\n".join(f"- {escape_text(c.text())}" for c in step.challenge.criteria)
            self.challenge.content = (f"**Challenge:** {task}\n\nPass criteria (run {escape_text(step.challenge.label)}):"
                                      f"\n{crit}")
            self.challenge.visible = self.check.visible = True
        if notes:
            self.notes.content = notes
        # The explanation answers the question: it waits for Reveal (shown now if there is none).
        if answer and not self.revealed:
            self.reveal.visible = True
        else:
            self._show_explanation()
