"""Plug-ins: compile time, cached start, and µs/step against the built-in kernel.

Run ``python bench/plugin.py``. Three measurements:

1. A cold compile of each plug-in's kernel (plants: the pendulum of examples/plugins, the Van der
   Pol circuit written as a plug-in in tests/support/plugins; laws: the generalized super-twisting
   of examples/plugins, super-twisting written as a plug-in) in a fresh Python with an empty numba
   cache of its own (the built-in kernel's compile is in that process too, first, and timed apart);
   then the same in a second fresh Python on that cache (the cached start).
2. µs/step of vdp-test2's NFNTSMC-ADO run on the built-in circuit against the same scenario on the
   plug-in circuit, and of its STA run under the built-in law against the plug-in STA, as
   alternating pairs in one process (the host's speed drifts): the median of the per-pair ratios.

Targets (the issue "your own plant and your own law"): a plug-in compiles in at most 20 s on
2 cores and is cached across processes; the circuit as a plug-in within 1.5x of the built-in.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PLUGINS = {"pendulum": ROOT / "examples" / "plugins" / "pendulum.py",
           "vdp_affine": ROOT / "tests" / "support" / "plugins" / "vdp_affine.py",
           "gsta": ROOT / "examples" / "plugins" / "gsta.py",
           "sta_clone": ROOT / "tests" / "support" / "plugins" / "sta_clone.py"}

#: What the fresh Python runs: the built-in kernel's warm-up, then one short run of the plug-in plant.
_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from ftsmc.core.dask import warm_scenarios
from ftsmc.core.simulate import simulate_all
for sc in warm_scenarios():
    simulate_all(sc)
t1 = time.perf_counter()
import ftsmc
from ftsmc.core.plugins import load_plugin
loaded = load_plugin(sys.argv[1])
t2 = time.perf_counter()
for sc in warm_scenarios():
    if sc.plant.kind in loaded.kinds:
        simulate_all(sc)
for name in loaded.laws:  # a law's kernel: one per law, for both built-in plants
    simulate_all(ftsmc.load("vdp-test2", f"controller={name}", t_final=0.01))
t3 = time.perf_counter()
print(json.dumps({"builtin": t1 - t0, "load": t2 - t1, "plugin": t3 - t2}))
"""


def child(path: Path, cache: str) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path)], env=env, capture_output=True, text=True,
                         check=True, timeout=900)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _timed(pairs: int, a, b, run_a, run_b) -> list[tuple[float, float]]:
    from ftsmc.core.simulate import pack, simulate

    for s, r in ((a, run_a), (b, run_b)):
        simulate(replace(s, t_final=0.01), r)  # compile or load
    out = []
    for _ in range(pairs):
        row = []
        for s, r in ((a, run_a), (b, run_b)):
            pk = pack(s)
            t0 = time.perf_counter()
            simulate(s, r, pk)
            row.append((time.perf_counter() - t0) / s.n_steps * 1e6)
        out.append((row[0], row[1]))
    return out


def steps(pairs: int) -> list[tuple[float, float]]:
    """The built-in circuit against the circuit as a plug-in plant."""
    import ftsmc
    from ftsmc.core.plugins import load_plugin
    from ftsmc.core.scenario import scenario_from_dict

    load_plugin(PLUGINS["vdp_affine"])
    sc = replace(ftsmc.load("vdp-test2"), t_final=10.0)
    d = sc.to_dict()
    d["plant"] = {"kind": "vdp_affine", "params": d["plant"]["params"]}
    plug = scenario_from_dict(d)
    run = next(r for r in sc.runs if r.observer)
    return _timed(pairs, sc, plug, run, run)


def law_steps(pairs: int) -> list[tuple[float, float]]:
    """The built-in super-twisting law against super-twisting as a plug-in law."""
    import ftsmc
    from ftsmc.core.plugins import load_plugin

    load_plugin(PLUGINS["sta_clone"])
    sc = ftsmc.load("vdp-test2", "controller=sta", "observer=false", t_final=10.0)
    plug = ftsmc.load("vdp-test2", "controller=sta_clone", "observer=false", t_final=10.0)
    return _timed(pairs, sc, plug, sc.runs[0], plug.runs[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=7, help="alternating built-in / plug-in pairs of a 10 s run")
    args = ap.parse_args(argv)
    print(f"ftsmc plug-in benchmark: {os.cpu_count()} cpus, load average {os.getloadavg()[0]:.2f}")
    for kind, path in PLUGINS.items():
        with tempfile.TemporaryDirectory(prefix="ftsmc-numba-") as cache:
            cold = child(path, cache)
            warm = child(path, cache)
        print(f"  {kind:<11} cold: built-in kernel {cold['builtin']:6.1f} s, plug-in import {cold['load']:5.2f} s, "
              f"plug-in kernel {cold['plugin']:6.1f} s | cached start: {warm['builtin']:5.2f} s, "
              f"{warm['load']:5.2f} s, {warm['plugin']:5.2f} s   (load average {os.getloadavg()[0]:.2f})")
    for what, pairs in (("vdp-test2 NFNTSMC-ADO, built-in circuit / plug-in circuit", steps(args.pairs)),
                        ("vdp-test2 STA, built-in law / plug-in law", law_steps(args.pairs))):
        ratios = [b / a for a, b in pairs]
        print(f"{what}, 10 s at dt = 1e-4, {len(pairs)} alternating pairs:")
        for a, b in pairs:
            print(f"  built-in {a:.3f} µs/step   plug-in {b:.3f} µs/step   ratio {b / a:.3f}")
        print(f"median ratio plug-in / built-in: {statistics.median(ratios):.3f} (target <= 1.5); "
              f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
