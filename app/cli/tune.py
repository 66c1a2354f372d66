"""``ftsmc tune`` (with ``--pareto``) and ``worst``: searches over gains, and over initial states
and disturbances against Theorem 2's bounds."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from ftsmc.core.export import scenario_to_json
from ftsmc.core.files import write_files_atomic, write_text_atomic
from ftsmc.core.model import Scenario
from ftsmc.core.plant_types import plant_type

from ..progress import progress_bar
from ..summary import to_jsonable
from ..text import safe_name
from .common import (
    UsageError,
    _add_scenario_args,
    _add_scheduler_args,
    _dump,
    _fmt,
    _Help,
    _one_line,
    _output_dir,
    _output_path,
    _scenario,
    _scheduler,
    _table,
)


def _tune_inputs(args: argparse.Namespace) -> tuple[Scenario, list[int], list, list | None, list[str]]:
    """The preset, tuned runs, constraints, gain ranges and initial states of ``ftsmc tune``: exit 2 on any error.

    ``--runs LABEL[,LABEL]`` names the tuned runs (default the first); ``--run LABEL``, the older
    spelling, is ``--runs`` with one label."""
    from ftsmc.core.tune import (
        check_budget_seed,
        check_metric,
        parse_constraint,
        parse_gain,
        parse_runs,
        parse_x0s,
    )

    check_budget_seed(args.budget, args.seed)
    if args.run is not None and args.runs is not None:
        raise UsageError("--run and --runs: give one of them (--run LABEL is --runs LABEL)")
    sc = _scenario(args)
    run = parse_runs(args.runs if args.runs is not None else args.run, sc, "--runs" if args.runs is not None else "--run")
    if (args.minimize is None) == (args.pareto is None):
        raise UsageError("tune: give exactly one of --minimize METRIC and --pareto METRIC,METRIC")
    for m in ([args.minimize] if args.minimize is not None else args.pareto.split(",")):
        check_metric(sc, run, m.strip(), "--minimize" if args.minimize is not None else "--pareto")
    constraints = [parse_constraint(c, sc, run) for c in args.subject_to]
    gains = [parse_gain(g, sc) for g in args.gains.split(",")] if args.gains else None
    if gains is not None and len({g.name for g in gains}) != len(gains):
        raise UsageError(f"--gains: {args.gains!r}; a gain is named twice")
    x0s = parse_x0s(args.x0, sc) if args.x0 is not None else []
    return sc, run, constraints, gains, x0s


def cmd_pareto(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.core.tune import metric_header, pareto

    from ..figures import figure_html
    from ..tune import front_csv, front_figure

    out_dir = _output_dir(args.out, "--out (with --pareto)")
    sc, run, constraints, gains, x0s = _tune_inputs(args)
    labels = ", ".join(sc.runs[i].label for i in run)
    # every name this front may write, front0.json ... as far as they exist (an input among them: refused now)
    fronts = sorted(f.name for f in out_dir.glob("front*.json")) if out_dir.is_dir() else []
    _output_dir(args.out, "--out (with --pareto)", [f"front-{safe_name(sc.name)}{ext}" for ext in (".csv", ".html")]
                + [f for f in fronts if f[5:-5].isdigit()])
    metrics = [m.strip() for m in args.pareto.split(",")]
    if len(metrics) != 2 or metrics[0] == metrics[1]:
        raise UsageError(f"--pareto: {args.pareto!r}; expected two different metrics, e.g. settling_time,max_abs_u")
    with _scheduler(args, err) as scheduler, progress_bar(args.budget, "pareto") as bar:
        res = pareto(sc, metrics, constraints=constraints, gains=gains, run=run, x0s=x0s, budget=args.budget,
                     seed=args.seed, scheduler=scheduler, progress=lambda done, total: bar.update(done - bar.n))
    if not res.front:
        err.write("ftsmc: infeasible: no candidate met every constraint (or settled); nothing written\n")
        return 1
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"front-{safe_name(sc.name)}"
    written: dict[str | Path, bytes] = {out_dir / f"{stem}.csv": front_csv(res).encode("utf-8"),  # all or none
               out_dir / f"{stem}.html": figure_html(front_figure(res, sc.name), f"{sc.name}: front").encode("utf-8")}
    for i, p in enumerate(res.front):
        written[out_dir / f"front{i}.json"] = scenario_to_json(p.scenario).encode("utf-8")
    write_files_atomic(written)
    report = res.report(sc.name, out_dir=out_dir, files=[str(out_dir / f"{stem}.csv"), str(out_dir / f"{stem}.html")])
    if args.json:
        _dump(to_jsonable(report), out)
    else:
        out.write(f"{sc.name}, run(s) {labels}: front of worst {metrics[0]} against worst {metrics[1]}; "
                  f"{res.evaluations} candidates in {res.elapsed:.1f} s, {len(res.front)} points\n")
        plant = sc.plant.kind
        out.write(_table(["point"] + [f"{g} (gain)" for g in res.front[0].gains] + [metric_header(m, plant) for m in metrics],
                         [[str(i)] + [_fmt(v) for v in p.gains.values()] + [_fmt(v) for v in p.objectives]
                          for i, p in enumerate(res.front)]) + "\n")
        out.write(f"  preset's gains: {metrics[0]} = {_fmt(res.preset_objectives[0])}, {metrics[1]} = "
                  f"{_fmt(res.preset_objectives[1])}\n")
        out.write(f"wrote {out_dir / stem}.csv, .html and front0.json ... front{len(res.front) - 1}.json\n")
    return 0


def cmd_tune(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.core.tune import metric_unit, tune

    if args.pareto is not None and args.minimize is None:
        return cmd_pareto(args, out, err)
    dest = _output_path(args.out, "--out")
    sc, run, constraints, gains, x0s = _tune_inputs(args)
    with _scheduler(args, err) as scheduler, progress_bar(args.budget, "tune") as bar:
        res = tune(sc, args.minimize, constraints=constraints, gains=gains, run=run, x0s=x0s, budget=args.budget,
                   seed=args.seed, scheduler=scheduler,
                   progress=lambda done, total: bar.update(done - bar.n))
    report = res.report(sc.name, budget=args.budget, seed=args.seed, x0s=x0s, out=str(dest))
    if res.feasible:
        assert res.scenario is not None  # a feasible result carries its tuned scenario
        write_text_atomic(dest, scenario_to_json(res.scenario))
    if args.json:
        _dump(to_jsonable(report), out)
    else:
        unit = metric_unit(args.minimize, sc.plant.kind)
        out.write(f"{sc.name}, run(s) {report['run']}: minimize worst {args.minimize} ({unit})"
                  f"{' subject to ' + ', '.join(report['subject_to']) if constraints else ''}; "
                  f"{res.evaluations} candidates x {max(1, len(x0s))} state(s) in {res.elapsed:.1f} s "
                  f"({report['evaluations_per_s']:g} candidates/s, {res.scheduler})\n")
        out.write(f"  preset's gains: {args.minimize} = {_fmt(res.preset_objective)} {unit}"
                  f"{'' if res.preset_feasible else ' (infeasible)'}\n")
        if res.feasible:
            out.write(f"  tuned: {args.minimize} = {_fmt(res.objective)} {unit}"
                      + "".join(f"; {c.text()}: {_fmt(res.worst[c.text()])} {metric_unit(c.metric, sc.plant.kind)}"
                                for c in constraints) + "\n")
            out.write("  gains: " + ", ".join(f"{k}={v!r}" for k, v in res.gains.items()) + "\n")
            out.write(f"wrote {dest}: the tuned run(s) {report['run']} only (ftsmc run {dest} reproduces these "
                      "numbers)\n")
    if not res.feasible:
        err.write(f"ftsmc: {_one_line(res.message)}; nothing written\n")
        return 1
    return 0



def _state_words(sc: Any) -> str:
    """The initial state's coordinates with units, for a table header ("q rad, dq rad/s" on the arm)."""
    t = plant_type(sc.plant.kind)
    q = "q" if t.channels > 1 else t.coordinates[0]
    return f"{q} {t.position_unit}, d{q} {t.velocity_unit}".replace(" ,", ",").strip()


def cmd_worst(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.core.worst import case_scenario, check_search, run_worst

    check_search(args.radius, args.budget, args.seed)
    sc = _scenario(args)
    dest = _output_path(args.out or f"worst-{safe_name(sc.name)}.json", "--out")
    with _scheduler(args, err) as scheduler, progress_bar(2 * args.budget, "worst") as bar:
        res = run_worst(sc, radius=args.radius, budget=args.budget, seed=args.seed, scheduler=scheduler,
                        progress=lambda done, total: bar.update(done - bar.n))
    write_text_atomic(dest, scenario_to_json(case_scenario(res, res.worst_case)))
    report = res.report(str(dest))
    why = report["why"]
    if args.json:
        _dump(to_jsonable(report), out)
        return 0
    out.write(f"{sc.name}, run {res.run}: worst case over |xi(0)| <= {args.radius:g}"
              + (f" and disturbances with max |D'| < D1 = {_fmt(list(res.d1))} (Proposition 1, (27) as tau -> 1)"
                 if res.disturbed else " (disturbance not searched: no observer or no disturbance)") + "\n")
    out.write(f"  Theorem 2: T_r (42) = {_fmt(list(res.bound_reaching))} s, T (47) = {_fmt(list(res.bound_total))} s\n")
    def never(xs: Sequence[float]) -> str:
        return " / ".join("never" if not math.isfinite(v) else f"{v:.4g}" for v in xs)

    rows = []
    for name, case, n, t in (("search (DE)", res.search, len(res.search_cases), res.elapsed_search),
                             ("uniform random", res.baseline, len(res.baseline_cases), res.elapsed_baseline)):
        if case.status != "ok":
            rows.append([name, str(n), f"{t:.1f}", case.status, case.status, "-", "-", _fmt(list(case.x0)),
                         f"{case.k:.3g} / {case.m:.3g}" if res.disturbed else "-"])
            continue
        rows.append([name, str(n), f"{t:.1f}", never(case.reaching), never(case.settling),
                     never([b - r for b, r in zip(res.bound_reaching, case.reaching)]),
                     never([b - s for b, s in zip(res.bound_total, case.settling)]),
                     _fmt(list(case.x0)), f"{case.k:.3g} / {case.m:.3g}" if res.disturbed else "-"])
    state = "x1, x2" if sc.plant.kind == "vdp" else _state_words(sc)
    out.write(_table(["method", "cases run", "wall time (s)", "T_reach (s)", "T_settle (s)", "T_r - T_reach (s)",
                      "T - T_settle (s)", f"x(0) ({state})", "amplitude / frequency (x preset)"], rows) + "\n")
    out.write(f"  cases over a bound or never (search / random): {report['search']['over']} / {report['baseline']['over']}\n")
    out.write(("  exceeds a bound: " + "; ".join(why)) if why else "  no case exceeded T_r or T")
    out.write(f"\nwrote {dest} (the worst case as a preset)\n")
    return 0


_TUNE_HELP = """\
The objective and every constraint hold for the worst initial state and channel (max for the
objective and NAME<=VALUE, min for NAME>=VALUE). A candidate that diverged, was refused by the
validator or never settled is infeasible. Metrics: the columns of 'ftsmc map' (METRIC_NAMES).
Exit 1 with "infeasible" and nothing written when no candidate meets every constraint.

examples:
  ftsmc tune vdp-test1 --minimize settling_time --subject-to 'max_abs_u<=300' --budget 2000 --out tuned.json
  ftsmc tune arm-test1 --t-final 3 --minimize settling_time --gains 'alpha2,beta2,psi2=1.1:3' \\
    --x0 '2,1,0,0; -1,2,0,0' --out arm.json
"""


_WORST_HELP = """\
Differential evolution over xi(0) (|xi(0)| <= R) and, for a run with the observer, the disturbance's
amplitude and frequency multipliers, kept inside Theorem 1's assumption: max |D'| < D1 =
eta0 sqrt(v_d (eta1^2/4 - eps0^2)) (Proposition 1, (27), tau -> 1). Score: max(T_reach/T_r,
T_settle/T). The same number of uniform random cases is the baseline. See docs/tuning.md.

examples:
  ftsmc worst vdp-test3 --radius 10 --budget 200
  ftsmc worst vdp-test3 --radius 1000 --budget 2000 --dt 1e-5 --out worst.json
"""


def add_parsers(sub: Any) -> None:
    """Register ``tune``, ``worst`` with their handlers."""
    q = sub.add_parser("tune", help="tune gains: minimize a metric subject to constraints (differential evolution)",
                       epilog=_TUNE_HELP, formatter_class=_Help)
    _add_scenario_args(q)
    q.add_argument("--minimize", metavar="METRIC", help="the metric to minimize (worst case)")
    q.add_argument("--pareto", metavar="METRIC,METRIC",
                   help="instead of --minimize: the front of two metrics (NSGA-II, needs ftsmc[tune]); --out is then a directory")
    q.add_argument("--subject-to", action="append", default=[], metavar="NAME<=VALUE",
                   help="a constraint NAME<=VALUE or NAME>=VALUE on the worst case; repeatable")
    q.add_argument("--gains", metavar="NAME[=LO:HI][,...]",
                   help="the gains to search (default alpha1,beta1,alpha2,beta2)")
    q.add_argument("--runs", metavar="LABEL[,LABEL]",
                   help="the runs tuned, the worst of them counts; the file holds only them (default: the first)")
    q.add_argument("--run", metavar="LABEL", help="one run to tune: the same as --runs LABEL")
    q.add_argument("--x0", metavar="'STATE; STATE'", help="initial states to hold for, e.g. '2,-1; 5,0'")
    q.add_argument("--budget", type=int, default=500, help="most candidates to simulate (default 500)")
    q.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    q.add_argument("--out", required=True, metavar="FILE.json|DIR", help="the tuned preset file (--pareto: a directory)")
    q.add_argument("--json", action="store_true", help="print the report as JSON")
    _add_scheduler_args(q)
    q.set_defaults(func=cmd_tune)

    q = sub.add_parser("worst", help="search the worst initial state and disturbance against Theorem 2's bounds",
                       epilog=_WORST_HELP, formatter_class=_Help)
    _add_scenario_args(q)
    q.add_argument("--radius", type=float, default=10.0, help="largest |xi(0)| (default 10)")
    q.add_argument("--budget", type=int, default=200, help="cases for the search, and again for the baseline (default 200)")
    q.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    q.add_argument("--out", metavar="FILE.json", help="the worst case as a preset (default worst-NAME.json)")
    q.add_argument("--json", action="store_true", help="print the report as JSON")
    _add_scheduler_args(q)
    q.set_defaults(func=cmd_worst)
