"""What metrics from every step cost: ``simulate`` against the bare kernel call it wraps.

Run ``python bench/metrics.py``. "before": one ``run_kernel`` call that records every stride-th
step straight into the trace (what ``simulate`` did until the metrics were folded from every
step). "after": ``ftsmc.core.simulate.simulate``, which runs the kernel in chunks of
``METRIC_CHUNK`` steps at stride 1, folds each chunk into the streaming accumulators of
``ftsmc.core.metrics.fold`` and thins it into the trace. Loops: the NFNTSMC-ADO runs of vdp-test2
and arm-test2 (10 s at dt = 1e-4), at the CLI's default max_samples (20 000) and the dashboard's
(4 000). Median of ``--reps`` alternating pairs; µs/step = time / n_steps. Compare the ratio, not
the absolute numbers: the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ftsmc.core import load_preset, simulate  # noqa: E402
from ftsmc.core.layout import CONTROLLER_IDS, N_SIGNALS  # noqa: E402
from ftsmc.core.scenario import Run, Scenario  # noqa: E402
from ftsmc.core.simulate import initial_state, pack, pack_flags, step_kernel  # noqa: E402


def bare_kernel(sc: Scenario, run: Run, pk) -> None:
    """The pre-metrics path: one kernel call, thinning inside the kernel, no metrics."""
    nc = sc.channels
    n_rows = sc.n_steps // pk.stride + 2
    out = np.zeros((n_rows, N_SIGNALS, nc))
    tout = np.zeros(n_rows)
    step_kernel(pk, CONTROLLER_IDS[run.controller], pack_flags(sc, run), initial_state(run, pk), 0, sc.dt,
                sc.n_steps + 1, False, pk.stride, pk.noise, out, tout)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--chunks", default="", help="also time simulate at these METRIC_CHUNK sizes, e.g. 512,2048,8192")
    args = ap.parse_args(argv)
    print(f"ftsmc metrics cost: {os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f}; "
          f"median of {args.reps} alternating pairs of 10 s runs at dt = 1e-4")
    print(f"{'loop':<12}{'max_samples':>12}{'before':>10}{'after':>10}{'after/before':>14}")
    print(f"{'':<12}{'':>12}{'µs/step':>10}{'µs/step':>10}")
    for name in ("vdp-test2", "arm-test2"):
        for kept in (20_000, 4_000):
            sc = load_preset(name)
            sc = replace(sc, options=replace(sc.options, max_samples=kept))
            run = next(r for r in sc.runs if r.controller == "nfntsmc" and r.observer)
            pk = pack(sc)
            bare_kernel(sc, run, pk)
            simulate(sc, run, pk)  # warm both
            before, after = [], []
            for _ in range(args.reps):
                t0 = time.perf_counter()
                bare_kernel(sc, run, pk)
                before.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                simulate(sc, run, pk)
                after.append(time.perf_counter() - t0)
            b, a = (statistics.median(x) / sc.n_steps * 1e6 for x in (before, after))
            print(f"{name:<12}{kept:>12}{b:>10.3f}{a:>10.3f}{a / b:>14.2f}")
    if args.chunks:
        import importlib

        S = importlib.import_module("ftsmc.core.simulate")  # the module (ftsmc.core.simulate is also a function)

        sizes = [int(x) for x in args.chunks.split(",")]
        print(f"\nsimulate at METRIC_CHUNK = {', '.join(map(str, sizes))}: µs/step (median of {args.reps} rounds)")
        default = S.METRIC_CHUNK
        for name in ("vdp-test2", "arm-test2"):
            sc = load_preset(name)
            run = next(r for r in sc.runs if r.controller == "nfntsmc" and r.observer)
            pk = pack(sc)
            times: dict[int, list[float]] = {n: [] for n in sizes}
            try:
                for _ in range(args.reps):
                    for n in sizes:
                        S.METRIC_CHUNK = n
                        t0 = time.perf_counter()
                        simulate(sc, run, pk)
                        times[n].append(time.perf_counter() - t0)
            finally:
                S.METRIC_CHUNK = default
            print(f"  {name:<10}" + "".join(f"{n:>7}: {statistics.median(times[n]) / sc.n_steps * 1e6:.3f}" for n in sizes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
