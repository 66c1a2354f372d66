"""ftsmc tune against the kernel's own speed: four gains of vdp-test1, settling time, max |u| <= 300.

Run ``python bench/tune.py`` (``--budget 2000`` is the issue's target: at most 60 s on 2 cores;
``--reps``: repeat and quote medians). The machine is shared, so the figure that means something
is the ratio to the kernel's limit measured in the same run: the kernel's single-run time (median
of a few runs of the preset, through ``ftsmc.core.simulate``) gives the candidates per second the
cores could do at best, ``cores / t_single``; the tuning's candidates per second are set against it.
The load average is printed too.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ftsmc.core import load_preset, simulate  # noqa: E402
from ftsmc.core.tune import parse_constraint, parse_gain, tune  # noqa: E402


def single_run_s(sc, reps: int) -> float:
    run = sc.runs[0]
    simulate(sc, run)  # warm: compile or cache load
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        simulate(sc, run)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=1)
    ap.add_argument("--gains", default="alpha1,beta1,alpha2,beta2")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sc = load_preset("vdp-test1")
    cores = os.cpu_count() or 1
    cons = [parse_constraint("max_abs_u<=300", sc)]
    gains = [parse_gain(g, sc) for g in args.gains.split(",")]
    walls, rates, limits, results = [], [], [], []
    for _ in range(args.reps):
        t1 = single_run_s(sc, 5)
        t0 = time.perf_counter()
        res = tune(sc, "settling_time", constraints=cons, gains=gains, budget=args.budget, seed=args.seed)
        wall = time.perf_counter() - t0
        walls.append(wall)
        rates.append(res.evaluations / wall)
        limits.append(cores / t1)
        results.append(res)
    res = results[-1]
    report = {
        "budget": args.budget, "evaluations": res.evaluations, "population": res.population,
        "generations": res.generations, "feasible": res.feasible, "objective": res.objective,
        "preset_objective": res.preset_objective, "preset_feasible": res.preset_feasible, "worst": res.worst,
        "gains": res.gains, "wall_s_median": round(statistics.median(walls), 2), "walls": [round(w, 2) for w in walls],
        "candidates_per_s_median": round(statistics.median(rates), 2),
        "kernel_limit_candidates_per_s_median": round(statistics.median(limits), 2),
        "ratio_to_kernel_limit": round(statistics.median(rates) / statistics.median(limits), 3),
        "target_wall_s": 60.0, "cores": cores, "loadavg": os.getloadavg(),
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
