"""``ftsmc presets``, ``schema``, ``run``, ``bounds`` and ``figures``: one scenario's runs, its
Theorem 2 bounds, and the paper's figures."""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, TextIO

from ftsmc.core.bounds import scenario_bounds
from ftsmc.core.export import encode_traces, scenario_to_json, trace_format
from ftsmc.core.files import is_stdout, same_output, write_text_atomic
from ftsmc.core.metrics import DWELL, F_CUT, S_TOL
from ftsmc.core.overrides import OVERRIDE_HELP
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.simulate import simulate_all

from ..progress import progress_bar, stepper
from ..summary import METRIC_DEFINITIONS, bounds_report, run_summary
from .common import (
    UsageError,
    _add_scenario_args,
    _dump,
    _fmt,
    _Help,
    _one_line,
    _output_dir,
    _output_path,
    _scenario,
    _table,
    _time,
    _write_output,
    add_plugin_arg,
)


def cmd_presets(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    items: list[dict[str, Any]] = [{"name": n, "figures": list(sc.figures), "title": sc.title}
             for n, sc in ((n, load_preset(n)) for n in preset_names())]
    if args.json:
        _dump(items, out)
    else:
        out.write(_table(["preset (name for PRESET)", "paper figures", "title"],
                         [[i["name"], ",".join(map(str, i["figures"])) or "-", i["title"]] for i in items]) + "\n")
    return 0


def cmd_schema(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.core.scenario import scenario_json_schema

    _dump(scenario_json_schema(), out)
    return 0


def cmd_run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    to_stdout = [flag for flag, v in (("--out", args.out), ("--save-preset", args.save_preset)) if v and is_stdout(v)]
    if len(to_stdout) > 1 or (to_stdout and args.json):
        raise UsageError(f"{' and '.join(to_stdout + ['--json'] * args.json)}: only one output can go to standard output")
    if args.out:
        trace_format(_output_path(args.out, "--out"))
    if args.save_preset:
        _output_path(args.save_preset, "--save-preset")
    if args.out and args.save_preset and same_output(args.out, args.save_preset):
        raise UsageError(f"--out and --save-preset: {args.out} and {args.save_preset} are the same file; "
                         "the traces would replace the preset: expected two files")
    sc = _scenario(args)
    if args.save_preset:
        _write_output(args.save_preset, scenario_to_json(sc).encode("utf-8"), out)
    traces = simulate_all(sc)
    if args.out:
        _write_output(args.out, encode_traces(traces, trace_format(args.out)), out)
    if to_stdout:
        out = err  # the data went to standard output; the summary goes beside it
    runs = [run_summary(sc, tr) for tr in traces]
    if args.json:
        _dump({"preset": sc.name, "definitions": METRIC_DEFINITIONS, "runs": runs}, out)
    else:
        out.write(f"{sc.name}: {sc.title}\n  dt = {sc.dt:g} s, t_final = {sc.t_final:g} s, "
                  f"{sc.channels} channel(s); per-channel values are joined by ' / '\n\n")
        from ftsmc.core.tune import metric_unit

        unit = lambda metric: metric_unit(metric, sc.plant.kind)  # noqa: E731
        header = ["run", "controller", "ADO", "T_reach (s)", "T_settle (s)", "T_r bound (s)", "T bound (s)",
                  "Theorem 2", f"IAE ({unit('iae')})", f"chattering ({unit('chattering')} RMS)",
                  f"max|u| ({unit('max_abs_u')})", f"D_hat RMSE ({unit('observer_rmse')})"]
        rows = []
        for r in runs:
            m, v = r["metrics"], r["verdict"]
            # A bound that promises nothing for this run is marked, and the lines under the table say why.
            mark = "*" if v["status"] == "no verdict" else ""
            bounds = [_fmt(m["bound_reaching"], none="n/a") + mark, _fmt(m["bound_total"], none="n/a") + mark]
            if r["status"] != "ok":  # never scored: the message on stderr says when and why
                rows.append([r["label"], r["controller"], "yes" if r["observer"] else "no", "diverged", "-",
                             *bounds, "no verdict", "-", "-", "-", "-"])
                continue
            rows.append([r["label"], r["controller"], "yes" if r["observer"] else "no",
                         _time(m["reaching_time"], m["reaching_last_entry"]),
                         _time(m["settling_time"], m["settling_last_entry"]), *bounds, _verdict_cell(v),
                         _fmt(m["iae"]), _fmt(m["chattering"]), _fmt(m["max_abs_u"]), _fmt(m["observer_rmse"])])
        out.write(_table(header, rows) + "\n")
        out.write(f"\nT_reach: |s| <= {S_TOL:g} from then on; T_settle: inside R of Theorem 2 from then on (s);\n"
                  f"a time counts only if at least {DWELL:g} s of the run follow it, else never (the last entry, "
                  "if any, in brackets).\n"
                  f"chattering: RMS of u above {F_CUT:g} Hz over the second half of the run. "
                  "Every metric from every integration step.\n")
        out.write(_assumption_lines(runs))
    failed = [tr.message for tr in traces if not tr.ok]
    for msg in failed:
        err.write(f"ftsmc: {_one_line(msg)}\n")
    return 1 if failed else 0


def _verdict_cell(v: dict[str, Any]) -> str:
    """The "Theorem 2" column: the run's verdict (docs/metrics.md), naming the bound that failed."""
    if v["status"] != "applies":
        return v["status"]
    names = (("T_r", "reaching"), ("T", "settling"))
    failed = [name for name, key in names if v[key] == "fail"]
    if failed:
        return "fail (" + ", ".join(failed) + ")"
    short = [name for name, key in names if v[key] == "no verdict"]  # the run ends too soon to show it
    passed = [name for name, key in names if v[key] == "pass"]
    if short:
        return (f"pass ({', '.join(passed)}); " if passed else "") + f"{', '.join(short)}: run too short"
    return "pass"


def _assumption_lines(runs: list[dict[str, Any]]) -> str:
    """Why a run has no verdict (the * of its bound columns), and the checks that held."""
    lines = []
    for r in runs:
        bad = [f"{a['name']}: {a['text']}" for a in r["assumptions"] if not a["held"]]
        bad += r["verdict"]["contradictions"]
        good = [a["text"] for a in r["assumptions"] if a["held"]]
        if bad and r["verdict"]["status"] == "n/a":  # no bound to void: say so rather than "no verdict"
            lines.append(f"  [{r['label']}] n/a: {r['verdict']['reason']}; of its premises these did not hold: "
                         + "; ".join(bad))
        elif bad:
            lines.append(f"  * [{r['label']}] no verdict: Theorem 2's premises did not hold, so the bounds promise "
                         f"nothing for this run: " + "; ".join(bad))
        elif r["verdict"]["status"] == "applies" and "no verdict" in (r["verdict"]["reaching"],
                                                                         r["verdict"]["settling"]):
            lines.append(f"  [{r['label']}] no verdict on a bound the run is too short to show "
                         f"(a time counts only with {DWELL:g} s of the run after it)")
        for text in good:
            lines.append(f"  [{r['label']}] {text}")
    return ("\n" + "\n".join(lines) + "\n") if lines else ""


def cmd_bounds(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    sc = _scenario(args)
    report = bounds_report(sc)
    if args.json:
        _dump(report, out)
        return 0
    other_key = next((k for k in ("as_printed", "derived") if k in report), None)
    form = "printed" if sc.options.bounds_as_printed else "derived"
    header = ["bound (equation)", f"{form} (s)"] + ([f"{other_key.replace('_', ' ')} (s)"] if other_key else [])
    rows = []
    for key, name in (("bound_reaching", "T_r (42) reaching"), ("bound_sliding", "T_s (45) sliding"),
                      ("bound_total", "T (47) total")):
        rows.append([name, f"{report[key]:.3f}"] + ([f"{report[other_key][key]:.3f}"] if other_key else []))
    reach = "beta2 sig(s)^phi2, Lemma 2" if sc.options.reaching_as_printed else "(37)"
    out.write(f"{sc.name}: Theorem 2 bounds for NFNTSMC (reaching law {reach})\n")
    out.write(_table(header, rows) + "\n")
    per = scenario_bounds(sc)
    if sc.channels > 1 and len(set(per)) > 1:
        for c, b in enumerate(per):
            out.write(f"  joint {c + 1}: T_r {b.reaching:.3f} s  T_s {b.sliding:.3f} s  T {b.total:.3f} s\n")
        out.write("  (the table shows the largest value over the joints)\n")
    if other_key:
        out.write("alpha != beta: the printed log term ln(1 + alpha/beta)/(beta (1 - phi)) differs from the "
                  "derived ln(1 + alpha/beta)/(alpha (1 - phi)).\n")
    return 0


def _figure_numbers(only: str | None) -> list[int]:
    from ..figures import FIGURE_NUMBERS

    if only is None:
        return list(FIGURE_NUMBERS)
    try:
        nums = [int(part) for part in only.split(",")]
    except ValueError:
        raise UsageError(f"--only: {only!r}; expected a figure number 1-19 or a comma list such as 3,17") from None
    bad = [n for n in nums if n not in FIGURE_NUMBERS]
    if bad:
        raise UsageError(f"--only: figure {bad[0]} does not exist; expected 1-19")
    return nums


def cmd_figures(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from .. import figures as F

    nums = _figure_numbers(args.only)
    if args.t_final is not None and not (math.isfinite(args.t_final) and args.t_final > 0):
        raise UsageError(f"--t-final: {args.t_final}; expected a finite time > 0")
    out_dir = _output_dir(args.out, "--out", [f"{F.file_stem(n)}{ext}" for n in nums
                                             for ext in (".html",) + (() if args.no_png else (".png",))])
    out_dir.mkdir(parents=True, exist_ok=True)
    data = F.FigureData(t_final=args.t_final)
    backend = None if args.no_png else F.png_backend()
    if not args.no_png and backend is None:
        err.write("ftsmc: note: no PNG renderer (kaleido or a Chromium); writing HTML only\n")
    built = []
    with progress_bar(len(nums), "figures") as bar:
        for n in nums:
            try:
                fig = F.build_figure(n, data)
            except F.FigureError as exc:
                err.write(f"ftsmc: figure {n}: {exc}\n")
                return 1
            html_path = out_dir / f"{F.file_stem(n)}.html"
            write_text_atomic(html_path, F.figure_html(fig, F.title(n)))
            built.append((n, fig, html_path))
            bar.update(1)
    failures = []
    if backend is not None:
        def png(item: tuple[int, Any, Path]) -> str | None:
            n, fig, html_path = item
            try:
                F.render_png(fig, html_path, html_path.with_suffix(".png"))
            except (RuntimeError, OSError) as exc:
                return f"figure {n}: {exc}"
            finally:
                step()
            return None

        # Each Chromium mostly waits on its own start-up; two at a time keep both cores busy.
        with progress_bar(len(built), f"PNG ({backend})") as bar, ThreadPoolExecutor(max_workers=2) as pool:
            step = stepper(bar)
            failures = [f for f in pool.map(png, built) if f]
    for f in failures:
        err.write(f"ftsmc: PNG failed for {f}\n")
    kinds = "HTML" + (" + PNG" if backend is not None else "")
    out.write(f"wrote {len(built)} figure(s) ({kinds}) to {out_dir}\n")
    return 1 if failures else 0


_RUN_HELP = f"""\
--json prints {{"preset": NAME, "definitions": {{...}}, "runs": [{{"label", "controller", "observer", "x0",
"status", "message", "metrics", "assumptions", "theorem2_applies", "verdict"}}]}}
(NAME: the preset's name, or the "name" field of a preset file).
Every run carries "status" ("ok" or "diverged") and "message" (why it stopped; "" if ok).
metrics holds per-channel lists (reaching_time, settling_time, iae, ise, control_energy,
chattering, observer_rmse, gain_condition_time, max_abs_u, reaching_last_entry,
settling_last_entry), all computed from every integration step. The JSON is strict (no NaN or
Infinity): null stands for "never" (the signal does not enter and stay, or fewer than the dwell's
seconds of the run follow the entry), for observer_rmse / gain_condition_time of a run without the
observer, and for every measured metric of a diverged run (never scored). "definitions" states
each rule and threshold. The numbers
bound_reaching (42), bound_sliding (45), bound_total (47) of Theorem 2 for that run's controller
(FNTSMC / NTSMC: the same argument with Lemma 2 / Lemma 1; null for the classical SMC baseline
and super-twisting, which no fixed-time bound covers); each bound is the largest over the joints where they differ.
assumptions lists the checks of Theorem 2's premises (the real loop's loop.*: saturation, rate
limit, lag, delay, sensors; every sampled part at Ts: reaching law, observer, adaptive law;
Assumption 1 against a jump of the plant; the observer cancelling D), each {{"name", "held",
"text"}} (e.g. "u saturated for 0.31 s"). verdict is {{"status", "reason", "contradictions",
"reaching", "settling"}}: status "applies", "no verdict" (a check failed, the run diverged, or
what it measured contradicts the checks: reason says which, in one line) or "n/a" (no bound for
the law); reaching / settling are "pass", "fail", "no verdict" (also: the run is too short to show
a time within the bound) or "n/a". theorem2_applies is status == "applies". The one policy is in
docs/metrics.md ("The verdict"); the table's "Theorem 2" column shows it, and a * marks the
bounds of a run they promise nothing for.

--out PATH writes every run's signals: .csv (one file, a run column, columns x1_1, x1_2, ...),
.npz or .json, by extension. --save-preset FILE writes the effective scenario (after --dt,
--t-final and --set) as a preset file that reproduces the same results.

{OVERRIDE_HELP}

examples:
  ftsmc run vdp-test1 --json
  ftsmc run arm-test2 --set alpha4=7,1 --set options.noise_std=0.01 --out arm.csv
  ftsmc run vdp-test3 --set x0=10,-5 --t-final 3 --save-preset my.json
  ftsmc run vdp-test2 --add smc,smc_bl --set smc_k=5 --set smc_eps=0.05
"""


_BOUNDS_HELP = f"""\
T_r (42), T_s (45) and T = T_r + T_s (47) of Theorem 2 for the scenario's gains (NFNTSMC). With
alpha != beta the printed log term of (42)/(45) differs from the derived one: both are shown
(--json adds "as_printed" only then; "derived" when options.bounds_as_printed=true).
options.reaching_as_printed=true uses Lemma 2 for the reaching phase (the printed (53)).

{OVERRIDE_HELP}
"""


def add_parsers(sub: Any) -> None:
    """Register ``presets``, ``schema``, ``run``, ``bounds``, ``figures`` with their handlers."""
    q = sub.add_parser("presets", help="list the presets: name, figures, title")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=cmd_presets)

    q = sub.add_parser("schema", help="print the JSON Schema of a preset file (for editors)",
                   description="Print the JSON Schema (2020-12) of a preset file, from the same declaration "
                               "that validates presets. Point an editor at it to check and complete files, "
                               "e.g. add \"$schema\": \"./ftsmc-preset.schema.json\" after "
                               "'ftsmc schema > ftsmc-preset.schema.json'. With --plugin, the plug-ins' plants too.")
    add_plugin_arg(q)
    q.set_defaults(func=cmd_schema)

    q = sub.add_parser("run", help="run a scenario and print its metrics", epilog=_RUN_HELP, formatter_class=_Help)
    _add_scenario_args(q)
    q.add_argument("--add", metavar="CTRL[,CTRL...]",
                   help="add runs of these controllers (e.g. the classical baseline smc,smc_bl, or sta) from each initial state")
    q.add_argument("--out", metavar="PATH", help="write the traces (.csv, .npz or .json)")
    q.add_argument("--json", action="store_true", help="print the metrics as JSON")
    q.add_argument("--save-preset", metavar="FILE", help="write the effective scenario as a preset file")
    q.set_defaults(func=cmd_run)

    q = sub.add_parser("bounds", help="Theorem 2 time bounds T_r (42), T_s (45), T (47)", epilog=_BOUNDS_HELP,
                       formatter_class=_Help)
    _add_scenario_args(q, timing=False)
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=cmd_bounds)

    q = sub.add_parser("figures", help="regenerate the paper's Figures 1-19 (HTML, and PNG where possible)")
    q.add_argument("--out", default="figures", metavar="DIR", help="output directory (default: figures)")
    q.add_argument("--only", metavar="N[,N...]", help="only these figure numbers")
    q.add_argument("--t-final", type=float, help="shorten every preset's horizon (quick looks)")
    q.add_argument("--no-png", action="store_true", help="HTML only")
    add_plugin_arg(q)
    q.set_defaults(func=cmd_figures)
