"""The lockstep batch kernel against the single-run kernel: µs per run-step, as alternating pairs.

Run ``python bench/lockstep.py`` (``--quick``: fewer pairs and steps). For each loop (the
circuit's and the arm's NFNTSMC without and with the observer) and each batch size R (16, 64, 256),
R variants of the preset's gains (alpha2, beta2 drawn at random, fixed seed) are simulated

- A: all R together by :func:`ftsmc.core.lockstep.simulate_lockstep`;
- B: one after another by the single-run kernel alone (:func:`ftsmc.core.simulate.step_kernel`,
  every step folded into the metrics as a map needs, one trace row: the kernel's own µs/step);
- C: one after another by :func:`ftsmc.core.simulate.simulate` (what a map ran per cell before:
  the kernel plus each run's trace and fixed costs);

on one thread, in alternating order (A B C, C B A, ...) so that all see the same machine; the
ratios A / B (the kernel's, the headline) and A / C of each round are reported (median and range),
in process CPU time per run-step (the machine is shared: wall time counts other engineers' work).
``--map`` also times a 20x20 gain map of vdp-test1 end to end in wall time (``run_map`` with and
without the lockstep path) and the Explore tab's two passes (``run_map_refined``: when the coarse
map is ready, when the whole). The load averages are printed before and after.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ftsmc.core import batch, load_preset  # noqa: E402
from ftsmc.core.gainmap import parse_axis, run_map, run_map_refined  # noqa: E402
from ftsmc.core.layout import CONTROLLER_IDS, N_SIGNALS  # noqa: E402
from ftsmc.core.lockstep import simulate_lockstep  # noqa: E402
from ftsmc.core.metrics import MetricSettings, limits, new_accumulator  # noqa: E402
from ftsmc.core.overrides import apply_overrides  # noqa: E402
from ftsmc.core.simulate import initial_state, pack, pack_flags, simulate, step_kernel  # noqa: E402

LOOPS = (("vdp-test2", "NFNTSMC"), ("vdp-test2", "NFNTSMC-ADO"), ("arm-test2", "NFNTSMC"),
         ("arm-test2", "NFNTSMC-ADO"))
SIZES = (16, 64, 256)


def svml_state() -> str:
    """What numba says of Intel's SVML here (the vector pow/exp/sin it would use)."""
    from llvmlite import binding as ll
    from numba.core import config

    return (f"numba USING_SVML={config.USING_SVML}, llvmlite built with SVML={ll.config.has_svml}; "
            "pow/exp/sin are scalar libm calls in both kernels")


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def items_for(preset: str, label: str, R: int, steps: int):
    base = load_preset(preset)
    run = [r.label for r in base.runs].index(label)
    base = apply_overrides(base, [f"t_final={steps * base.dt!r}"])
    rng = np.random.default_rng(R)
    scs = [apply_overrides(base, [f"alpha2={float(a)!r}", f"beta2={float(b)!r}"])
           for a, b in zip(rng.uniform(1.0, 5.0, R), rng.uniform(0.5, 5.0, R), strict=True)]
    return [(sc, sc.runs[run], pack(sc)) for sc in scs]


def bare_kernel(sc, run, pk) -> None:
    """One run through the single-run kernel as a map needs it: every step folded, one trace row."""
    nc = sc.channels
    acc, lim = new_accumulator(nc), limits(MetricSettings(), sc.gains, nc, sc.t_final)
    out, tout = np.zeros((N_SIGNALS, 2, nc)), np.zeros(2)
    step_kernel(pk, CONTROLLER_IDS[run.controller], pack_flags(sc, run), initial_state(run, pk), 0, sc.dt,
                sc.n_steps + 1, False, 2 * sc.n_steps + 2, pk.noise, out, tout, 0, acc, lim)


def timers(items) -> dict[str, Callable[[], float]]:
    """A, B and C on ``items``, each returning its CPU µs per run-step."""
    n = sum(sc.n_steps for sc, _, _ in items)

    def timed(work: Callable[[], object]) -> Callable[[], float]:
        def run() -> float:
            t0 = time.process_time()
            work()
            return (time.process_time() - t0) / n * 1e6
        return run

    return {"A": timed(lambda: simulate_lockstep(items)),
            "B": timed(lambda: [bare_kernel(*it) for it in items]),
            "C": timed(lambda: [simulate(*it) for it in items])}


def two_passes(sc, x, y) -> tuple[float, float]:
    """Seconds until the coarse map is ready and until the refined one is."""
    t0 = time.perf_counter()
    first: list[float] = []
    run_map_refined(sc, x, y, on_coarse=lambda _res: first.append(time.perf_counter() - t0))
    return first[0], time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 rounds of >= 200k run-steps")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--map", action="store_true", help="also a 20x20 vdp-test1 map, lockstep and per run")
    args = ap.parse_args(argv)
    pairs = 3 if args.quick else args.pairs
    work = 200_000 if args.quick else 600_000  # run-steps per measurement
    print(f"# {svml_state()}")
    print(f"# load averages before: {load()}")
    print(f"{'loop':26} {'R':>4} {'A lockstep':>10} {'B kernel':>9} {'C simulate':>10} {'A/B':>5} {'range':>10} "
          f"{'A/C':>5}   (CPU µs per run-step)")
    for preset, label in LOOPS:
        for R in SIZES:
            items = items_for(preset, label, R, max(2000 if args.quick else 5000, work // R))
            modes = timers(items)
            simulate_lockstep(items[:2])  # compile or load every kernel before timing
            simulate(*items[0])
            got: dict[str, list[float]] = {k: [] for k in modes}
            for k in range(pairs):
                for m in ("ABC" if k % 2 == 0 else "CBA"):
                    got[m].append(modes[m]())
            ab = [a / b for a, b in zip(got["A"], got["B"], strict=True)]
            ac = [a / c for a, c in zip(got["A"], got["C"], strict=True)]
            med = {m: statistics.median(v) for m, v in got.items()}
            print(f"{preset + ' ' + label:26} {R:4d} {med['A']:10.3f} {med['B']:9.3f} {med['C']:10.3f} "
                  f"{statistics.median(ab):5.2f} {min(ab):4.2f}-{max(ab):4.2f} {statistics.median(ac):5.2f}", flush=True)
    if args.map:
        sc = load_preset("vdp-test1")
        x, y = parse_axis("alpha2=0.5:5:20"), parse_axis("beta2=0.2:6:20:log", "--y")
        run_map(apply_overrides(sc, ["t_final=0.01"]), x, y)  # imports and compiles outside the timing
        keep = batch.LOCKSTEP_MIN
        times: dict[str, list[float]] = {"lockstep": [], "per run": []}
        for k in range(pairs):
            for mode in (("lockstep", "per run") if k % 2 == 0 else ("per run", "lockstep")):
                batch.LOCKSTEP_MIN = keep if mode == "lockstep" else 10**9
                t0 = time.perf_counter()
                run_map(sc, x, y)
                times[mode].append(time.perf_counter() - t0)
        batch.LOCKSTEP_MIN = keep
        ls, pr = statistics.median(times["lockstep"]), statistics.median(times["per run"])
        print(f"vdp-test1 20x20 map, {sc.t_final:g} s per cell, 2 threads: lockstep {ls:.2f} s, per run {pr:.2f} s, "
              f"ratio {ls / pr:.2f}")
        # The Explore tab's drawing: the coarse pass (drawn in full), then the refined map.
        for _ in range(pairs):
            coarse, whole = two_passes(sc, x, y)
            print(f"vdp-test1 20x20 in two passes: coarse map after {coarse:.2f} s, refined after {whole:.2f} s "
                  f"(load {load()})", flush=True)
    print(f"# load averages after: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
