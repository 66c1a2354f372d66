"""Live mode at a small dt: server memory and CPU with several live engines (issue 14, item 7).

Starts ``--engines`` live engines in this process, as that many tabs switching live mode on
would (the four controllers of arm-test2, dt ``--dt``), lets them run ``--seconds`` and prints the
baseline and peak RSS, the CPU used per wall second, each engine's pacing (simulated seconds
per wall second) and how many were refused by the server's cap.

    python bench/live_memory.py --engines 6 --dt 1e-6 --seconds 8
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.proc import rss_mb  # noqa: E402
from ftsmc.app.dashboard.model.state import EditableScenario  # noqa: E402
from ftsmc.app.dashboard.runtime import live_engine  # noqa: E402
from ftsmc.core.presets import load_preset  # noqa: E402
from ftsmc.core.simulate import simulate_all  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", type=int, default=6)
    ap.add_argument("--dt", type=float, default=1e-6)
    ap.add_argument("--seconds", type=float, default=8.0)
    args = ap.parse_args()
    m = EditableScenario.from_scenario(load_preset("arm-test2"))
    m.variants = ["NFNTSMC-ADO", "NFNTSMC", "FNTSMC", "NTSMC"]
    m.set_timing(dt=args.dt, t_final=5.0)
    sc = m.to_scenario(for_ui=True)
    simulate_all(replace(sc, t_final=0.01, dt=1e-3))  # numba warm
    base = rss_mb()
    peak = [base]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            peak[0] = max(peak[0], rss_mb())
            time.sleep(0.05)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    engines, refused = [], 0
    cpu0, t0 = time.process_time(), time.perf_counter()
    for _ in range(args.engines):
        try:
            engines.append(live_engine.LiveEngine(sc))
        except Exception as exc:  # the server's cap on live engines, where there is one
            refused += 1
            print("refused:", exc)
    time.sleep(args.seconds)
    cpu = (time.process_time() - cpu0) / (time.perf_counter() - t0)
    pacing = [round(e.stats.pacing, 3) for e in engines]
    for e in engines:
        e.close()
    stop.set()
    sampler.join()
    print(json.dumps({"engines": args.engines, "running": len(engines), "refused": refused, "dt": args.dt,
                      "rss_base_mb": round(base), "rss_peak_mb": round(peak[0]),
                      "cpu_cores": round(cpu, 2), "pacing": pacing, "cores": os.cpu_count()}))


if __name__ == "__main__":
    main()
