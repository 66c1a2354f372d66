"""The guided tour in the Learn tab: step k of n, Back / Next, the step's text, an optional toggle.

Each step (:mod:`ftsmc.app.dashboard.tour.steps`) loads its scenario into the tab through the host's
``show_scenario`` (the same path a preset takes), then its numbers are computed on a background
thread (cached per process: simulations and a small sweep) and filled into the text. The toggle
of a step with an alternative loads that version instead.
"""

from __future__ import annotations

import threading
import traceback
from typing import Protocol

import numpy as np
import plotly.graph_objects as go
import viser

from ftsmc.core.scenario import Scenario

from ftsmc.app.dashboard.tour import steps as tour_steps
from ftsmc.app.dashboard.views.phase import _axis, _layout, _line
from ftsmc.app.dashboard.views.style import BOUND_COLOUR, run_colour
from ftsmc.app.text import escape_text
from ftsmc.app.dashboard.tour.steps import NEAR_LINEAR, PSI_LIN, STEPS, TourStep

_PLOTLY_CONFIG = {"displaylogo": False, "modeBarButtonsToRemove": ["select2d", "lasso2d"]}


class Host(Protocol):
    def show_scenario(self, sc: Scenario, label: str) -> None: ...

    def notify(self, title: str, body: str, error: bool = False) -> None: ...


def sweep_figure() -> go.Figure:
    """Reaching time against |x(0)| for the paper's gains and for the almost linear far field."""
    fixed, linear = tour_steps.sweep(), tour_steps.sweep(NEAR_LINEAR)
    data = []
    for i, (res, name) in enumerate(((fixed, "paper's gains (fixed time)"),
                                     (linear, f"ψ1 = ψ2 = {PSI_LIN:g} (almost linear far field)"))):
        order = np.argsort(res.norm)
        ok = np.isfinite(res.reaching[order])
        data.append(_line(res.norm[order][ok], res.reaching[order][ok], name, run_colour(i), 1.0,
                          mode="markers+lines", marker={"size": 6}))
        data.append(_line(res.norm[order][[0, -1]], [res.bound_reaching] * 2, f"T_r (42) = {res.bound_reaching:.3f} s",
                          run_colour(i), 1.2, line={"dash": "dash"}))
    layout = _layout("Reaching time against the distance of the initial state",
                     xaxis=_axis("|x(0)|", type="log"), yaxis=_axis("reaching time (s)", rangemode="tozero"),
                     shapes=[], annotations=[])
    layout["yaxis"]["range"] = [0.0, 1.15 * max(linear.bound_reaching, float(np.nanmax(linear.reaching)))]
    layout["legend"]["y"] = -0.22
    fig = go.Figure({"data": data, "layout": layout})
    fig.update_layout(font={"color": "#222"}, colorway=[BOUND_COLOUR])
    return fig


class TourPanel:
    """The tour widgets, built into the current GUI container."""

    def __init__(self, gui: viser.GuiApi, host: Host) -> None:
        self._gui = gui
        self._host = host
        self._lock = threading.Lock()
        self.index = -1  # -1: not started
        self.shown = 0  # steps applied so far (tests)
        self._generation = 0
        self.header = gui.add_markdown(
            f"### Guided tour\nA path through the paper in {len(STEPS)} steps: each loads a scenario, says where "
            "to look and explains it with numbers computed here. Your current settings are replaced.")
        self.back = gui.add_button("Back", icon=viser.Icon.ARROW_LEFT, disabled=True, hint="The previous step.")
        self.next = gui.add_button("Start the tour", icon=viser.Icon.ARROW_RIGHT, hint="Load the next step.")
        self.alt = gui.add_checkbox("as printed", False, visible=False)
        self.text = gui.add_markdown("")
        self.look = gui.add_markdown("")
        self.figure = gui.add_plotly(go.Figure(), aspect=0.75, config=_PLOTLY_CONFIG, visible=False)
        gui.add_divider()
        self.back.on_click(lambda _: self.go(self.index - 1))
        self.next.on_click(lambda _: self.go(self.index + 1))
        self.alt.on_update(lambda _: self._toggled())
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
            self.alt.value = False
        finally:
            self._suppress = False
        self.alt.visible = step.alt is not None
        if step.alt is not None:
            self.alt.label = step.alt[0]
            self.alt.hint = "Load this step with " + ", ".join(step.alt[1]) + "; untick for the default."
        self.text.content = "*Computing this step's numbers…*"
        self.look.content = ""
        self.figure.visible = False
        self._load(step, alt=False)
        threading.Thread(target=self._fill, args=(step, gen), name="ftsmc-tour", daemon=True).start()

    def _load(self, step: TourStep, alt: bool) -> None:
        try:
            sc = step.scenario(alt)
        except Exception as exc:  # a broken step must not break the tab
            self._host.notify("Tour step not loaded", f"{type(exc).__name__}: {exc}", error=True)
            return
        self._host.show_scenario(sc, step.preset)
        with self._lock:
            self.shown += 1

    def _toggled(self) -> None:
        step = self.step
        if self._suppress or step is None or step.alt is None:
            return
        self._load(step, bool(self.alt.value))

    def _fill(self, step: TourStep, gen: int) -> None:
        try:
            text, look = step.render()
            fig = sweep_figure() if step.figure == "sweep" else None
        except Exception as exc:
            traceback.print_exc()
            text, look, fig = f"*The numbers of this step could not be computed: {type(exc).__name__}: {escape_text(exc)}*", "", None
        with self._lock:
            if gen != self._generation:
                return  # the user moved on meanwhile
        self.text.content = text
        self.look.content = f"**Look at:** {look}" if look else ""
        if fig is not None:
            self.figure.figure = fig
            self.figure.visible = True
