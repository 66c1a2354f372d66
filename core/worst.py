"""The worst case of Theorem 2's bound: initial states and disturbances that take longest to reach and settle.

``ftsmc worst PRESET`` searches, for the preset's first run, the initial error xi(0) in the ball
|xi(0)| <= R and the disturbance's amplitude and frequency inside the theorems' assumption, for
the largest measured reaching and settling times relative to T_r (42) and T (47) (the score is
``max(T_reach / T_r, T_settle / T)`` over the channels). The search is scipy's differential
evolution (one :func:`ftsmc.core.batch.run_batch` per generation, as in :mod:`ftsmc.core.tune`);
the same budget spent on uniform random samples of the same space is the baseline.

The assumption (Theorem 1: v(t) > |D'|, reached in finite time by Proposition 1): inequality (27),
eps0^2 + tau^2 D1^2 / (v_d eta0^2) < eta1^2 / 4 with tau > 1, bounds the |D'| the observer gains
can follow: D1 < eta0 sqrt(v_d (eta1^2/4 - eps0^2)) / tau, whose supremum (tau -> 1) is
:func:`d1_limit` (0 when eps0 >= eta1/2: (27) cannot hold). Every searched disturbance keeps
max |D'| <= (1 - :data:`D1_MARGIN`) * d1_limit on every channel, with max |D'| bounded by
:func:`ddot_bound` (sum of amp * 2 pi f for sin/cos terms, amp * rate for exp terms).

The space: xi(0) in the box [-R, R]^(2n) scaled onto the ball when it is outside (so the search
reaches the sphere, where the worst cases lie); an amplitude multiplier k in [0, :data:`K_MAX`]
of the preset's terms and a frequency multiplier m in [1/:data:`M_SPAN`, :data:`M_SPAN`] (log);
if k m max|D'| of the preset exceeds the limit, k is lowered to meet it (so every case evaluated,
searched or random, satisfies the assumption). A preset without disturbance searches xi(0) only.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ftsmc.core.batch import Progress, format_value, run_batch
from ftsmc.core.bounds import THEOREM2_CONTROLLERS, has_theorem2_bounds, scenario_bounds
from ftsmc.core.laws import one_of
from ftsmc.core.metrics import all_metrics
from ftsmc.core.model import Scenario
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.scenario import ScenarioError, scenario_from_dict, scenario_to_dict
from ftsmc.core.simulate import simulate
from ftsmc.core.sweep import desired_at_zero, sample_errors

__all__ = ["D1_MARGIN", "K_MAX", "MAX_RADIUS", "M_SPAN", "WorstCase", "WorstResult", "case_text", "check_search",
           "d1_limit", "ddot_bound", "run_worst"]

#: Relative margin kept below the largest |D'| the observer can follow.
D1_MARGIN = 1e-3
#: Largest amplitude multiplier of the preset's disturbance terms.
K_MAX = 3.0
#: The frequency multiplier spans [1 / M_SPAN, M_SPAN].
M_SPAN = 10.0
#: Score added per time that never happened within the run (the dwell rule); a diverged run scores it once.
NEVER = 1e6
#: Largest radius R of the initial errors (``worst`` and ``sweep``), the dashboard's limit on an
#: initial state's entries. Beyond it the search space is not the ball any more: at R = 1e160
#: |xi|^2 overflows to inf, every case was scaled onto x0 = (0, 0) and "settled in 0 s"; long
#: before that the laws' powers |x|^psi and the plant's x1^2 x2 leave double precision at t = 0.
MAX_RADIUS = 1e6
#: Seeds are 32-bit, as numpy's generators and the sweep take them.
MAX_SEED = 2**32 - 1


def check_search(radius: float, budget: int, seed: int) -> None:
    """The radius, budget and seed of a worst-case search, or one :class:`ScenarioError` line."""
    if not (0 < radius <= MAX_RADIUS):  # NaN fails both comparisons
        raise ScenarioError(f"--radius: {radius!r}; expected 0 < R <= {MAX_RADIUS:g} (a larger ball of initial "
                            "errors is outside what the double-precision simulation represents)")
    if not 10 <= budget <= 1_000_000:
        raise ScenarioError(f"--budget: {budget}; expected 10 to 1000000 evaluations")
    if not 0 <= seed <= MAX_SEED:
        raise ScenarioError(f"--seed: {seed}; expected 0 <= seed <= {MAX_SEED}")


def d1_limit(sc: Scenario, c: int) -> float:
    """sup D1 of Proposition 1's (27) as tau -> 1: eta0 sqrt(v_d (eta1^2/4 - eps0^2)); 0 if eps0 >= eta1/2."""
    g = sc.gains
    eta0, eta1, eps0, vd = g["eta0"][c], g["eta1"][c], g["eps0"][c], g["vd"][c]
    room = eta1 ** 2 / 4 - eps0 ** 2
    return eta0 * math.sqrt(vd * room) if room > 0 else 0.0


def _terms(d: dict) -> list[list[dict]]:
    return [[dict(t) for t in ch] for ch in (d.get("disturbance") or [])]


def ddot_bound(terms: list[list[dict]], c: int) -> float:
    """An upper bound of |D'(t)| on channel c: sum of |amp| 2 pi f (sin, cos) and |amp| rate (exp)."""
    total = 0.0
    for t in terms[c] if c < len(terms) else []:
        if t["kind"] in ("sin", "cos"):
            total += abs(t["amp"]) * 2 * math.pi * t.get("freq_hz", 0.0)
        elif t["kind"] == "exp":
            total += abs(t["amp"]) * abs(t.get("rate", 0.0))
    return total


@dataclass(frozen=True)
class WorstCase:
    """One evaluated case: xi(0), x(0), the disturbance multipliers, the times and the score."""

    xi0: tuple[float, ...]
    x0: tuple[float, ...]
    k: float
    m: float
    ddot: tuple[float, ...]
    reaching: tuple[float, ...]
    settling: tuple[float, ...]
    status: str
    score: float
    assignments: tuple[str, ...]


@dataclass(frozen=True)
class WorstResult:
    """What :func:`run_worst` found: the search's and the baseline's worst, the bounds, the assumption.

    Attributes
    ----------
    scenario : Scenario
        The preset searched; ``run`` the label of its first run, whose bound is tested.
    radius : float
        R of the ball |xi(0)| <= R searched.
    d1 : tuple of float
        Per channel, the largest |D'| the assumption (27) allows (:func:`d1_limit`).
    bound_reaching, bound_total : tuple of float
        T_r (42) and T (47) per channel.
    search, baseline : WorstCase
        The worst case found by differential evolution and by as many random samples.
    search_cases, baseline_cases : list of WorstCase
        Every case evaluated.

    Examples
    --------
    >>> import ftsmc
    >>> w = ftsmc.run_worst(ftsmc.load("vdp-test1", t_final=1.0), radius=2.0, budget=10)
    >>> w.run, w.radius, [round(t, 3) for t in w.bound_total]
    ('NFNTSMC', 2.0, [1.861])
    >>> w.worst_case.score >= w.search.score
    True
    """

    scenario: Scenario
    run: str
    radius: float
    d1: tuple[float, ...]
    bound_reaching: tuple[float, ...]
    bound_total: tuple[float, ...]
    search: WorstCase
    baseline: WorstCase
    search_cases: list[WorstCase]
    baseline_cases: list[WorstCase]
    elapsed_search: float
    elapsed_baseline: float
    history: list[tuple[int, float]] = field(default_factory=list)
    disturbed: bool = False
    budget: int = 0
    seed: int = 0

    @property
    def worst_case(self) -> WorstCase:
        """The worse of the search's and the baseline's worst cases (the higher score)."""
        return max((self.search, self.baseline), key=lambda c: c.score)

    def case_report(self, case: WorstCase) -> dict[str, Any]:
        """One case: its start, disturbance scales, times, score, and its margins to T_r (42) and T (47)."""
        return {"xi0": case.xi0, "x0": case.x0, "amp_scale": case.k, "freq_scale": case.m,
                "max_abs_ddot": case.ddot, "reaching_time": case.reaching, "settling_time": case.settling,
                "status": case.status, "score": case.score,
                "margin_reaching": [b - r for b, r in zip(self.bound_reaching, case.reaching)],
                "margin_total": [b - s for b, s in zip(self.bound_total, case.settling)]}

    def report(self, out: str | None = None) -> dict[str, Any]:
        """The search against the baseline as the report ``ftsmc worst --json`` prints (docs/tuning.md);
        ``out`` is where the worst case's preset file was written. NaN / inf stand for "never" or
        "none" (``ftsmc.app.summary.to_jsonable`` makes it strict JSON)."""
        why = explain(self, self.worst_case)
        phases = (("search", self.search, self.search_cases, self.elapsed_search),
                  ("baseline", self.baseline, self.baseline_cases, self.elapsed_baseline))
        return {"preset": self.scenario.name, "run": self.run, "radius": self.radius, "budget": self.budget,
                "seed": self.seed, "d1_limit": self.d1, "disturbance_searched": self.disturbed,
                "bound_reaching": self.bound_reaching, "bound_total": self.bound_total,
                **{name: dict(self.case_report(case), evaluations=len(cases), elapsed_s=round(t, 3),
                              over=sum(c.score > 1 for c in cases))
                   for name, case, cases, t in phases},
                "exceeds": bool(why), "why": why, "out": None if out is None else str(out)}


def _decode(z: np.ndarray, dim: int, radius: float, disturbed: bool) -> tuple[np.ndarray, float, float]:
    xi = np.asarray(z[:dim], dtype=float)
    # hypot scales as it goes: |xi|^2 never overflows (np.linalg.norm's does beyond 1e154)
    norm = math.hypot(*xi)
    if norm > radius:
        xi = xi * (radius / norm)
    if not disturbed:
        return xi, 1.0, 1.0
    return xi, float(z[dim]), float(math.exp(z[dim + 1]))


def run_worst(
    sc: Scenario,
    *,
    radius: float = 10.0,
    budget: int = 200,
    seed: int = 0,
    scheduler: Any = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
) -> WorstResult:
    """Search and sample the worst initial state and disturbance of ``sc``'s first run (module docstring).

    Parameters
    ----------
    sc : Scenario
        Its first run's controller must have a Theorem 2 bound.
    radius : float, optional
        R: the initial errors searched satisfy |xi(0)| <= R.
    budget : int, optional
        Simulations for the search, and as many for the random baseline.
    seed : int, optional
        Seeds the search and the samples: the same seed, the same result.
    scheduler : optional
        A Dask scheduler, as for :func:`ftsmc.core.batch.run_batch`.
    progress : callable, optional
        ``progress(done, total)`` in simulations.
    cancel : callable, optional
        Once true, the search stops with ``Cancelled``.

    Returns
    -------
    WorstResult
        Both worst cases, every case evaluated and the bounds they are scored against.

    Raises
    ------
    ScenarioError
        A bad radius, budget or seed, or a first run without a Theorem 2 bound.

    Examples
    --------
    >>> import ftsmc
    >>> w = ftsmc.run_worst(ftsmc.load("vdp-test1", t_final=1.0), radius=2.0, budget=10, seed=1)
    >>> w.seed, w.budget, abs(w.search.xi0[0]) <= 2.0
    (1, 10, True)
    >>> ftsmc.run_worst(ftsmc.load("vdp-test1"), budget=0)
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: ...
    """
    from scipy.optimize import differential_evolution  # noqa: PLC0415
    from scipy.stats import qmc  # noqa: PLC0415

    check_search(radius, budget, seed)
    run = sc.runs[0]
    if not has_theorem2_bounds(run.controller):
        raise ScenarioError(f"{sc.name}: the first run's controller {run.controller} has no Theorem 2 bound; "
                            f"expected {one_of(THEOREM2_CONTROLLERS)}")
    nc, dim = sc.channels, 2 * sc.channels
    base_d = scenario_to_dict(sc)
    terms0 = _terms(base_d)
    dd0 = [ddot_bound(terms0, c) for c in range(nc)]
    d1 = tuple(d1_limit(sc, c) for c in range(nc))
    disturbed = run.observer and any(x > 0 for x in dd0)
    bounds = scenario_bounds(sc, run.controller)
    t_r = tuple(b.reaching for b in bounds)
    t_tot = tuple(b.total for b in bounds)
    xd0 = desired_at_zero(sc)
    lo = [-radius] * dim + ([0.0, -math.log(M_SPAN)] if disturbed else [])
    hi = [radius] * dim + ([K_MAX, math.log(M_SPAN)] if disturbed else [])
    n = len(lo)

    def case_assignments(z: np.ndarray) -> tuple[np.ndarray, float, float, list[float], list[str]]:
        xi, k, m = _decode(z, dim, radius, disturbed)
        x0 = xi + xd0
        out = [f"x0={format_value(list(map(float, x0)))}"]
        ddot = [0.0] * nc
        if disturbed:
            # Keep max |D'| under the observer's limit on every channel (the assumption), lowering k.
            for c in range(nc):
                if dd0[c] > 0 and k * m * dd0[c] > (1 - D1_MARGIN) * d1[c]:
                    k = (1 - D1_MARGIN) * d1[c] / (m * dd0[c])
            terms = [[dict(t, amp=t["amp"] * k, freq_hz=t.get("freq_hz", 0.0) * m, rate=t.get("rate", 0.0) * m)
                      for t in ch] for ch in terms0]
            ddot = [ddot_bound(terms, c) for c in range(nc)]
            out.append(f"disturbance={json.dumps(terms)}")
        return x0, k, m, ddot, out

    def score_batch(zs: list[np.ndarray]) -> list[WorstCase]:
        decoded = [case_assignments(z) for z in zs]
        res = run_batch(sc, [d[4] for d in decoded], runs=[0], scheduler=scheduler, cancel=cancel)
        reach, settle = res.value("reaching_time", 0), res.value("settling_time", 0)
        out = []
        for i, (x0, k, m, ddot, assign) in enumerate(decoded):
            st = res.status[i, 0]
            if st != "ok":
                s = NEVER
            else:
                ratios = [r / t_r[c] for c, r in enumerate(reach[i])] + [r / t_tot[c] for c, r in enumerate(settle[i])]
                finite = [r for r in ratios if math.isfinite(r)]
                # Each "never" outranks any measured time; among equals the largest measured ratio decides.
                s = NEVER * (len(ratios) - len(finite)) + max(finite, default=0.0)
            out.append(WorstCase(tuple(map(float, x0 - xd0)), tuple(map(float, x0)), k, m, tuple(ddot),
                                 tuple(map(float, reach[i])), tuple(map(float, settle[i])), str(st), float(s),
                                 tuple(assign)))
        return out

    pop = int(max(5, min(10 * n, budget // 4)))
    maxiter = budget // pop - 1
    init = qmc.scale(qmc.LatinHypercube(d=n, seed=seed).random(pop), lo, hi)
    cache: dict[tuple[float, ...], WorstCase] = {}
    history: list[tuple[int, float]] = []

    def objective(xs: np.ndarray) -> np.ndarray:
        xs = np.asarray(xs, dtype=float).reshape(n, -1)
        keys = [tuple(map(float, xs[:, j])) for j in range(xs.shape[1])]
        todo = list(dict.fromkeys(k for k in keys if k not in cache))
        if todo:
            for key, case in zip(todo, score_batch([np.array(k) for k in todo])):
                cache[key] = case
            history.append((len(cache), max(c.score for c in cache.values())))
            if progress is not None:
                progress(min(len(cache), budget), 2 * budget)
        return np.array([-cache[k].score for k in keys])

    t0 = time.perf_counter()
    if maxiter >= 0:
        # atol=-1: scipy stops when the energies' spread <= atol + tol |mean|; a population whose
        # candidates all score alike (all never settled) would stop it early, so the budget is always spent.
        differential_evolution(objective, list(zip(lo, hi)), init=init, maxiter=maxiter, polish=False,
                               vectorized=True, updating="deferred", rng=seed, tol=0.0, atol=-1.0)
    elapsed_search = time.perf_counter() - t0
    search_cases = list(cache.values())
    # The baseline: the same number of cases, uniform in the ball (and in (k, log m)).
    rng = np.random.default_rng(seed + 1)
    t0 = time.perf_counter()
    xi = sample_errors(len(search_cases), radius, dim, rng)
    extra = np.column_stack([rng.uniform(0, K_MAX, len(xi)), rng.uniform(-math.log(M_SPAN), math.log(M_SPAN), len(xi))]) \
        if disturbed else np.zeros((len(xi), 0))
    baseline_cases = []
    zs = [np.concatenate([a, b]) for a, b in zip(xi, extra)]
    for i in range(0, len(zs), 64):
        baseline_cases += score_batch(zs[i:i + 64])
        if progress is not None:
            # the search took its cases: the baseline's as many make the total
            progress(len(search_cases) + len(baseline_cases), 2 * len(search_cases))
    elapsed_baseline = time.perf_counter() - t0
    return WorstResult(
        scenario=sc, run=run.label, radius=radius, d1=d1, bound_reaching=t_r, bound_total=t_tot,
        search=max(search_cases, key=lambda c: c.score), baseline=max(baseline_cases, key=lambda c: c.score),
        search_cases=search_cases, baseline_cases=baseline_cases, elapsed_search=elapsed_search,
        elapsed_baseline=elapsed_baseline, history=history, disturbed=disturbed, budget=budget, seed=seed,
    )


def case_scenario(res: WorstResult, case: WorstCase) -> Scenario:
    """The worst case as a preset: the first run only, from the case's x(0) under its disturbance."""
    sc = apply_overrides(res.scenario, list(case.assignments))
    d = scenario_to_dict(sc)
    d["runs"] = [dict(d["runs"][0], label=f"worst of {res.scenario.name}")]
    d["name"] = f"{res.scenario.name}-worst"
    d["title"], d["description"] = case_text(res, case)
    d["notes"] = dict(d.get("notes") or {}, worst=(
        f"ftsmc worst: |xi(0)| <= {res.radius:g}; amplitude x {case.k:.6g}, frequency x {case.m:.6g}; "
        f"max |D'| <= {', '.join(f'{v:.6g}' for v in case.ddot)} < D1 limit {', '.join(f'{v:.6g}' for v in res.d1)}"))
    return scenario_from_dict(d)


def _times(values: tuple[float, ...]) -> str:
    return " / ".join(f"{v:.4g} s" if math.isfinite(v) else "never" for v in values)


def case_text(res: WorstResult, case: WorstCase) -> tuple[str, str]:
    """The title and description of the worst case's preset: that it is the worst case found, for
    which radius, budget and seed, and what it measured against the Theorem 2 bounds."""
    name, where = res.scenario.name, f"|xi(0)| <= {res.radius:g}"
    found = "differential evolution" if case is res.search else "the uniform random baseline"
    if case.status != "ok":
        measured = f"the run {case.status}"
    else:
        measured = f"T_reach = {_times(case.reaching)}, T_settle = {_times(case.settling)}"
    title = f"Worst case of {name} ({res.run}) over {where}: {measured}"
    dist = (f"the disturbance's amplitude x {case.k:.6g} and frequency x {case.m:.6g} (max |D'| <= "
            f"{', '.join(f'{v:.6g}' for v in case.ddot)}, below the observer's limit D1 = "
            f"{', '.join(f'{v:.6g}' for v in res.d1)}, Proposition 1 (27))" if res.disturbed
            else "the preset's disturbance (not searched: no observer or no disturbance)")
    description = (
        f"Written by ftsmc worst: the worst case found for run {res.run} of {name} over initial errors {where}, "
        f"budget {res.budget} cases for the search and as many for the random baseline, seed {res.seed}; found by "
        f"{found}. x(0) = ({', '.join(f'{v:.6g}' for v in case.x0)}), {dist}. Measured: {measured}; Theorem 2 "
        f"bounds T_r (42) = {_times(res.bound_reaching)}, T (47) = {_times(res.bound_total)}; score "
        f"max(T_reach/T_r, T_settle/T) = {case.score:.6g} (above 1: a bound exceeded; {NEVER:g} per time "
        "that never happened). Only this run is kept.")
    return (title if len(title) <= 200 else title[:199] + "…"), description[:10_000]


def explain(res: WorstResult, case: WorstCase) -> list[str]:
    """Why ``case`` exceeds a bound (empty when it does not), from its trace."""
    over = [c for c in range(len(case.reaching)) if not (case.reaching[c] <= res.bound_reaching[c])
            or not (case.settling[c] <= res.bound_total[c])]
    if not over and case.status == "ok":
        return []
    sc = case_scenario(res, case)
    why = []
    from ftsmc.core.metrics import DWELL  # noqa: PLC0415

    short = [c for c in over if sc.t_final - DWELL < max(res.bound_total[c], res.bound_reaching[c])]
    if short:
        why.append(f"the run is too short to measure it: a time counts only if {DWELL:g} s of the run follow it, "
                   f"and t_final - {DWELL:g} = {sc.t_final - DWELL:.3g} s < T = {max(res.bound_total):.3g} s "
                   "(a longer --t-final)")
    tr = simulate(sc, sc.runs[0])
    from ftsmc.core.assumptions import broken  # noqa: PLC0415
    from ftsmc.core.verdict import judge  # noqa: PLC0415

    verdict = judge(sc, tr)  # the one verdict policy: docs/metrics.md
    if not tr.ok:
        why.append(f"the run diverged: {tr.message}")
    for a in broken(list(verdict.checks)):
        why.append(f"assumption broken ({a.name}): {a.text}")
    why += [f"the run contradicts the checks: {x}" for x in verdict.contradictions]
    if not tr.ok:
        return why
    m = all_metrics(tr)
    gct = m.get("gain_condition_time")
    if sc.runs[0].observer and gct is not None:
        for c in over:
            g = float(np.asarray(gct)[c])
            if not math.isfinite(g) or g > min(case.reaching[c], res.bound_reaching[c]):
                why.append(f"channel {c + 1}: the observer had not converged before T* (v > |D'| from "
                           f"{'never' if not math.isfinite(g) else f'{g:.3g} s'}; Theorem 2 needs T* < T_r = "
                           f"{res.bound_reaching[c]:.3g} s)")
    if sc.plant.kind != "vdp" and sc.options.disturbance_input == "torque" and res.disturbed:
        # the circuit's B is 1; every other plant's input d reaches q'' through its B(q) (the arm's M(q)^-1)
        what = "on the arm the torque d enters as D = M(q)^-1 d" if sc.plant.kind == "arm" else \
            f"on the {sc.plant.kind} the input d enters as D = B(q) d"
        why.append(f"{what}, so max |d'| bounds the observer's |D'| only up to B and its change with q: the "
                   "assumption is checked on d, not on D")
    if max(case.ddot + (0.0,)) >= min(res.d1):
        why.append("max |D'| is not below the observer's limit D1 (assumption of Theorem 1 violated)")
    if not why:
        why.append("no assumption found broken: the measured time exceeds the bound as computed")
    return why
