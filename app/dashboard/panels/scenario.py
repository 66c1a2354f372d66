"""The Scenario tab: preset, runs to compare, initial states, disturbance, load change, timing, options.

Every widget edits the per-tab :class:`~ftsmc.app.dashboard.model.state.EditableScenario` through
``Editor.edit``, which validates the result and, if it is out of range, undoes the change in the
model and shows why under the preset. Text and number boxes are not reset (they send every
keystroke, and a half-typed number must not be fought); ticks and choices are. Widgets that
depend on the plant are rebuilt when the plant changes.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, Protocol

import plotly.graph_objects as go
import viser

from ftsmc.app.dashboard.model.state import (
    AS_PRINTED_FLAGS,
    MAX_TERMS,
    EditableScenario,
    check_request,
    format_x0,
    parse_x0_list,
    variants,
)
from ftsmc.app.dashboard.runtime.kernel_gate import KERNEL
from ftsmc.app.dashboard.runtime.latest import LatestWins
from ftsmc.app.text import escape_text
from ftsmc.core.model import DISTURBANCE_INPUTS, LAMBDA_FORMS, MAX_STEPS, TERM_KINDS
from ftsmc.core.plant_types import plant_type
from ftsmc.core.scenario import ScenarioError

#: Hover text of each "as printed" switch (what the paper prints against the corrected default).
PRINTED_HINTS: dict[str, str] = {
    "reaching_as_printed": "(53)/(55): reaching term beta2 sig(s)^phi2 instead of sig(s)^gamma2 of (37).",
    "omega_dot_as_printed": "(35)/(36): omega_dot already holds x2 and is multiplied by x2 again.",
    "feedforward_as_printed": "(63): F = f - dq_d as printed instead of f - ddq_d (arm).",
    "coriolis_as_printed": "(60): the printed C(q, dq), not energy-consistent with M (arm).",
    "gravity_as_printed": "(60): G1 with cos(q2) as printed instead of cos(q1) (arm).",
    "bounds_as_printed": "(6), (8), (42), (45), (47): the printed log term ln(1+a/b)/(b(1-phi)).",
}
_PRINTED_LABEL = {
    "reaching_as_printed": "reaching (53)", "omega_dot_as_printed": "ω̇ (36)", "feedforward_as_printed": "F (63)",
    "coriolis_as_printed": "C (60)", "gravity_as_printed": "G (60)", "bounds_as_printed": "bounds log",
}


def _step_of(x: float) -> float:
    """A number box's step: about a hundredth of the value, rounded to a power of ten."""
    return 10.0 ** math.floor(math.log10(abs(x) / 100.0)) if x else 0.01


class Editor(Protocol):
    model: EditableScenario

    def edit(self, mutate: Callable[[], None], undo: Callable[[], None],
             revert: Callable[[], None] | None = None) -> bool: ...

    def select_preset(self, name: str) -> None: ...

    def warn(self, message: str) -> None: ...


class ScenarioPanel:
    def __init__(self, gui: viser.GuiApi, editor: Editor, preset_options: list[str], initial: str) -> None:
        self._gui = gui
        self._ed = editor
        self.preset = gui.add_dropdown("Preset", preset_options, initial_value=initial,
                                       hint="The paper's scenarios; picking one replaces every value below.")
        # The last pick wins: a coroutine holds its own message's value (runtime/latest.py).
        self._picks: LatestWins[str] = LatestWins(editor.select_preset, "ftsmc-preset-pick")

        @self.preset.on_update
        async def _(event: viser.GuiEvent) -> None:
            if event.client is None:
                return  # the tab showing a preset writes the dropdown: not a pick
            self._picks.post(self.preset.value)

        self.about = gui.add_markdown("")
        self.warning = gui.add_markdown("", visible=False)
        with gui.add_folder("Runs to compare"):
            self.variants: dict[str, viser.GuiCheckboxHandle] = {}
            for v in variants():
                self.variants[v.label] = self._variant_box(v.label, v.equation)
        self._plant_root: viser.GuiFolderHandle | None = None
        self._plant_kind: tuple | None = None
        self.widgets: dict[str, Any] = {}

    # -- building ---------------------------------------------------------------------------

    def _variant_box(self, label: str, equation: str) -> viser.GuiCheckboxHandle:
        box = self._gui.add_checkbox(label, False, hint=f"{label}: {equation}. Unticked runs are not simulated.")

        @box.on_update
        def _(_: viser.GuiEvent) -> None:
            on = box.value
            self._ed.edit(lambda: self._ed.model.set_variant(label, on),
                          lambda: self._ed.model.set_variant(label, not on),
                          lambda: self._set(box, not on))

        return box

    def build(self, m: EditableScenario) -> None:
        """Rebuild the plant-dependent widgets when the plant or the number of terms changed."""
        shape = (m.plant, m.channels, tuple(len(ch) for ch in m.disturbance))
        if shape == self._plant_kind:
            return
        if self._plant_root is not None:
            self._plant_root.remove()
        self.widgets = {}
        self._plant_kind = shape
        t = plant_type(m.plant)
        with self._gui.add_folder(None) as root:
            self._plant_root = root
            self._plant(m)
            self._initial_state(m)
            self._disturbance(m)
            if t.load_param is not None:
                self._load_change(m)
            self._timing(m)
            self._real_loop(m)
            self._printed(m)

    def _plant(self, m: EditableScenario) -> None:
        """The plant's parameters from its declaration (core/plant_types.py): the simulated plant's,
        and the controller's model of it (the nominal values the control law and observer use)."""
        t = plant_type(m.plant)
        with self._gui.add_folder(f"Plant: {t.label}", expand_by_default=False):
            src = "" if t.builtin else f" · plug-in {escape_text(Path(t.source).name)}"
            self._gui.add_markdown(f"<small>{escape_text(t.equation)}{src}</small>")
            for nominal in (False, True):
                folder = self._gui.add_folder("Controller's model" if nominal else "True plant",
                                              expand_by_default=not nominal)
                with folder:
                    for p in t.params:
                        unit = f" ({p.unit})" if p.unit else ""
                        what = "the controller's and observer's value" if nominal else "the simulated plant's value"
                        w = self._gui.add_number(
                            f"{p.name}{unit}", float(p.default), min=p.lo if p.lo > 0 else None,
                            max=None if math.isinf(p.hi) else p.hi, step=_step_of(p.default),
                            hint=f"{p.meaning}: {what}; {p.allowed()}." if p.meaning else f"{what}; {p.allowed()}.")
                        self.widgets[f"plant.{'nominal' if nominal else 'params'}.{p.name}"] = w
                        self._param_widget(w, p.name, nominal)

    def _param_widget(self, handle: Any, name: str, nominal: bool) -> None:
        def changed(_: viser.GuiEvent) -> None:
            m = self._ed.model
            old = m.plant_param(name, nominal)
            new = float(handle.value)
            self._ed.edit(lambda: m.set_plant_param(name, new, nominal), lambda: m.set_plant_param(name, old, nominal))

        handle.on_update(changed)

    def _initial_state(self, m: EditableScenario) -> None:
        t = plant_type(m.plant)
        with self._gui.add_folder("Initial state"):
            if t.kind == "vdp":
                w = self._gui.add_vector2("x(0)", (0.0, 0.0), step=0.01, hint="(x1(0), x2(0)) of the first run.")
                self.widgets["x0"] = w
                w.on_update(lambda _: self._primary_x0())
            elif t.channels == 1:
                c = t.coordinates[0]
                units = ", ".join(u for u in (t.position_unit, t.velocity_unit) if u)
                w = self._gui.add_vector2(f"({c}, {c}̇)(0)" + (f" {units}" if units else ""), (0.0, 0.0), step=0.01,
                                          hint=f"({c}(0), {c}̇(0)) of the first run.")
                self.widgets["x0"] = w
                w.on_update(lambda _: self._primary_x0())
            else:
                pu = f" {t.position_unit}" if t.position_unit else ""
                vu = f" {t.velocity_unit}" if t.velocity_unit else ""
                hint = "Joint angles from the horizontal." if t.kind == "arm" else "Positions at t = 0."
                q = self._gui.add_vector2(f"q(0){pu}", (0.0, 0.0), step=0.01, hint=hint)
                dq = self._gui.add_vector2(f"q̇(0){vu}", (0.0, 0.0), step=0.01, hint="Velocities at t = 0.")
                self.widgets["q0"], self.widgets["dq0"] = q, dq
                q.on_update(lambda _: self._primary_x0())
                dq.on_update(lambda _: self._primary_x0())
            example = "5, 0.5; 10, 0" if t.channels == 2 else "5, -2; 8, -1"
            more = self._gui.add_text("more x(0)", "", hint=(
                f"Further initial states, ';' between them, e.g. '{example}'. Every ticked controller runs "
                "from each; far states show the fixed-time property."))
            self.widgets["more"] = more
            more.on_update(lambda _: self._extra_x0())

    def _disturbance(self, m: EditableScenario) -> None:
        t = plant_type(m.plant)
        unit = t.input_unit
        with self._gui.add_folder("Disturbance d(t)", expand_by_default=False):
            for c, terms in enumerate(m.disturbance):
                if t.channels > 1:
                    title = f"d{c + 1} ({t.joint_word()} {c + 1}" + (f", {unit})" if unit else ")")
                else:
                    title = f"d ({unit})" if unit and not t.builtin else "d"
                with self._gui.add_folder(title):
                    for k in range(min(len(terms), MAX_TERMS)):
                        self._term(c, k)

    def _term(self, c: int, k: int) -> None:
        kind = self._gui.add_dropdown(f"term {k + 1}", list(TERM_KINDS), initial_value="sin",
                                      hint="sin / cos (amp, f in Hz), exp (amp e^(-rate t)) or const.")
        amp = self._gui.add_number("amplitude", 0.0, step=0.1, hint="0 switches the term off.")
        freq = self._gui.add_number("f (Hz) / rate", 0.0, min=0.0, step=0.05,
                                    hint="Frequency in Hz for sin/cos (the paper's 0.5π rad/s is 0.25 Hz); decay rate for exp.")
        self.widgets[f"term{c}.{k}"] = (kind, amp, freq)

        def changed(field: str) -> None:
            old = self._ed.model.disturbance[c][k]
            new: dict[str, Any]
            if field == "kind":
                new = {"kind": kind.value}
            elif field == "amp":
                new = {"amp": float(amp.value)}
            elif old.kind == "exp":
                new = {"rate": float(freq.value)}
            else:
                new = {"freq_hz": float(freq.value)}
            undo = {f: getattr(old, f) for f in new}
            self._ed.edit(lambda: self._ed.model.set_term(c, k, **new), lambda: self._ed.model.set_term(c, k, **undo))

        kind.on_update(lambda _: changed("kind"))
        amp.on_update(lambda _: changed("amp"))
        freq.on_update(lambda _: changed("freq"))

    def _load_change(self, m: EditableScenario) -> None:
        with self._gui.add_folder("Load change", expand_by_default=False):
            on = self._gui.add_checkbox("m2 jumps", False, hint="The true m2 changes at t; the controller keeps the nominal m2.")
            t = self._gui.add_number("at t (s)", 2.0, min=0.0, step=0.1)
            m2 = self._gui.add_number("new m2 (kg)", 2.5, min=0.01, step=0.1)
            self.widgets["load"] = (on, t, m2)
            on.on_update(lambda _: self._number_edit(on, lambda v: self._ed.model.set_load(on=bool(v)),
                                                     self._ed.model.load_on))
            t.on_update(lambda _: self._number_edit(t, lambda v: self._ed.model.set_load(t=float(v)),
                                                    self._ed.model.load.t))
            m2.on_update(lambda _: self._number_edit(m2, lambda v: self._ed.model.set_load(m2=float(v)),
                                                     self._ed.model.load.m2))

    def _timing(self, m: EditableScenario) -> None:
        with self._gui.add_folder("Simulation", expand_by_default=False):
            dt = self._gui.add_number("dt (s)", 1e-4, min=1e-6, max=0.01, step=1e-5,
                                      hint=f"Control period and integration step; at most {MAX_STEPS:,} steps per run.")
            tf = self._gui.add_number("duration (s)", 5.0, min=0.1, max=120.0, step=0.5)
            lam = self._gui.add_dropdown("Λ form (18)", list(LAMBDA_FORMS), initial_value="ideal",
                                         hint="ideal: exact e_dot; difference: backward difference of the measured e.")
            noise = self._gui.add_number("noise std", 0.0, min=0.0, step=0.001,
                                         hint="White noise on the measured velocity x2 (std, per step).")
            seed = self._gui.add_number("noise seed", 0, min=0, max=2**31 - 1, step=1)
            self.widgets.update(dt=dt, tf=tf, lam=lam, noise=noise, seed=seed)
            dt.on_update(lambda _: self._number_edit(dt, lambda v: self._ed.model.set_timing(dt=v), self._ed.model.dt))
            tf.on_update(lambda _: self._number_edit(tf, lambda v: self._ed.model.set_timing(t_final=v),
                                                     self._ed.model.t_final))
            for name, key, cast in (("lambda_form", "lam", str), ("noise_std", "noise", float), ("seed", "seed", int)):
                self._option_widget(self.widgets[key], name, cast)
            if plant_type(m.plant).kind != "vdp":  # the circuit's B = 1: a torque is an acceleration
                din = self._gui.add_dropdown("d enters as", list(DISTURBANCE_INPUTS), initial_value="torque",
                                             hint="torque: M q'' = u + d - h (60); acceleration: d added to q''.")
                self.widgets["din"] = din
                self._option_widget(din, "disturbance_input", str)

    def _real_loop(self, m: EditableScenario) -> None:
        """The Real loop folder: actuator limits, the controller's sample time, sensors (all off: the paper)."""
        t = plant_type(m.plant)
        unit = t.input_unit
        per = f"one number, or one per {t.joint_word()} ('40, 15')" if t.channels > 1 else "a number"
        with self._gui.add_folder("Real loop", expand_by_default=False):
            self._gui.add_markdown("<small>What hardware adds; empty or 0 is the paper's ideal loop. "
                                   "The Metrics tab says which of Theorem 2's assumptions then fail.</small>")
            w: dict[str, viser.GuiInputHandle[Any]] = {
                "u_max": self._gui.add_text(f"|u| limit {unit}".rstrip(), "",
                                            hint=f"Actuator saturation |u_i| <= u_max_i: {per}; empty: none."),
                "rate_max": self._gui.add_text("|du/dt| limit", "", hint=f"Rate limit per second: {per}; empty: none."),
                "tau_a": self._gui.add_number("lag τa (s)", 0.0, min=0.0, step=0.001,
                                              hint="First-order actuator lag; 0: u acts at once."),
                "delay": self._gui.add_number("delay (samples)", 0, min=0, step=1,
                                              hint="Input delay in controller samples Ts."),
                "ts": self._gui.add_number("Ts (s)", 0.0, min=0.0, step=1e-4,
                                           hint="Controller sample time, a multiple of dt; control, observer and "
                                                "adaptive law are held between samples. 0: every plant step."),
                "pos_noise_std": self._gui.add_number("position noise std", 0.0, min=0.0, step=1e-4,
                                                      hint="White noise on the measured positions."),
                "quantum": self._gui.add_number("encoder step", 0.0, min=0.0, step=1e-4,
                                                hint="Quantization of the measured positions (rad for the arm); 0: none."),
                "vel_from_diff": self._gui.add_checkbox("velocity from differences", False,
                                                        hint="Velocities from finite differences of the measured positions."),
                "observer_input": self._gui.add_dropdown("observer sees", ["applied", "commanded"], initial_value="applied",
                                                         hint="applied: the limited u (the remedy); commanded: the "
                                                              "controller's u, so D_hat winds up under saturation."),
            }
            self.widgets.update({f"loop.{k}": h for k, h in w.items()})
            study = self._gui.add_button("Ts study", icon=viser.Icon.CHART_LINE,
                                         hint="The first run once per Ts from dt to 100 dt (8 values, log-spaced): "
                                              "steady-state |s|, |e1| and chattering on log-log axes, the same view "
                                              "as ftsmc dt-study.")
            self.study_text = self._gui.add_markdown("")
            self.study_plot = self._gui.add_plotly(go.Figure(), aspect=1.4, visible=False)
            self.study_button = study
            study.on_click(lambda _: self._ts_study(study))

            def limit(name: str) -> None:
                text = w[name].value.strip()
                try:
                    parts = [float(x) for x in text.replace(";", ",").split(",")] if text else []
                except ValueError:
                    self._ed.warn(f"loop.{name}: {text[:40]!r} is not a number or a comma list")  # half typed, perhaps
                    return
                new = None if not parts else tuple(parts) if len(parts) == m.channels else (parts[0],) * m.channels
                if len(parts) not in (0, 1, m.channels):
                    self._ed.warn(f"loop.{name}: {len(parts)} numbers; expected one or {m.channels}")
                    return
                self._loop_edit(name, new)

            w["u_max"].on_update(lambda _: limit("u_max"))
            w["rate_max"].on_update(lambda _: limit("rate_max"))
            w["tau_a"].on_update(lambda _: self._loop_edit("tau_a", float(w["tau_a"].value)))
            w["delay"].on_update(lambda _: self._loop_edit("delay", int(round(w["delay"].value))))
            w["ts"].on_update(lambda _: self._loop_edit("ts", float(w["ts"].value) or None))
            w["pos_noise_std"].on_update(lambda _: self._loop_edit("pos_noise_std", float(w["pos_noise_std"].value)))
            w["quantum"].on_update(lambda _: self._loop_edit("quantum", float(w["quantum"].value)))
            w["vel_from_diff"].on_update(lambda _: self._loop_edit("vel_from_diff", bool(w["vel_from_diff"].value),
                                                                   w["vel_from_diff"]))
            w["observer_input"].on_update(lambda _: self._loop_edit("observer_input", w["observer_input"].value,
                                                                    w["observer_input"]))

    def _ts_study(self, button: Any) -> None:
        """Run the Ts study on the current scenario in a thread; show its figure in the folder."""
        from ftsmc.app.tsstudy import study_figure, summary_lines
        from ftsmc.core.tsstudy import ts_grid, ts_study

        try:
            sc = self._ed.model.to_scenario()
            grid = ts_grid(sc, sc.dt, min(100 * sc.dt, sc.t_final), 8)
            check_request(replace(sc, runs=sc.runs[:1] * grid.size))
        except ScenarioError as exc:
            self._ed.warn(f"Ts study: {exc}")
            return
        button.disabled = True
        self.study_text.content = f"<small>running {grid.size} runs ...</small>"

        def work() -> None:
            try:
                KERNEL.wait()  # asked while ``ftsmc serve`` still prepares the kernel (it always opens)
                st = ts_study(sc, grid, workers=1)
                fig = study_figure(st)
                fig.update_layout(height=360, title=None, legend=dict(orientation="h", font=dict(size=9)))
                self.study_plot.figure = fig
                self.study_text.content = "<small>" + escape_text(" ".join(summary_lines(st)[1:])) + "</small>"
                self.study_plot.visible = True  # last: what shows is complete
            except Exception as exc:  # shown, never lost in a thread
                self.study_text.content = f"<small style='color:#cf222e'>Ts study failed: {escape_text(exc)}</small>"
            finally:
                button.disabled = False

        threading.Thread(target=work, name="ftsmc-ts-study", daemon=True).start()

    def _loop_edit(self, name: str, new: Any, handle: Any = None) -> None:
        old = getattr(self._ed.model.loop, name)
        if new == old:
            return
        self._ed.edit(lambda: self._ed.model.set_loop(**{name: new}), lambda: self._ed.model.set_loop(**{name: old}),
                      None if handle is None else (lambda: self._set(handle, old)))

    def show_loop(self, m: EditableScenario) -> None:
        lp, w = m.loop, self.widgets
        if "loop.u_max" not in w:
            return
        for name in ("u_max", "rate_max"):
            values = getattr(lp, name)
            w[f"loop.{name}"].value = "" if values is None else ", ".join(
                f"{x:g}" for x in (values[:1] if len(set(values)) == 1 else values))
        w["loop.tau_a"].value = float(lp.tau_a)
        w["loop.delay"].value = int(lp.delay)
        w["loop.ts"].value = float(lp.ts or 0.0)
        w["loop.pos_noise_std"].value = float(lp.pos_noise_std)
        w["loop.quantum"].value = float(lp.quantum)
        w["loop.vel_from_diff"].value = bool(lp.vel_from_diff)
        w["loop.observer_input"].value = lp.observer_input

    def _printed(self, m: EditableScenario) -> None:
        with self._gui.add_folder("As printed", expand_by_default=False):
            self._gui.add_markdown("<small>Off: the corrected forms. On: the paper's formula as printed.</small>")
            for flag in AS_PRINTED_FLAGS:
                # Arm-only formulas stay listed for the circuit, greyed out: every switch is visible.
                arm_only = flag in ("feedforward_as_printed", "coriolis_as_printed", "gravity_as_printed")
                box = self._gui.add_checkbox(_PRINTED_LABEL.get(flag, flag), False, hint=PRINTED_HINTS.get(flag),
                                             disabled=arm_only and plant_type(m.plant).kind != "arm")
                self.widgets[flag] = box
                self._option_widget(box, flag, bool)

    # -- callbacks --------------------------------------------------------------------------

    def _set(self, handle: Any, value: Any) -> None:
        handle.value = value

    def _number_edit(self, handle: Any, setter: Callable[[Any], None], old: Any) -> None:
        new = handle.value
        revert = (lambda: self._set(handle, old)) if isinstance(handle, viser.GuiCheckboxHandle) else None
        self._ed.edit(lambda: setter(new), lambda: setter(old), revert)

    def _option_widget(self, handle: Any, name: str, cast: type) -> None:
        def changed(_: viser.GuiEvent) -> None:
            old = getattr(self._ed.model.options, name)
            new = cast(handle.value)
            typed = isinstance(handle, (viser.GuiNumberHandle, viser.GuiTextHandle))
            self._ed.edit(lambda: self._ed.model.set_option(name, new), lambda: self._ed.model.set_option(name, old),
                          None if typed else (lambda: self._set(handle, old)))

        handle.on_update(changed)

    def _primary_x0(self) -> None:
        m = self._ed.model
        if m.channels == 1:
            x0 = tuple(self.widgets["x0"].value)
        else:
            x0 = tuple(self.widgets["q0"].value) + tuple(self.widgets["dq0"].value)
        old = m.x0s[0]
        self._ed.edit(lambda: m.set_primary_x0(x0), lambda: m.set_primary_x0(old))

    def _extra_x0(self) -> None:
        m = self._ed.model
        try:
            extra = parse_x0_list(self.widgets["more"].value, m.channels)
        except ValueError as exc:
            self._ed.warn(str(exc))  # most likely half typed: say so, change nothing
            return
        old = m.x0s[1:]
        self._ed.edit(lambda: m.set_extra_x0s(extra), lambda: m.set_extra_x0s(old))

    # -- showing the model ------------------------------------------------------------------

    def show_x0(self, m: EditableScenario) -> None:
        x0 = m.x0s[0]
        if m.channels == 1:
            self.widgets["x0"].value = (x0[0], x0[1])
        else:
            self.widgets["q0"].value = (x0[0], x0[1])
            self.widgets["dq0"].value = (x0[2], x0[3])
        # An arm state at rest is shown as q only, the way the hint suggests typing it.
        shown = [x[:2] if m.channels == 2 and x[2:] == (0.0, 0.0) else x for x in m.x0s[1:]]
        self.widgets["more"].value = "; ".join(format_x0(x)[1:-1] for x in shown)

    def show_plant(self, m: EditableScenario) -> None:
        t = plant_type(m.plant)
        for nominal in (False, True):
            for p in t.params:
                w = self.widgets.get(f"plant.{'nominal' if nominal else 'params'}.{p.name}")
                if w is not None:
                    w.value = float(m.plant_param(p.name, nominal))

    def show_terms(self, m: EditableScenario) -> None:
        for c, terms in enumerate(m.disturbance):
            for k, term in enumerate(terms[:MAX_TERMS]):
                kind, amp, freq = self.widgets[f"term{c}.{k}"]
                kind.value = term.kind
                amp.value = float(term.amp)
                freq.value = float(term.rate if term.kind == "exp" else term.freq_hz)

    def show(self, m: EditableScenario, preset_label: str, *, picked: bool = False) -> None:
        """Put every value of ``m`` into the widgets (callbacks are suppressed by the caller).

        ``picked``: the user chose ``preset_label`` in the dropdown, which already says it (or a
        newer pick). Writing it back could only race a newer pick: the tab can receive the older
        label after sending the newer one, and viser sends nothing when the newer one is shown
        (the server already holds it), so the dropdown would stay on the older preset.
        """
        self.build(m)
        if not picked and self.preset.value != preset_label:
            self.preset.value = preset_label  # type: ignore[misc]  # viser's value setter, which mypy misses
        sc = m.base
        figs = ", ".join(str(f) for f in sc.figures)
        self.about.content = f"**{escape_text(sc.title or sc.name)}**" + (f"  \nPaper Fig. {figs}" if figs else "")
        for label, box in self.variants.items():
            box.value = label in m.variants  # type: ignore[misc]  # viser's value setter, which mypy misses
        self.show_x0(m)
        self.show_plant(m)
        self.show_terms(m)
        if "load" in self.widgets:
            on, t, m2 = self.widgets["load"]
            on.value, t.value, m2.value = m.load_on, float(m.load.t), float(m.load.m2)
        w = self.widgets
        w["dt"].value, w["tf"].value = float(m.dt), float(m.t_final)
        w["lam"].value, w["noise"].value, w["seed"].value = m.options.lambda_form, float(m.options.noise_std), int(m.options.seed)
        if "din" in w:
            w["din"].value = m.options.disturbance_input
        for flag in AS_PRINTED_FLAGS:
            if flag in w:
                w[flag].value = bool(getattr(m.options, flag))
        self.show_loop(m)
