"""Per-client editable scenario: what the panels change, turned back into a validated Scenario.

The dashboard edits a plain model (gains per channel, which controller variants run, the
initial states, disturbance terms, options). :meth:`EditableScenario.to_scenario` writes it into
the preset mapping of the scenario it started from and validates it with
:func:`ftsmc.core.scenario.scenario_from_dict`, so a value the panels produce is checked by the same
rules as a preset file, and whatever the panels do not edit (plant parameters, desired
trajectory, observer initial state, notes) is kept.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field, fields, replace
from typing import Any

from ftsmc.app.views.style import UI_MAX_SAMPLES
from ftsmc.core import laws
from ftsmc.core.model import (
    MAX_RUNS,
    LoadChange,
    Options,
    RealLoop,
    Run,
    Scenario,
    Term,
    derived_label,
    gain_names,
    gain_spec,
    label_is_derived,
)
from ftsmc.core.plant_types import plant_type
from ftsmc.core.scenario import ScenarioError, scenario_from_dict, scenario_to_dict


@dataclass(frozen=True)
class Variant:
    """A controller the paper compares: the proposed one with or without the observer, or a rival."""

    label: str
    controller: str
    observer: bool
    equation: str


def variants() -> tuple[Variant, ...]:
    """Every law of the registry (core/laws.py) in its order, each preceded by its observer variant
    where the paper compares one (NFNTSMC-ADO)."""
    out: list[Variant] = []
    for x in laws.all_laws():  # the plug-in laws registered now too
        if x.observer_equation:
            out.append(Variant(derived_label(x.name, True), x.name, True, x.observer_equation))
        out.append(Variant(derived_label(x.name, False), x.name, False, x.equation))
    return tuple(out)



#: The Options switches that select the printed paper over the corrected default.
AS_PRINTED_FLAGS: tuple[str, ...] = tuple(
    f.name for f in fields(Options) if f.type in ("bool", bool)
)

#: Steps one dashboard request may simulate, summed over its runs: four runs at the per-run cap
#: (ftsmc.core.model.MAX_STEPS), about 25 s of kernel time on one core. Sixteen such runs (80 s)
#: were accepted before, and however fairly the cores are shared, that is a minute of a 2-core
#: server's time for one click.
REQUEST_STEPS = 20_000_000


def check_request(sc: Scenario) -> Scenario:
    """``sc`` if the dashboard may simulate it (:data:`REQUEST_STEPS`); a one-line ScenarioError otherwise."""
    total = len(sc.runs) * sc.n_steps
    if total > REQUEST_STEPS:
        raise ScenarioError(
            f"steps: {len(sc.runs)} runs × {sc.n_steps:,} steps = {total:,} in one request; the dashboard "
            f"simulates at most {REQUEST_STEPS:,} (fewer runs or initial states, a larger dt or a shorter duration)")
    return sc


#: Most disturbance terms per channel the panel shows.
MAX_TERMS = 4
#: Disturbance terms per channel the panel always offers (empty ones are not simulated).
MIN_TERMS = 2


def _default(name: str) -> float:
    """A plug-in gain's default (every plug-in gain has one: core/plugins.py's Gain)."""
    spec = gain_spec(name)
    assert spec is not None and spec.default is not None
    return spec.default


def variant_of(run: Run) -> Variant:
    """The variant a run belongs to (an NTSMC or FNTSMC run with the observer counts as its own)."""
    v = next((v for v in variants() if (v.controller, v.observer) == (run.controller, run.observer)), None)
    if v is None:
        return Variant(derived_label(run.controller, run.observer), run.controller, run.observer, "")
    return v


def format_x0(x0: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{x:g}" for x in x0) + ")"


#: Longest "more x(0)" text parsed (16 arm states of four long numbers fit in a quarter of it):
#: a 1 MB entry took 6 - 20 s of the server's time before this cap, every tab waiting.
MAX_X0_TEXT = 4000


def _quoted(chunk: str, limit: int = 40) -> str:
    return repr(chunk if len(chunk) <= limit else chunk[:limit] + "…")


def parse_x0_list(text: str, channels: int) -> list[tuple[float, ...]]:
    """``"5, -2; 8, -1"`` -> [(5, -2), (8, -1)]; an arm state may give q only (then at rest).

    Raises ValueError with a one-line message naming the bad entry (quoted, cut to 40 characters).
    The length of the text and the number of states (:data:`ftsmc.core.model.MAX_RUNS`) are
    checked before any state is parsed.
    """
    if len(text) > MAX_X0_TEXT:
        raise ValueError(f"initial states: {len(text):,} characters; at most {MAX_X0_TEXT:,}")
    chunks = [c.strip().strip("()[]") for c in text.replace("\n", ";").split(";")]
    chunks = [c for c in chunks if c]
    if len(chunks) > MAX_RUNS:
        raise ValueError(f"initial states: {len(chunks)} given; at most {MAX_RUNS} (runs per scenario)")
    out: list[tuple[float, ...]] = []
    n_full = 2 * channels
    for k, chunk in enumerate(chunks):
        try:
            values = [float(v) for v in chunk.replace(" ", ",").split(",") if v.strip()]
        except ValueError:
            raise ValueError(f"initial state {k + 1}: {_quoted(chunk)} is not a list of numbers") from None
        if channels == 2 and len(values) == 2:
            values += [0.0, 0.0]
        if len(values) != n_full:
            want = "x1, x2" if channels == 1 else "q1, q2 or q1, q2, dq1, dq2"
            raise ValueError(f"initial state {k + 1}: {_quoted(chunk)} should be {want}")
        if not all(abs(v) < 1e6 for v in values):
            raise ValueError(f"initial state {k + 1}: {_quoted(chunk)} has a value beyond 1e6")
        out.append(tuple(values))
    return out


@dataclass
class EditableScenario:
    """The mutable model behind one browser tab's panels."""

    base: Scenario
    gains: dict[str, list[float]]
    variants: list[str]
    x0s: list[tuple[float, ...]]
    disturbance: list[list[Term]]
    load_on: bool
    load: LoadChange
    dt: float
    t_final: float
    options: Options
    loop: RealLoop
    #: The simulated plant's parameters and the controller's model of them (core/plant_types.py).
    params: Any = None
    nominal: Any = None
    lock: threading.RLock = field(default_factory=threading.RLock, repr=False, compare=False)

    @classmethod
    def from_scenario(cls, sc: Scenario) -> EditableScenario:
        variants = []
        for r in sc.runs:
            label = variant_of(r).label
            if label not in variants:
                variants.append(label)
        x0s: list[tuple[float, ...]] = []
        for r in sc.runs:
            if r.x0 not in x0s:
                x0s.append(r.x0)
        dist = [list(ch) for ch in sc.disturbance]
        for ch in dist:
            while len(ch) < MIN_TERMS:
                ch.append(Term("sin", 0.0, 0.0))
        return cls(
            base=sc,
            # a plug-in law's gains at their defaults where the scenario predates the plug-in
            gains={k: list(sc.gains[k]) if k in sc.gains else [_default(k)] * sc.channels for k in gain_names()},
            variants=variants,
            x0s=x0s,
            disturbance=dist,
            load_on=sc.plant.load_change is not None,
            load=sc.plant.load_change or LoadChange(),
            dt=sc.dt,
            t_final=sc.t_final,
            options=sc.options,
            loop=sc.loop,
            params=sc.plant.params,
            nominal=sc.plant.nominal,
        )

    @property
    def channels(self) -> int:
        return self.base.channels

    @property
    def plant(self) -> str:
        return self.base.plant.kind

    def variant_list(self) -> list[Variant]:
        """The variants to run: the paper's four and the classical two in their order, then any others."""
        known = [v for v in variants() if v.label in self.variants]
        extra = {variant_of(r).label: variant_of(r) for r in self.base.runs}
        return known + [extra[k] for k in self.variants if k in extra and k not in {v.label for v in known}]

    def runs(self) -> list[Run]:
        """Every chosen variant from every initial state; a label a person gave a run of the preset is
        kept where law and state match, a label derived from the law (``label_is_derived``) follows
        the variant, as ``--set controller=...`` relabels in the CLI.

        Raises ScenarioError before building them if there would be more than MAX_RUNS."""
        n_runs = len(self.variant_list()) * len(self.x0s)
        if n_runs > MAX_RUNS:
            raise ScenarioError(f"runs: {len(self.variant_list())} controllers × {len(self.x0s)} initial states = "
                                f"{n_runs} runs; at most {MAX_RUNS}")
        named = {(r.controller, r.observer, r.x0): r.label for r in self.base.runs if not label_is_derived(r)}
        out = []
        for v in self.variant_list():
            for x0 in self.x0s:
                label = named.get((v.controller, v.observer, x0))
                if label is None:
                    label = v.label if len(self.x0s) == 1 else f"{v.label} from {format_x0(x0)}"
                out.append(Run(label=label, controller=v.controller, observer=v.observer, x0=x0))
        return out

    def to_dict(self, *, for_ui: bool = False) -> dict[str, Any]:
        """The preset mapping of the current state; ``for_ui`` caps the samples per run."""
        with self.lock:
            plant = self.base.plant
            if plant_type(self.plant).load_param is not None:
                plant = replace(plant, load_change=self.load if self.load_on else None)
            if self.params is not None:
                plant = replace(plant, params=self.params, nominal=self.nominal)
            # Not validated here: scenario_to_dict only writes; to_scenario validates what it wrote.
            edited = replace(
                self.base,
                plant=plant,
                gains={k: tuple(v) for k, v in self.gains.items()},
                runs=tuple(self.runs()),
                disturbance=tuple(tuple(t for t in ch if t.amp != 0.0) for ch in self.disturbance),
                dt=self.dt,
                t_final=self.t_final,
                options=replace(self.options, max_samples=UI_MAX_SAMPLES) if for_ui else self.options,
                loop=self.loop,
            )
            return scenario_to_dict(edited)

    def to_scenario(self, *, for_ui: bool = False) -> Scenario:
        """Validate the current state; raises ScenarioError (one line) if something is out of range
        (``for_ui``: also beyond the dashboard's step budget per request)."""
        sc = scenario_from_dict(self.to_dict(for_ui=for_ui))
        return check_request(sc) if for_ui else sc

    # Small setters, each under the lock, so concurrent callbacks never interleave a half edit.

    def set_gain(self, name: str, channel: int, value: float) -> None:
        with self.lock:
            self.gains[name][channel] = float(value)

    def set_variant(self, label: str, on: bool) -> None:
        with self.lock:
            if on and label not in self.variants:
                self.variants.append(label)
            elif not on and label in self.variants:
                self.variants.remove(label)

    def set_primary_x0(self, x0: tuple[float, ...]) -> None:
        with self.lock:
            self.x0s = [tuple(float(v) for v in x0)] + self.x0s[1:]

    def set_extra_x0s(self, extra: list[tuple[float, ...]]) -> None:
        with self.lock:
            self.x0s = self.x0s[:1] + [x for x in extra if x != self.x0s[0]]

    def set_term(self, channel: int, k: int, **changes: Any) -> None:
        with self.lock:
            self.disturbance[channel][k] = replace(self.disturbance[channel][k], **changes)

    def set_option(self, name: str, value: Any) -> None:
        with self.lock:
            self.options = replace(self.options, **{name: value})

    def set_loop(self, **changes: Any) -> None:
        """Change fields of the real loop (validated with the rest by :meth:`to_scenario`)."""
        with self.lock:
            self.loop = replace(self.loop, **changes)

    def set_load(self, on: bool | None = None, **changes: float) -> None:
        with self.lock:
            if on is not None:
                self.load_on = on
            if changes:
                self.load = replace(self.load, **changes)

    def plant_param(self, name: str, nominal: bool = False) -> float:
        """A plant parameter: the simulated plant's, or (``nominal``) the controller's model's."""
        with self.lock:
            return float(getattr(self.nominal if nominal else self.params, name))

    def set_plant_param(self, name: str, value: float, nominal: bool = False) -> None:
        """Change one plant parameter (validated against its declared range by :meth:`to_scenario`)."""
        with self.lock:
            if nominal:
                self.nominal = replace(self.nominal, **{name: float(value)})
            else:
                self.params = replace(self.params, **{name: float(value)})

    def set_timing(self, dt: float | None = None, t_final: float | None = None) -> None:
        with self.lock:
            if dt is not None:
                self.dt = float(dt)
            if t_final is not None:
                self.t_final = float(t_final)
