"""A new tab's GUI build goes before other tabs' drawing; results are drawn one tab at a time."""

from __future__ import annotations

import threading
import time

import pytest

from ftsmc.app.dashboard.runtime.scheduling import Scheduling


def test_drawing_waits_for_a_build_in_progress() -> None:
    sched = Scheduling(max_wait=5.0)
    drawn_at: list[float] = []
    with sched.building():
        worker = threading.Thread(target=lambda: _draw(sched, drawn_at))
        worker.start()
        time.sleep(0.2)
        assert drawn_at == []  # still building: the draw waits
        built = time.monotonic()
    worker.join(5.0)
    assert drawn_at and drawn_at[0] >= built


@pytest.mark.serial  # the hold-back is timed (0.15-2 s)
def test_a_slow_build_holds_drawing_back_for_max_wait_only() -> None:
    sched = Scheduling(max_wait=0.2)
    drawn_at: list[float] = []
    with sched.building():
        t0 = time.monotonic()
        _draw(sched, drawn_at)
        assert 0.15 <= drawn_at[0] - t0 < 2.0


def test_results_are_drawn_one_tab_at_a_time() -> None:
    sched = Scheduling()
    inside, most = [0], [0]
    lock = threading.Lock()

    def draw() -> None:
        with sched.drawing():
            with lock:
                inside[0] += 1
                most[0] = max(most[0], inside[0])
            time.sleep(0.02)
            with lock:
                inside[0] -= 1

    threads = [threading.Thread(target=draw) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(5.0)
    assert most[0] == 1


def _draw(sched: Scheduling, out: list[float]) -> None:
    with sched.drawing():
        out.append(time.monotonic())
