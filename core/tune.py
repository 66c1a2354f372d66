"""Gain tuning: the gains that minimize a metric subject to metric constraints, on the batch engine.

The optimizer is :func:`scipy.optimize.differential_evolution` (see docs/tuning.md for why):
``vectorized=True`` with ``updating='deferred'`` hands it a whole generation at once, and that
generation (candidates x initial states) is ONE :func:`ftsmc.core.batch.run_batch` call. The
constraints are :class:`scipy.optimize.NonlinearConstraint` objects over the same batch: a cache
keyed by the candidate lets the objective and the constraints share one simulation.

* **Search space.** Each tuned gain (``alpha2``, one joint: ``alpha4[1]``) is searched inside its
  valid open interval (:data:`ftsmc.core.model.GAIN_SPECS`). A gain unbounded above is searched
  in log space of ``x - lo`` from a tenth to ten times the preset's distance ``v - lo``; a gain
  bounded on both sides (phi, theta, delta, ...) linearly over the interval minus a 1e-3 margin;
  ``NAME=LO:HI`` gives the range explicitly (it must lie inside the interval).
* **Worst case.** Objective and constraints hold for the worst initial state and channel: the
  largest value for the objective and for ``NAME<=VALUE``, the smallest for ``NAME>=VALUE``.
* **Feasible.** A candidate that was refused, diverged, or whose objective or a constrained metric
  is NaN ("never" settled) is infeasible, like one that breaks a constraint. The result is the
  best feasible candidate seen; it is simulated again on its own before it is returned
  (:func:`verify`), and with no feasible candidate :func:`tune` returns ``feasible=False``.
* **Budget.** ``budget`` candidates at most: a seeded Latin hypercube of ``P`` candidates, then
  ``budget // P - 1`` generations of ``P``; ``polish=False`` (a gradient polish would spend an
  unknown number of evaluations on non-smooth metrics).
* **Determinism.** The same seed gives the same candidates, the same batch results (the kernel is
  deterministic) and so the same result, bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .batch import METRIC_NAMES, BatchResult, Progress, format_value, run_batch
from .bounds import THEOREM2_CONTROLLERS, has_theorem2_bounds
from .extras import install_hint
from .gainmap import current_value
from .laws import one_of
from .model import GAIN_SPECS, Scenario, gain_spec
from .names import split_constraint, split_range
from .overrides import apply_overrides, parse_value
from .plant_types import plant_type
from .scenario import ScenarioError, scenario_from_dict, scenario_to_dict

__all__ = [
    "DEFAULT_GAINS", "MAX_BUDGET", "MIN_BUDGET", "Constraint", "FrontPoint", "GainRange", "ParetoResult", "TuneResult",
    "candidate_scenario", "check_budget_seed", "pareto", "metric_header", "metric_unit", "parse_runs",
    "check_metric", "parse_constraint", "parse_gain", "parse_x0s", "tune", "verify", "worst_values",
]

#: Gains tuned when none are named: the weights of the surface (15) and of the reaching law (37).
DEFAULT_GAINS = ("alpha1", "beta1", "alpha2", "beta2")
#: Fewest and most candidates one tuning may simulate.
MIN_BUDGET = 10
MAX_BUDGET = 1_000_000
#: The constraint value given to a candidate that cannot be scored (refused, diverged, NaN).
UNSCORED = 1e12
#: Relative margin kept from a bounded gain's open interval ends.
EDGE = 1e-3

#: The unit of each metric of :data:`METRIC_NAMES`, per plant: the arm's u is a torque (60), its q
#: in rad; the circuit (50) is dimensionless in the paper, so its u and x1 are "units of u / x1".
_UNITS: dict[str, dict[str, str]] = {
    "arm": {"u": "N m", "u2": "N^2 m^2 s", "x1": "rad s", "x1^2": "rad^2 s", "D": "rad/s^2"},
    "vdp": {"u": "units of u", "u2": "units of u^2 s", "x1": "units of x1 s", "x1^2": "units of x1^2 s",
            "D": "units of x2/s"},
}
_METRIC_QUANTITY = {"max_abs_u": "u", "chattering": "u", "control_energy": "u2", "iae": "x1", "ise": "x1^2",
                    "observer_rmse": "D"}


def _plant_units(plant: str) -> dict[str, str]:
    """:data:`_UNITS` of a built-in plant; a plug-in's from its declared units (core/plant_types.py)."""
    if plant in _UNITS:
        return _UNITS[plant]
    t = plant_type(plant)
    u, x, v = t.input_unit, t.position_unit, t.velocity_unit
    return {"u": u or "units of u", "u2": f"({u})^2 s" if u else "units of u^2 s",
            "x1": f"{x} s" if x else "units of x1 s", "x1^2": f"{x}^2 s" if x else "units of x1^2 s",
            "D": f"{v}/s" if v else "units of x2/s"}


def metric_unit(metric: str, plant: str) -> str:
    """The unit of ``metric`` on ``plant`` (a registered kind): s for every time and bound, else from u, x1 or D."""
    q = _METRIC_QUANTITY.get(metric)
    return "s" if q is None else _plant_units(plant)[q]


def metric_header(metric: str, plant: str) -> str:
    """A table column for ``metric``: its name and unit, e.g. ``settling_time (s)``, ``max_abs_u (N m)``."""
    return f"{metric} ({metric_unit(metric, plant)})"


@dataclass(frozen=True)
class Constraint:
    """``metric <= value`` or ``metric >= value``, on the worst initial state and channel."""

    metric: str
    op: str
    value: float

    def text(self) -> str:
        return f"{self.metric}{self.op}{format_value(self.value)}"

    def violation(self, worst: float) -> float:
        """How far ``worst`` is on the wrong side (<= 0 when met; :data:`UNSCORED` for NaN)."""
        if not math.isfinite(worst):
            return UNSCORED
        return worst - self.value if self.op == "<=" else self.value - worst

    def met(self, worst: float) -> bool:
        return self.violation(worst) <= 0.0


@dataclass(frozen=True)
class GainRange:
    """One searched gain: NAME (as for ``--set``), the range and whether it is searched in log space.

    In log space the searched variable is ``z = log(x - offset)``; else ``z = x``.
    """

    name: str
    lo: float
    hi: float
    log: bool
    offset: float = 0.0
    preset: float | None = None

    @property
    def bounds(self) -> tuple[float, float]:
        if self.log:
            return math.log(self.lo - self.offset), math.log(self.hi - self.offset)
        return self.lo, self.hi

    def value(self, z: float) -> float:
        """The gain for the searched variable, clipped into [lo, hi] (exp/log round-off)."""
        x = self.offset + math.exp(z) if self.log else float(z)
        return min(max(x, self.lo), self.hi)

    def text(self) -> str:
        return f"{self.name}={format_value(self.lo)}:{format_value(self.hi)}" + (" (log)" if self.log else "")


def parse_runs(text: str | None, sc: Scenario, flag: str = "--runs") -> list[int]:
    """``LABEL[,LABEL...]`` -> the indices of those runs of ``sc`` (default: the first run only).

    A label that holds a comma is matched whole first, so every run can be named."""
    labels = [r.label for r in sc.runs]
    if text is None:
        return [0]
    if text in labels:
        return [labels.index(text)]
    names = [n.strip() for n in text.split(",")]
    bad = [n for n in names if n not in labels]
    if bad or not names:
        raise ScenarioError(f"{flag}: {bad[0] if bad else text!r} is not a run of {sc.name}; expected a comma list "
                            f"of {', '.join(repr(x) for x in labels)}")
    if len(set(names)) != len(names):
        raise ScenarioError(f"{flag}: {text!r}; a run is named twice")
    return [labels.index(n) for n in names]


def _run_list(run: int | Sequence[int]) -> list[int]:
    return [run] if isinstance(run, int) else list(run)


def check_metric(sc: Scenario, run: int | Sequence[int], metric: str, flag: str) -> None:
    """A metric that exists for these runs (an index or a list), or a one-line :class:`ScenarioError`."""
    if metric not in METRIC_NAMES:
        raise ScenarioError(f"{flag}: {metric!r} is not a metric; expected one of {', '.join(METRIC_NAMES)}")
    for i in _run_list(run):
        _check_metric_run(sc.runs[i], metric, flag)


def _check_metric_run(r: Any, metric: str, flag: str) -> None:
    if metric.startswith("bound_") and not has_theorem2_bounds(r.controller):
        raise ScenarioError(f"{flag}: Theorem 2 gives no bound for run {r.label!r} ({r.controller}); "
                            f"choose a run of {one_of(THEOREM2_CONTROLLERS)} (--runs)")
    if not r.observer and metric in ("observer_rmse", "gain_condition_time"):
        raise ScenarioError(f"{flag}: run {r.label!r} has no observer, so {metric} does not exist; "
                            "choose a run with the observer (--runs)")


def parse_constraint(text: str, sc: Scenario, run: int | Sequence[int] = 0) -> Constraint:
    """Read ``NAME<=VALUE`` or ``NAME>=VALUE`` with a regular expression (never evaluated as code).

    Parameters
    ----------
    text : str
        As after ``ftsmc tune --subject-to``: ``max_abs_u<=300``, ``chattering<=0.01``.
    sc : Scenario
        The scenario to tune: the metric must exist for its run(s) (an observer metric needs the observer).
    run : int or sequence of int, optional
        The run(s) of ``sc`` tuned.

    Returns
    -------
    Constraint
        The metric, ``"<="`` or ``">="`` and the finite value.

    Raises
    ------
    ScenarioError
        Bad syntax, an unknown metric or a non-finite value.

    Examples
    --------
    >>> import ftsmc
    >>> c = ftsmc.parse_constraint("max_abs_u<=1000", ftsmc.load("vdp-test1"))
    >>> c.metric, c.op, c.value, c.text()
    ('max_abs_u', '<=', 1000.0, 'max_abs_u<=1000.0')
    """
    parts = split_constraint(text)
    if parts is None:
        raise ScenarioError(f"--subject-to: {text!r}; expected NAME<=VALUE or NAME>=VALUE, e.g. max_abs_u<=300")
    name, op, raw = parts
    check_metric(sc, run, name, "--subject-to")
    value = float(raw)  # the regular expression admits 1e999: infinite, refused below
    if not math.isfinite(value):
        raise ScenarioError(f"--subject-to: {text!r}; VALUE must be a finite number")
    return Constraint(name, op, value)


def parse_gain(text: str, sc: Scenario) -> GainRange:
    """Read ``NAME`` or ``NAME=LO:HI`` (NAME a gain, one joint as ``alpha4[1]``) into its search range.

    Parameters
    ----------
    text : str
        As in ``ftsmc tune --gains``: ``alpha2``, ``alpha2=1:4``, ``alpha4[1]=5:9``.
    sc : Scenario
        Gives the preset's value and the number of joints.

    Returns
    -------
    GainRange
        The searched range (a default one around the preset's value without ``=LO:HI``).

    Raises
    ------
    ScenarioError
        Not a gain, no such joint, or a range the gain's constraint refuses.

    Examples
    --------
    >>> import ftsmc
    >>> g = ftsmc.parse_gain("alpha2=1:4", ftsmc.load("vdp-test1"))
    >>> g.name, g.bounds, g.preset, g.text()
    ('alpha2', (1.0, 4.0), 3.0, 'alpha2=1.0:4.0')
    """
    parts = split_range(text)
    if parts is None or gain_spec(parts[0]) is None:
        raise ScenarioError(f"--gains: {text.strip()!r}; expected a gain name ({GAIN_SPECS[0].name} ... "
                            f"{GAIN_SPECS[-1].name}, one joint as alpha4[1]), optionally NAME=LO:HI")
    gain, joint, lo_s, hi_s = parts
    if joint is not None and joint >= sc.channels:
        raise ScenarioError(f"--gains: {text.strip()!r}; no such joint, the plant has {sc.channels} channel(s) numbered from 0")
    name = gain if joint is None else f"{gain}[{joint}]"
    spec = gain_spec(gain)
    assert spec is not None
    v = current_value(sc, name)
    if lo_s is not None and hi_s is not None:  # both or neither (the grammar's NAME=LO:HI)
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise ScenarioError(f"--gains: {text.strip()!r}; LO and HI must be numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ScenarioError(f"--gains: {text.strip()!r}; expected finite LO < HI")
        if not (spec.contains(lo) and spec.contains(hi)):
            raise ScenarioError(f"--gains: {text.strip()!r}; the range must lie inside {spec.allowed()}")
        log = math.isinf(spec.hi) and hi - spec.lo >= 10 * (lo - spec.lo)
        return GainRange(name, lo, hi, log, spec.lo if log else 0.0, v)
    if math.isinf(spec.hi):
        d = (v - spec.lo) if v is not None and v > spec.lo else 1.0
        return GainRange(name, spec.lo + d / 10, spec.lo + 10 * d, True, spec.lo, v)
    w = spec.hi - spec.lo
    return GainRange(name, spec.lo + EDGE * w, spec.hi - EDGE * w, False, 0.0, v)


def parse_x0s(text: str, sc: Scenario) -> list[str]:
    """``'2,-1; 5,0'`` -> the ``x0=...`` assignments, each checked by the validator."""
    states = [s.strip() for s in text.split(";") if s.strip()]
    if not states:
        raise ScenarioError(f"--x0: {text!r}; expected one or more states separated by ';', e.g. '2,-1; 5,0'")
    out = []
    for s in states:
        a = f"x0={s}"
        try:
            apply_overrides(sc, [a])
        except ScenarioError as exc:
            raise ScenarioError(f"--x0: {s!r}: {exc}") from None
        out.append(a)
    return out


def worst_values(res: BatchResult, metric: str, op: str = "<=") -> np.ndarray:
    """Per variant, the worst over the batch's runs and channels: the max for ``<=`` / minimize, the min for ``>=``.

    NaN where any run's channel is NaN (a channel that never settled is not averaged away).
    """
    v = res.value(metric)
    v = v.reshape(v.shape[0], -1)
    w = v.max(axis=1) if op == "<=" else v.min(axis=1)
    return np.where(np.isnan(v).any(axis=1), np.nan, w)


@dataclass(frozen=True)
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    feasible : bool
        Whether a candidate met every constraint (and settled, and did not diverge).
    gains : dict
        The best candidate's gains ``{NAME: value}`` (empty when infeasible).
    objective : float
        Its worst objective over the initial states and channels (NaN when infeasible).
    worst : dict
        Its worst value of every constrained metric.
    scenario : Scenario or None
        The tuned scenario (the preset file to write), re-verified.
    preset_objective, preset_feasible
        The same numbers for the preset's own gains (evaluated once, outside the budget).
    evaluations : int
        Candidates simulated (each on every initial state).
    history : list of (evaluations, best objective)
        Best feasible objective after each generation (NaN before the first feasible one).
    objective_name, constraints, tuned_runs, ranges
        What was asked: the metric minimized, the constraints, the labels of the tuned runs (of
        ``base``) and the searched ranges (:meth:`GainRange.text`). ``scenario`` holds only the
        tuned runs, with a title and description that say all this and the result.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> res = ftsmc.tune(sc, "reaching_time", gains=[ftsmc.parse_gain("alpha2=1:4", sc)], budget=10)
    >>> res.feasible, list(res.gains), res.objective_name, res.evaluations <= 10
    (True, ['alpha2'], 'reaching_time', True)
    >>> res.objective <= res.preset_objective          # never worse than the preset's own gains
    True
    """

    feasible: bool
    gains: dict[str, float]
    objective: float
    worst: dict[str, float]
    scenario: Scenario | None
    preset_objective: float
    preset_feasible: bool
    evaluations: int
    runs: int
    steps: int
    elapsed: float
    generations: int
    population: int
    history: list[tuple[int, float]] = field(default_factory=list)
    scheduler: str = "threads"
    message: str = ""
    objective_name: str = ""
    constraints: tuple[Constraint, ...] = ()
    tuned_runs: tuple[str, ...] = ()
    ranges: tuple[str, ...] = ()

    def report(self, preset: str, *, budget: int, seed: int, x0s: Sequence[str] = (),
               out: str | None = None) -> dict[str, Any]:
        """The tuning as the report ``ftsmc tune --json`` prints (docs/tuning.md).

        ``preset`` names the base scenario, ``budget`` and ``seed`` are what :func:`tune` was
        given, ``x0s`` its ``x0=...`` assignments and ``out`` where the tuned preset file was
        written (reported only when feasible). The values are Python and numpy numbers with NaN
        for "none": ``ftsmc.app.summary.to_jsonable`` makes it strict JSON.
        """
        labels = list(self.tuned_runs)
        ok = self.feasible
        return {
            "preset": preset, "run": ", ".join(labels), "tuned_runs": labels, "minimize": self.objective_name,
            "subject_to": [c.text() for c in self.constraints], "x0": [a.split("=", 1)[1] for a in x0s] or None,
            "feasible": ok, "objective": self.objective if ok else None,
            "worst": self.worst if ok else None, "gains": self.gains if ok else None,
            "preset_objective": self.preset_objective, "preset_feasible": self.preset_feasible,
            "budget": budget, "seed": seed, "evaluations": self.evaluations, "runs": self.runs,
            "population": self.population, "generations": self.generations, "steps": self.steps,
            "elapsed_s": round(self.elapsed, 3), "evaluations_per_s": round(self.evaluations / self.elapsed, 2),
            "scheduler": self.scheduler, "history": [[e, b] for e, b in self.history],
            "out": str(out) if ok and out is not None else None, "message": self.message,
            "title": self.scenario.title if ok and self.scenario is not None else None,
        }


#: Seeds are 32-bit, as numpy's generators take them (a negative one was a traceback).
MAX_SEED = 2**32 - 1


def check_budget_seed(budget: int, seed: int) -> None:
    if not MIN_BUDGET <= budget <= MAX_BUDGET:
        raise ScenarioError(f"--budget: {budget}; expected {MIN_BUDGET} to {MAX_BUDGET} evaluations")
    if not 0 <= seed <= MAX_SEED:
        raise ScenarioError(f"--seed: {seed}; expected 0 <= seed <= {MAX_SEED}")


def _assignments(ranges: Sequence[GainRange], x: Sequence[float]) -> list[str]:
    return [f"{g.name}={format_value(g.value(z))}" for g, z in zip(ranges, x)]


def candidate_scenario(base: Scenario, run: int | Sequence[int], gains: dict[str, float], x0s: Sequence[str], *,
                       suffix: str = "tuned", note: str = "", title: str = "", description: str = "") -> Scenario:
    """The preset file of a candidate: the tuned run(s) only, with the gains set, and with ``x0s``
    each tuned run once per initial state (``ftsmc run`` on the file shows every case the worst
    case was taken over).

    The gains are the scenario's, shared by every run: the preset's other runs (the comparison
    rows) would silently run the tuned gains too, so they are left out; the original preset
    still holds them. ``title`` and ``description`` (cut to the schema's lengths) replace the
    preset's, which describe the runs it compared, not this file.
    """
    sc = apply_overrides(base, [f"{k}={format_value(v)}" for k, v in gains.items()])
    d = scenario_to_dict(sc)
    chosen = [d["runs"][i] for i in _run_list(run)]
    if x0s:
        d["runs"] = [dict(r, label=f"{r['label']} x0={a.split('=', 1)[1]}", x0=parse_value(a.split("=", 1)[1]))
                     for r in chosen for a in x0s]
    else:
        d["runs"] = chosen
    d["name"] = f"{base.name}-{suffix}"
    if title:
        d["title"] = _cut(title, TITLE_MAX)
    if description:
        d["description"] = _cut(description, DESCRIPTION_MAX)
    if note:
        d["notes"] = dict(d.get("notes") or {}, **{suffix: note})
    return scenario_from_dict(d)


#: Longest title and description of a preset file (:class:`ftsmc.core.scenario.ScenarioFile`).
TITLE_MAX = 200
DESCRIPTION_MAX = 10_000


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _num(v: float) -> str:
    """A measured value for a person: 6 significant digits, "never" for NaN (never settled)."""
    return f"{v:.6g}" if math.isfinite(v) else "never"


def _objective_text(objective: str, constraints: Sequence[Constraint], plant: str) -> str:
    cons = ", ".join(c.text() for c in constraints)
    return f"worst {objective} ({metric_unit(objective, plant)})" + (f" subject to {cons}" if cons else "")


def tuned_text(base: Scenario, res: TuneResult, *, budget: int, seed: int, x0s: Sequence[str] = ()) -> tuple[str, str]:
    """The title and description of a tuned preset: what was tuned, for which objective and
    constraints, and what it measured against the preset's own gains."""
    plant, unit = base.plant.kind, metric_unit(res.objective_name, base.plant.kind)
    runs = ", ".join(res.tuned_runs)
    title = (f"{base.name} tuned: {', '.join(res.gains)} of {runs} for {res.objective_name} = "
             f"{_num(res.objective)} {unit} (preset's gains: {_num(res.preset_objective)} {unit}"
             f"{'' if res.preset_feasible else ', infeasible'})")
    others = [r.label for r in base.runs if r.label not in res.tuned_runs]
    states = "; ".join(a.split("=", 1)[1] for a in x0s) or "each run's own x(0)"
    parts = [
        f"Written by ftsmc tune from {base.name}.",
        f"Tuned: {', '.join(f'{k} = {v:.6g}' for k, v in res.gains.items())}, searched over "
        f"{', '.join(res.ranges) or ', '.join(res.gains)}, for the run(s) {runs}, from {states}.",
        f"Objective: minimize the {_objective_text(res.objective_name, res.constraints, plant)}, the worst over "
        "the runs, initial states and channels.",
        f"Result: {res.objective_name} = {_num(res.objective)} {unit}"
        + "".join(f"; worst {c.metric} = {_num(res.worst[c.text()])} {metric_unit(c.metric, plant)} ({c.text()})"
                  for c in res.constraints if c.text() in res.worst)
        + f". With the preset's own gains: {res.objective_name} = {_num(res.preset_objective)} {unit}"
        + ("" if res.preset_feasible else " (they break a constraint or never settle)") + ".",
        f"Search: differential evolution, {res.evaluations} candidates (budget {budget}, seed {seed}).",
    ]
    if others:
        parts.append(f"Only the tuned run(s) are kept: the preset's other runs ({', '.join(others)}) share the "
                     f"scenario's gains and were not tuned; {base.name} still holds them.")
    return title, " ".join(parts)


def verify(sc: Scenario, run_labels: Sequence[str], objective: str, constraints: Sequence[Constraint],
           *, scheduler: Any = None) -> tuple[bool, float, dict[str, float]]:
    """Simulate ``sc``'s runs again: (feasible, worst objective, worst constrained metrics)."""
    res = run_batch(sc, [[]], runs=list(run_labels), scheduler=scheduler)
    ok = bool((res.status == "ok").all())

    def worst(metric: str, op: str) -> float:
        v = res.value(metric)[0]  # (runs, channels)
        if np.isnan(v).any():
            return math.nan
        return float(v.max() if op == "<=" else v.min())

    obj = worst(objective, "<=")
    vals = {c.text(): worst(c.metric, c.op) for c in constraints}
    feasible = ok and math.isfinite(obj) and all(c.met(vals[c.text()]) for c in constraints)
    return feasible, obj, vals


class _Evaluator:
    """Candidates (search-space vectors) -> worst objectives and constraint rows, one batch per call, cached.

    ``g`` row 0 is "scored" (0, or :data:`UNSCORED` when refused, diverged or an objective is NaN);
    then one row per constraint (:meth:`Constraint.violation` of the worst value).
    """

    def __init__(self, base: Scenario, labels: Sequence[str], ranges: Sequence[GainRange], objectives: Sequence[str],
                 constraints: Sequence[Constraint], states: Sequence[str | None], scheduler: Any,
                 cancel: Callable[[], bool] | None) -> None:
        self.base, self.labels, self.ranges = base, list(labels), list(ranges)
        self.objectives, self.constraints, self.states = list(objectives), list(constraints), list(states)
        self.scheduler, self.cancel = scheduler, cancel
        self.cache: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = {}
        self.evals = self.runs = self.steps = 0
        self.where = "threads"

    def __call__(self, keys: Sequence[tuple[float, ...]]) -> list[tuple[np.ndarray, np.ndarray]]:
        todo = list(dict.fromkeys(k for k in keys if k not in self.cache))
        if todo:
            self._run(todo)
        return [self.cache[k] for k in keys]

    def _run(self, todo: list[tuple[float, ...]]) -> None:
        states = self.states
        variants = [_assignments(self.ranges, k) + ([s] if s else []) for k in todo for s in states]
        res = run_batch(self.base, variants, runs=self.labels, scheduler=self.scheduler, cancel=self.cancel)
        self.evals += len(todo)
        self.runs += len(variants) * len(self.labels)
        self.steps += res.steps
        self.where = res.scheduler
        ns = len(states)
        ok = (res.status == "ok").all(axis=1).reshape(len(todo), ns).all(axis=1)

        def over_states(metric: str, op: str) -> np.ndarray:
            w = worst_values(res, metric, op).reshape(len(todo), ns)
            return np.where(np.isnan(w).any(axis=1), np.nan, w.max(axis=1) if op == "<=" else w.min(axis=1))

        objs = np.column_stack([over_states(m, "<=") for m in self.objectives])
        objs[~ok] = np.nan
        scored = np.where(ok & np.isfinite(objs).all(axis=1), 0.0, UNSCORED)
        rows = [scored] + [np.array([c.violation(float(v)) for v in over_states(c.metric, c.op)])
                           for c in self.constraints]
        g = np.vstack(rows)
        for j, k in enumerate(todo):
            self.cache[k] = (objs[j], g[:, j])

    def feasible(self, key: tuple[float, ...]) -> bool:
        return bool((self.cache[key][1] <= 0).all())


def tune(
    base: Scenario,
    objective: str,
    *,
    constraints: Sequence[Constraint] = (),
    gains: Sequence[GainRange] | None = None,
    run: int | Sequence[int] = 0,
    x0s: Sequence[str] = (),
    budget: int = 500,
    seed: int = 0,
    scheduler: Any = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    history: list[tuple[int, float]] | None = None,
) -> TuneResult:
    """Minimize the worst ``objective`` over the initial states subject to ``constraints``.

    Parameters
    ----------
    base : Scenario
        The preset to tune (its other settings stay).
    objective : str
        A metric of :data:`ftsmc.core.batch.METRIC_NAMES`, minimized.
    constraints : sequence of Constraint
        From :func:`parse_constraint`.
    gains : sequence of GainRange, optional
        From :func:`parse_gain`; default :data:`DEFAULT_GAINS`.
    run : int or sequence of int
        The run(s) of ``base`` tuned (indices; :func:`parse_runs` reads labels). The objective and
        constraints hold for the worst of them; the tuned preset holds only them.
    x0s : sequence of str
        ``x0=...`` assignments (:func:`parse_x0s`); default the run's own initial state.
    budget : int
        Most candidates to simulate.
    seed : int
        Seeds the Latin hypercube and the optimizer.
    scheduler : str or distributed.Client, optional
        Run the batches on a Dask cluster.
    progress : callable, optional
        ``progress(evaluations, budget)`` after each generation (:data:`~ftsmc.core.batch.Progress`).
    cancel : callable, optional
        Passed to :func:`run_batch`; raises ``Cancelled``.
    history : list, optional
        The list the search appends ``(evaluations, best objective)`` to, before each ``progress``
        call (a caller draws the convergence live from it); the result's ``history`` is this list.

    Returns
    -------
    TuneResult
        The best feasible gains, re-verified as a preset (``scenario``), and the preset's own score.

    Raises
    ------
    ScenarioError
        An unknown metric, a gain named twice, a budget or seed out of range.
    Cancelled
        ``cancel()`` returned true.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> res = ftsmc.tune(sc, "reaching_time", constraints=[ftsmc.parse_constraint("max_abs_u<=1000", sc)],
    ...                  gains=[ftsmc.parse_gain("alpha2=1:4", sc)], budget=10, seed=0)
    >>> res.feasible, list(res.worst), res.worst["max_abs_u<=1000.0"] <= 1000
    (True, ['max_abs_u<=1000.0'], True)
    >>> res.scenario.gain("alpha2") == res.gains["alpha2"]      # the tuned preset holds the gains
    True
    >>> ftsmc.tune(sc, "speed")
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: --minimize: ...
    """
    from scipy.optimize import NonlinearConstraint, differential_evolution  # noqa: PLC0415
    from scipy.stats import qmc  # noqa: PLC0415

    check_metric(base, run, objective, "--minimize")
    check_budget_seed(budget, seed)
    ranges = list(gains) if gains else [parse_gain(g, base) for g in DEFAULT_GAINS]
    names = [g.name for g in ranges]
    if len(set(names)) != len(names):
        raise ScenarioError(f"--gains: {','.join(names)}; a gain is named twice")
    runs = _run_list(run)
    tuned_labels = [base.runs[i].label for i in runs]
    states: list[str | None] = list(x0s) or [None]
    n = len(ranges)
    # A population of 15 per gain (scipy's default), smaller when the budget allows fewer than
    # four generations; never below 5 (best1bin mutates with two others and the best).
    pop = int(max(5, min(15 * n, budget // 4)))
    maxiter = budget // pop - 1
    lo = np.array([g.bounds[0] for g in ranges])
    hi = np.array([g.bounds[1] for g in ranges])
    init = qmc.scale(qmc.LatinHypercube(d=n, seed=seed).random(pop), lo, hi)

    ev = _Evaluator(base, tuned_labels, ranges, [objective], constraints, states, scheduler, cancel)
    best: dict[str, Any] = {"obj": math.inf, "x": None}
    history = [] if history is None else history
    t0 = time.perf_counter()

    def evaluate(xs: np.ndarray) -> list[tuple[float, ...]]:
        keys = [tuple(map(float, xs[:, j])) for j in range(xs.shape[1])]
        before = ev.evals
        ev(keys)
        if ev.evals != before:
            for k in keys:
                o = float(ev.cache[k][0][0])
                if ev.feasible(k) and o < best["obj"]:
                    best["obj"], best["x"] = o, k
            history.append((ev.evals, best["obj"] if best["x"] is not None else math.nan))
            if progress is not None:
                progress(ev.evals, budget)
        return keys

    def constraint_fun(xs: np.ndarray) -> np.ndarray:
        keys = evaluate(np.asarray(xs, dtype=float).reshape(n, -1))
        return np.array([ev.cache[k][1] for k in keys]).T

    def objective_fun(xs: np.ndarray) -> np.ndarray:
        keys = evaluate(np.asarray(xs, dtype=float).reshape(n, -1))
        out = np.array([ev.cache[k][0][0] for k in keys])
        return np.where(np.isfinite(out), out, UNSCORED)

    m = 1 + len(constraints)
    nlc = NonlinearConstraint(constraint_fun, -np.inf, np.zeros(m))
    if maxiter >= 0:
        # atol=-1: scipy stops when the energies' spread <= atol + tol |mean|; a population whose
        # candidates all score alike (all never settled) would stop it early, so the budget is always spent.
        differential_evolution(
            objective_fun, list(zip(lo, hi)), constraints=(nlc,), init=init, maxiter=max(maxiter, 0),
            polish=False, vectorized=True, updating="deferred", rng=seed, tol=0.0, atol=-1.0,
        )
    gens = max(maxiter, 0)
    preset_sc = candidate_scenario(base, runs, {}, x0s, suffix="preset")
    preset_feasible, preset_obj, _ = verify(preset_sc, [r.label for r in preset_sc.runs], objective, constraints,
                                            scheduler=scheduler)
    common: dict[str, Any] = dict(preset_objective=preset_obj, preset_feasible=preset_feasible, evaluations=ev.evals,
                  runs=ev.runs, steps=ev.steps, generations=gens, population=pop,
                  history=history, scheduler=ev.where, objective_name=objective, constraints=tuple(constraints),
                  tuned_runs=tuple(tuned_labels), ranges=tuple(g.text() for g in ranges))
    if best["x"] is None:
        return TuneResult(False, {}, math.nan, {}, None, elapsed=time.perf_counter() - t0,
                          message="infeasible: no candidate met every constraint (or settled)", **common)
    tuned = {g.name: g.value(z) for g, z in zip(ranges, best["x"])}
    sc = candidate_scenario(base, runs, tuned, x0s, note=(
        f"ftsmc tune: minimize {objective} subject to {', '.join(c.text() for c in constraints) or 'nothing'}, "
        f"gains {', '.join(names)}, runs {', '.join(tuned_labels)}, budget {budget}, seed {seed}"))
    feasible, obj, worst = verify(sc, [r.label for r in sc.runs], objective, constraints, scheduler=scheduler)
    if not feasible or obj != best["obj"]:
        # Never returned unverified: the rerun of the file must be what the search scored.
        return TuneResult(False, tuned, obj, worst, None, elapsed=time.perf_counter() - t0,
                          message=f"the best candidate did not verify (objective {best['obj']!r} in the search, "
                                  f"{obj!r} rerun)", **common)
    res = TuneResult(True, tuned, obj, worst, sc, elapsed=time.perf_counter() - t0, **common)
    title, description = tuned_text(base, res, budget=budget, seed=seed, x0s=x0s)
    return replace(res, scenario=_retitled(sc, title, description))


def _retitled(sc: Scenario, title: str, description: str) -> Scenario:
    """``sc`` with a new title and description, validated like a file (they do not change a run)."""
    d = scenario_to_dict(sc)
    d["title"], d["description"] = _cut(title, TITLE_MAX), _cut(description, DESCRIPTION_MAX)
    return scenario_from_dict(d)


@dataclass(frozen=True)
class FrontPoint:
    """One non-dominated feasible candidate: its gains, worst objective values and constrained metrics."""

    gains: dict[str, float]
    objectives: tuple[float, ...]
    scenario: Scenario


@dataclass(frozen=True)
class ParetoResult:
    """The outcome of :func:`pareto`: the feasible front (sorted by the first objective) and the preset's point.

    Attributes
    ----------
    objectives : tuple of str
        The metrics, all minimized.
    front : list of FrontPoint
        Each point's ``gains``, ``objectives`` and re-verified ``scenario``.
    preset_objectives, preset_feasible
        The preset's own point.
    evaluations : int
        Candidates simulated.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> p = ftsmc.pareto(sc, ["reaching_time", "control_energy"], gains=[ftsmc.parse_gain("alpha2=1:4", sc)],
    ...                  budget=10)
    >>> p.objectives, len(p.front) >= 1, p.evaluations <= 10
    (('reaching_time', 'control_energy'), True, True)
    >>> firsts = [pt.objectives[0] for pt in p.front]
    >>> firsts == sorted(firsts)
    True
    """

    objectives: tuple[str, ...]
    front: list[FrontPoint]
    preset_objectives: tuple[float, ...]
    preset_feasible: bool
    evaluations: int
    runs: int
    elapsed: float
    generations: int
    population: int
    scheduler: str = "threads"
    constraints: tuple[Constraint, ...] = ()
    tuned_runs: tuple[str, ...] = ()

    def report(self, preset: str, *, out_dir: str | Path | None = None, files: Sequence[str] = ()) -> dict[str, Any]:
        """The front as the report ``ftsmc tune --pareto --json`` prints: each point's gains and
        objectives, with ``out_dir/frontI.json`` (its preset file, None without ``out_dir``), and
        the ``files`` written beside them. NaN stands for "none" (``to_jsonable`` makes it strict JSON)."""
        metrics = list(self.objectives)
        return {"preset": preset, "run": ", ".join(self.tuned_runs), "tuned_runs": list(self.tuned_runs),
                "pareto": metrics, "subject_to": [c.text() for c in self.constraints], "points": len(self.front),
                "front": [dict(p.gains, **dict(zip(metrics, p.objectives)),
                               preset=None if out_dir is None else str(Path(out_dir) / f"front{i}.json"))
                          for i, p in enumerate(self.front)],
                "preset_objectives": self.preset_objectives, "preset_feasible": self.preset_feasible,
                "evaluations": self.evaluations, "population": self.population, "generations": self.generations,
                "elapsed_s": round(self.elapsed, 3), "files": [str(f) for f in files]}


def pareto(
    base: Scenario,
    objectives: Sequence[str],
    *,
    constraints: Sequence[Constraint] = (),
    gains: Sequence[GainRange] | None = None,
    run: int | Sequence[int] = 0,
    x0s: Sequence[str] = (),
    budget: int = 500,
    seed: int = 0,
    scheduler: Any = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
) -> ParetoResult:
    """The front of the worst ``objectives`` (all minimized) with pymoo's NSGA-II, one batch per generation.

    Same search space, worst case, feasibility and budget rules as :func:`tune`. Every front point
    is simulated again from its own preset file's scenario before it is returned (a point that
    does not reproduce is dropped). Needs the ``tune`` extra (from a checkout:
    ``.venv/bin/pip install -e '.[tune]'``).

    Parameters
    ----------
    base : Scenario
        The preset to tune.
    objectives : sequence of str
        Two or more different metrics, all minimized (worst over the runs, initial states and channels).
    constraints, gains, run, x0s, budget, seed, scheduler, progress, cancel
        As for :func:`tune`.

    Returns
    -------
    ParetoResult
        The non-dominated feasible points, each with its preset file's scenario.

    Raises
    ------
    ScenarioError
        pymoo missing, fewer than two objectives, an unknown metric, a budget or seed out of range.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> gains = [ftsmc.parse_gain("alpha2=1:4", sc), ftsmc.parse_gain("beta2=1:8", sc)]
    >>> p = ftsmc.pareto(sc, ["reaching_time", "control_energy"], gains=gains, budget=20, seed=0)
    >>> all(sorted(pt.gains) == ["alpha2", "beta2"] for pt in p.front)
    True
    >>> ftsmc.pareto(sc, ["reaching_time"])
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: --pareto: reaching_time; expected two or more different metrics
    """
    try:
        from pymoo.algorithms.moo.nsga2 import NSGA2  # noqa: PLC0415
        from pymoo.core.problem import Problem  # noqa: PLC0415
        from pymoo.operators.sampling.lhs import LHS  # noqa: PLC0415
        from pymoo.optimize import minimize  # noqa: PLC0415
    except ImportError:
        raise ScenarioError(f"--pareto: pymoo is not installed; install the extra: {install_hint('tune')}") from None
    objectives = list(objectives)
    if len(objectives) < 2 or len(set(objectives)) != len(objectives):
        raise ScenarioError(f"--pareto: {','.join(objectives)}; expected two or more different metrics")
    for m in objectives:
        check_metric(base, run, m, "--pareto")
    check_budget_seed(budget, seed)
    ranges = list(gains) if gains else [parse_gain(g, base) for g in DEFAULT_GAINS]
    runs = _run_list(run)
    tuned_labels = [base.runs[i].label for i in runs]
    states: list[str | None] = list(x0s) or [None]
    n = len(ranges)
    ev = _Evaluator(base, tuned_labels, ranges, objectives, constraints, states, scheduler, cancel)
    lo = np.array([g.bounds[0] for g in ranges])
    hi = np.array([g.bounds[1] for g in ranges])

    class _Problem(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=n, n_obj=len(objectives), n_ieq_constr=1 + len(constraints), xl=lo, xu=hi)

        def _evaluate(self, X, out, *args, **kwargs):  # noqa: N803 - pymoo's names
            keys = [tuple(map(float, x)) for x in np.asarray(X, dtype=float)]
            vals = ev(keys)
            F = np.array([v[0] for v in vals])
            out["F"] = np.where(np.isfinite(F), F, UNSCORED)
            out["G"] = np.array([v[1] for v in vals])
            if progress is not None:
                progress(ev.evals, budget)

    pop = int(max(4, min(40, budget // 4)))
    gens = max(1, budget // pop)
    t0 = time.perf_counter()
    minimize(_Problem(), NSGA2(pop_size=pop, sampling=LHS(), eliminate_duplicates=True), ("n_gen", gens),
             seed=seed, verbose=False)
    # The front from every feasible candidate seen (not only the last population).
    feas = [k for k in ev.cache if ev.feasible(k)]
    F = np.array([ev.cache[k][0] for k in feas]) if feas else np.zeros((0, len(objectives)))
    keep = [i for i in range(len(feas)) if not any(
        (F[j] <= F[i]).all() and (F[j] < F[i]).any() for j in range(len(feas)) if j != i)]
    keep.sort(key=lambda i: tuple(F[i]))
    seen: set[tuple[float, ...]] = set()
    front: list[FrontPoint] = []
    for i in keep:
        if tuple(F[i]) in seen:  # equal objectives: one point is enough
            continue
        seen.add(tuple(F[i]))
        g = {r.name: r.value(z) for r, z in zip(ranges, feas[i])}
        plant = base.plant.kind
        measured = ", ".join(f"{m} = {_num(float(v))} {metric_unit(m, plant)}" for m, v in zip(objectives, F[i]))
        cons = ", ".join(c.text() for c in constraints)
        sc = candidate_scenario(
            base, runs, g, x0s, suffix=f"front{len(front)}",
            note=f"ftsmc tune --pareto {','.join(objectives)}: point {len(front)}, budget {budget}, seed {seed}",
            title=f"{base.name} front point {len(front)}: {', '.join(g)} of {', '.join(tuned_labels)}; {measured}",
            description=(
                f"Written by ftsmc tune --pareto from {base.name}: point {len(front)} of the front of "
                f"{' against '.join(f'worst {m} ({metric_unit(m, plant)})' for m in objectives)}"
                f"{' subject to ' + cons if cons else ''}, the worst over the run(s) {', '.join(tuned_labels)}, "
                f"their initial states and channels. Gains: {', '.join(f'{k} = {v:.6g}' for k, v in g.items())}. "
                f"Measured: {measured}. NSGA-II, budget {budget}, seed {seed}."
                + (f" Only the tuned run(s) are kept; {base.name} still holds the others."
                   if len(runs) < len(base.runs) else "")))
        labels = [r.label for r in sc.runs]
        rerun = run_batch(sc, [[]], runs=labels, scheduler=scheduler)
        objs = tuple(float(np.max(rerun.value(m)[0])) for m in objectives)
        if (rerun.status == "ok").all() and objs == tuple(map(float, F[i])):
            front.append(FrontPoint(g, objs, sc))
    preset_sc = candidate_scenario(base, runs, {}, x0s, suffix="preset")
    labels = [r.label for r in preset_sc.runs]
    rr = run_batch(preset_sc, [[]], runs=labels, scheduler=scheduler)
    p_objs = tuple(float(np.max(rr.value(m)[0])) for m in objectives)
    p_ok = bool((rr.status == "ok").all()) and all(math.isfinite(v) for v in p_objs) and all(
        c.met(float(np.max(rr.value(c.metric)[0]) if c.op == "<=" else np.min(rr.value(c.metric)[0])))
        for c in constraints)
    return ParetoResult(tuple(objectives), front, p_objs, p_ok, ev.evals, ev.runs, time.perf_counter() - t0,
                        gens, pop, ev.where, tuple(constraints), tuple(tuned_labels))
