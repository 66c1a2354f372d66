"""The suite's pytest-xdist scheduler: test modules spread over the workers, then the tests marked
``serial`` on one worker alone.

pyproject's addopts run the suite on two workers (``-n 2 --dist loadgroup``); the root conftest
hands xdist this scheduler for ``loadgroup`` and turns the ``serial`` marker into the group name
the workers report (``xdist_group("serial")``). Why not xdist's own modes:

* ``load`` splits a module between the workers: its module-scoped dashboards, Chromium and Dask
  clusters would start twice, and tests that share one browser tab in order would lose it. Here a
  module (or a named ``xdist_group``) is one unit, sent whole to one worker.
* ``loadgroup`` only keeps a group on one worker; another test still runs beside it. A test that
  measures wall time, latency or load must not share the two cores with another test, so the
  ``serial`` group waits until every other worker has finished (and torn down its fixtures), then
  runs on the one worker left.

Units go out longest first by their seconds in the last run (pytest's cache, written by the root
conftest), so that no long module starts last while the other worker idles; without a record (a
fresh checkout, CI) the collection's order, but :data:`FIRST` ahead.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence

from xdist.scheduler.loadscope import LoadScopeScheduling

#: The xdist_group name of the tests that run alone, after all the others.
SERIAL = "serial"
#: Started first when there is no record of the last run: the longest module (one test that walks
#: every tour step in Chromium, about 2 min alone, a third of the parallel part).
FIRST = ("tests/browser/test_browser_tour.py",)
#: Where the root conftest keeps each unit's seconds of the last run (pytest's cache).
SECONDS_KEY = "ftsmc/unit-seconds"


def unit_of(nodeid: str, group: str | None = None) -> str:
    """The unit a test is sent in: its xdist group if it has one, else its module's path."""
    return group if group is not None else nodeid.split("::", 1)[0]


class SerialTailScheduling(LoadScopeScheduling):
    """Whole units to the workers as they free up; the ``serial`` unit last, on one worker alone."""

    def __init__(self, config, log=None) -> None:
        super().__init__(config, log)
        self.unit: dict[str, str] = {}  # nodeid -> its unit
        self.tail: dict[str, bool] = {}  # the serial unit until it is sent: nodeid -> completed
        self.tail_node = None

    # -- what the workers report -----------------------------------------------------------------

    def add_node_collection(self, node, collection: Sequence[str], group_names: Sequence[str | None] | None = None) -> None:
        if group_names is not None:
            self.unit.update((n, unit_of(n, g)) for n, g in zip(collection, group_names))
        super().add_node_collection(node, collection)

    def _split_scope(self, nodeid: str) -> str:
        return self.unit.get(nodeid) or unit_of(nodeid)

    def remove_node(self, node):
        crashitem = super().remove_node(node)
        if node is self.tail_node:
            self.tail_node = None
        if self.tail and not self.workqueue:
            for other in self.nodes:
                self._reschedule(other)
        return crashitem

    @property
    def tests_finished(self) -> bool:
        return not self.tail and super().tests_finished

    @property
    def has_pending(self) -> bool:
        return bool(self.tail) or super().has_pending

    # -- handing out work ------------------------------------------------------------------------

    def schedule(self) -> None:
        if self.collection is not None:  # a worker joined later (a crashed one replaced)
            super().schedule()
            return
        if not self._check_nodes_have_same_collection():
            self.log("**Different tests collected, aborting run**")
            return
        self.collection = list(next(iter(self.registered_collections.values())))
        if not self.collection:
            return
        units: dict[str, dict[str, bool]] = {}
        for nodeid in self.collection:
            units.setdefault(self._split_scope(nodeid), {})[nodeid] = False
        self.tail = units.pop(SERIAL, {})
        cache = getattr(self.config, "cache", None)
        seconds = cache.get(SECONDS_KEY, {}) if cache is not None else {}
        if seconds:  # longest first; sorted() is stable: the unrecorded units first, as collected
            order = sorted(units, key=lambda unit: -seconds.get(unit, math.inf))
        else:
            order = sorted(units, key=lambda unit: unit not in FIRST)
        self.workqueue = OrderedDict((unit, units[unit]) for unit in order)
        for node in self.nodes:
            if node in self.registered_collections:
                self._reschedule(node)

    def _reschedule(self, node) -> None:
        if node.shutting_down or node not in self.registered_collections:
            return
        # A worker runs a test once it knows the next one (pytest's nextitem for teardown): with
        # fewer than two pending it would sit on the last. Two and no more: the units left stay
        # free for whichever worker frees up first.
        while self.workqueue and self._pending_of(self.assigned_work[node]) < 2:
            self._assign_work_unit(node)
        if self.workqueue:
            return
        if self.tail:
            self._start_tail(node)
        else:
            node.shutdown()

    def _start_tail(self, node) -> None:
        """Every parallel unit is out: keep one worker for the serial unit, stop the others, and
        send the serial unit once the kept worker is the only one left and holds at most the one
        test a worker keeps back until it knows the next (pytest needs it for teardown)."""
        if self.tail_node is None:
            self.tail_node = node
        for other in self.nodes:
            if other is not self.tail_node and not other.shutting_down:
                other.shutdown()
        if len(self.assigned_work) == 1 and self._pending_of(self.assigned_work[self.tail_node]) <= 1:
            self.workqueue[SERIAL] = self.tail
            self.tail = {}
            self._assign_work_unit(self.tail_node)
            self.tail_node.shutdown()
