"""Shared fixtures: presets are simulated once per test session; a Dask cluster on loopback per module.
And the suite's split over pytest-xdist's two workers (pyproject's addopts): whole modules to each,
then the tests marked ``serial`` alone (``tests.support.serial_tail``).

The browser room's fixtures (a Playwright Chromium whose page errors fail the test) are in
``tests/browser/conftest.py``; the helpers every room imports are the ``tests.support`` package."""

from __future__ import annotations

import collections
import functools
import os

import pytest
from hypothesis import settings

from ftsmc.core import load_preset, simulate_all

# CI runs property tests with a fixed seed so that a landing never depends on luck; locally
# hypothesis explores new examples on every run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


# Two workers share numba's on-disk cache of the kernel (core/__pycache__, or NUMBA_CACHE_DIR), as
# ftsmc serve and its Dask workers do: numba writes each file to a temporary and renames it, and
# every cached function here has one signature, so two processes compiling at once write the same
# index entry and the same data file (a reader that finds the index first misses and compiles).


def _serial(item: pytest.Item) -> bool:
    return item.get_closest_marker("serial") is not None


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    # The group name is what a worker tells xdist's controller about a test (--dist loadgroup);
    # the scheduler runs that group last, alone. Serial order inside it: the collection's.
    for item in items:
        if _serial(item):
            item.add_marker(pytest.mark.xdist_group("serial"))


@pytest.hookimpl(optionalhook=True, tryfirst=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log):
    if config.getvalue("dist") != "loadgroup":
        return None  # another --dist given on the command line: xdist's own scheduler
    from tests.support.serial_tail import SerialTailScheduling

    return SerialTailScheduling(config, log)


_unit_seconds: collections.Counter[str] = collections.Counter()


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    # Each module's seconds (setup, call, teardown), for the scheduler's order in the next run.
    from tests.support.serial_tail import unit_of

    _unit_seconds[unit_of(report.nodeid)] += report.duration


def pytest_sessionfinish(session: pytest.Session) -> None:
    config = session.config
    if hasattr(config, "workerinput") or getattr(config, "cache", None) is None or not _unit_seconds:
        return  # a worker: its controller records
    from tests.support.serial_tail import SECONDS_KEY

    seconds = {**config.cache.get(SECONDS_KEY, {}), **{k: round(v, 2) for k, v in _unit_seconds.items()}}
    config.cache.set(SECONDS_KEY, seconds)


@functools.cache
def _traces(name: str):
    return tuple(simulate_all(load_preset(name)))


@pytest.fixture(scope="session")
def preset_traces():
    """``preset_traces(name)`` → the traces of every run of a preset (cached)."""
    return _traces



@pytest.fixture(scope="module")
def dask_cluster():
    """A client of a real Dask cluster on loopback: a scheduler and 2 worker processes (one thread each).

    Per module, not per session: the scheduler lives in the test process and its system monitor
    reads /proc from a thread of its own, which later tests that record file access would see.
    """
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster, set_as_default=False) as client:
        yield client
