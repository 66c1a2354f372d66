"""A fair share of the cores per tab: chunks granted round-robin; one tab's heavy request does
not hold another tab's short one back; the step budget per request."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import pytest

from ftsmc.app.dashboard.model.state import REQUEST_STEPS, EditableScenario, check_request
from ftsmc.app.dashboard.runtime.fairshare import FairShare
from ftsmc.app.dashboard.runtime.worker import SimWorker
from ftsmc.core.model import Run
from ftsmc.core.presets import load_preset
from ftsmc.core.scenario import ScenarioError
from tests.support.dash_tabs import wait_until

pytestmark = pytest.mark.timeout(120)


def test_a_freed_slot_goes_to_the_owner_served_longest_ago() -> None:
    share = FairShare(1)
    share.acquire("A")  # A holds the only slot ...
    order: list[str] = []
    lock = threading.Lock()

    def chunk(owner: str) -> None:
        share.acquire(owner)
        with lock:
            order.append(owner)
        share.release(owner)

    threads = []
    for owner in ("A", "A", "A", "B"):  # ... three more chunks of A queue up, then one of B
        th = threading.Thread(target=chunk, args=(owner,))
        th.start()
        threads.append(th)
        wait_until(lambda: sum(len(q) for q in share._waiting.values()) == len(threads), what="queued")
    share.release("A")
    for th in threads:
        th.join(5.0)
    assert order[:2] == ["A", "B"]  # B's one chunk comes second, not behind all of A's
    assert sorted(order) == ["A", "A", "A", "B"]
    assert share._free == 1


def _scenario(runs: int, t_final: float, dt: float):
    sc = load_preset("arm-test2")
    base = sc.runs[0]
    many = tuple(Run(f"run {i}", base.controller, base.observer, (base.x0[0] + 0.01 * i, *base.x0[1:]))
                 for i in range(runs))
    return replace(sc, runs=many, t_final=t_final, dt=dt, options=replace(sc.options, max_samples=500))


@pytest.mark.serial  # counts the heavy tab's runs while the light one waits: the cores' share is the subject
def test_a_short_request_is_answered_while_another_tab_runs_a_heavy_one() -> None:
    heavy = _scenario(16, 10.0, 1e-5)  # 16 runs of 1e6 steps: about 20 s of kernel time
    light = _scenario(2, 0.1, 1e-5)  # 2 runs of 1e4 steps
    done_a: list[int] = []
    got_b: list[float] = []
    a = SimWorker(lambda r: None, on_progress=lambda p: done_a.append(p.done), name="heavy")
    b = SimWorker(lambda r: got_b.append(time.perf_counter()), name="light")
    try:
        a.request(1, heavy)
        wait_until(lambda: a.simulations_started, what="the heavy request started")
        time.sleep(0.3)
        t0 = time.perf_counter()
        b.request(1, light)
        wait_until(lambda: got_b, timeout=60.0, what="the light result")
        runs_done = max(done_a, default=0)
        print(f"light result after {got_b[0] - t0:.3f} s; heavy runs done by then: {runs_done} of 16")
        # Served in turn, not behind the heavy tab's queue (which took 14+ of its 16 runs first).
        assert runs_done <= 4
        assert not a.idle()
    finally:
        a.close()
        b.close()
    assert wait_until(lambda: a.idle(), timeout=10.0, what="the heavy request stopped")


def test_a_request_over_the_step_budget_is_refused_before_any_work() -> None:
    m = EditableScenario.from_scenario(load_preset("arm-test2"))
    m.variants = ["NFNTSMC-ADO", "NFNTSMC", "FNTSMC", "NTSMC"]
    m.set_extra_x0s([(0.1, 0.0, 0.0, 0.0), (0.2, 0.0, 0.0, 0.0), (0.3, 0.0, 0.0, 0.0)])
    m.set_timing(dt=1e-6, t_final=5.0)  # 16 runs of 5e6 steps: every per-run limit holds
    assert len(m.to_scenario().runs) == 16  # the CLI's validation accepts it ...
    with pytest.raises(ScenarioError, match=r"16 runs × 5,000,000 steps = 80,000,000 in one request") as err:
        m.to_scenario(for_ui=True)  # ... the dashboard does not
    assert "\n" not in str(err.value) and f"{REQUEST_STEPS:,}" in str(err.value)
    m.set_extra_x0s([])
    assert len(check_request(m.to_scenario(for_ui=True)).runs) == 4  # 4 x 5e6: at the budget
