"""The batch engine: many variants of one scenario, one metrics table.

A *variant* is a list of ``NAME=VALUE`` assignments, spelled as for ``ftsmc run --set`` (see
:mod:`ftsmc.core.overrides`): any gain (``alpha2``, one joint: ``alpha4[1]``), the initial state
(``x0``), a plant parameter (``plant.params.m2``), the disturbance (``disturbance.amp``,
``disturbance.freq_hz``), ``dt``, ... A mapping ``{NAME: value}`` is accepted too. Every variant goes
through :func:`~ftsmc.core.overrides.apply_overrides`, i.e. through the same validator a preset
file and ``--set`` go through: a variant it refuses is reported as ``refused`` with the
validator's message and is never simulated.

:func:`run_batch` simulates the chosen runs of every variant with :func:`~ftsmc.core.simulate.simulate`
(the very function ``ftsmc run`` uses, so a variant's numbers equal ``ftsmc run --set ...`` bit for
bit) and scores each trace with :func:`ftsmc.core.metrics.all_metrics` plus the Theorem 2 bounds
(42), (45), (47) of that variant's gains. The work goes in chunks of variants:

* locally, on a thread pool (the numba kernel releases the GIL, so every core is used); the
  (variant, run) pairs the lockstep kernel covers (:mod:`ftsmc.core.lockstep`: the ideal loop),
  at least :data:`LOCKSTEP_MIN` of them sharing everything but gains and x0, are advanced together
  by it (the same numbers to the bit), every other pair run by run;
* with ``scheduler=ADDRESS`` (or a ``distributed.Client``), as Dask tasks of many variants each
  on an existing Dask distributed cluster (:mod:`ftsmc.core.dask`); the kernel is compiled once
  per worker (numba's on-disk cache, warmed by a worker plugin). Results come back in the
  variants' order either way. The scheduler must answer, and an empty cluster get a worker, within
  a timeout (:func:`~ftsmc.core.dask.dask_timeout`, 30 s by default): a silent port or a cluster
  without workers is one :class:`BatchError`, never a hang. A :class:`BatchPool` keeps one
  connection for a job of many batches and caps the steps of all of them together.

``progress(done, total)`` is called from the calling thread as variants finish; ``cancel()`` is
polled every :data:`POLL_S` s and, once true, stops the work (a running simulation stops within
:data:`~ftsmc.core.simulate.CANCEL_CHUNK` steps) and raises :class:`~ftsmc.core.simulate.Cancelled`.

Examples
--------
>>> import ftsmc
>>> from ftsmc.core.batch import run_batch
>>> res = run_batch(ftsmc.load("vdp-test1", t_final=2.0), [["alpha2=1"], ["alpha2=2"], ["psi2=0.5"]],
...                 runs=["NFNTSMC"])
>>> res.status[:, 0]
array(['ok', 'ok', 'refused'], dtype=object)
>>> res.reason[2, 0]
'gains.psi2: 0.5 is not allowed; expected psi2 > 1'
>>> res.value("reaching_time").shape      # (variants, runs, channels)
(3, 1, 1)
>>> res.to_csv().splitlines()[0][:40]     # one row per variant, run and channel
'variant,run,channel,alpha2,psi2,status,r'
"""

from __future__ import annotations

import csv
import io
import math
import os
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import dataclass, field
from functools import partial
from typing import Any, TypeVar

import numpy as np

from .bounds import scenario_bounds
from .layout import OK
from .lockstep import LockstepResult, covers, group_key, simulate_lockstep
from .metrics import METRICS, all_metrics
from .model import Scenario
from .overrides import apply_overrides, parse_assignment
from .scenario import ScenarioError, over_budget
from .simulate import Cancelled, divergence_message, make_trace, pack, simulate

__all__ = [
    "BATCH_STEP_BUDGET", "BOUND_NAMES", "BatchError", "BatchPool", "BatchResult", "METRIC_NAMES", "POLL_S",
    "STATUSES", "Variant", "assignments_of", "format_value", "rows_csv", "run_batch",
]

#: Theorem 2's bounds for a variant's gains and a run's controller: T_r (42), T_s (45), T (47).
BOUND_NAMES = ("bound_reaching", "bound_sliding", "bound_total")
#: The columns of the table: every metric of :func:`ftsmc.core.metrics.all_metrics`, then the bounds.
METRIC_NAMES: tuple[str, ...] = tuple(METRICS) + BOUND_NAMES
#: A (variant, run) is ``ok``, ``diverged`` (the kernel stopped it: see the reason) or ``refused``
#: (the validator rejected the variant, or a budget did: see the reason).
STATUSES = ("ok", "diverged", "refused")
#: Largest number of steps one batch may take, summed over its variants and runs (about ten
#: minutes of arm simulation on two cores).
BATCH_STEP_BUDGET = 2_000_000_000
#: The one shape of a progress callback: ``progress(done, total)``, in the caller's units of work
#: (variants, evaluations, cases), from the calling thread. run_batch, run_sweep, run_map, tune,
#: pareto and run_worst take it; the CLI's bars and the dashboard's job panels give it.
Progress = Callable[[int, int], None]

#: Fewest (variant, run) pairs of one lockstep group that go through the lockstep kernel
#: (:mod:`ftsmc.core.lockstep`); a smaller group is simulated run by run.
LOCKSTEP_MIN = 8
#: Most pairs per lockstep call: a group is cut into pieces of at most this many (at least one per
#: worker thread), so the threads share the work and progress is reported as pieces finish.
LOCKSTEP_CHUNK = 64

#: How often, in s, the calling thread reports progress and polls ``cancel``.
POLL_S = 0.02

Variant = Sequence[str] | Mapping[str, Any]
T = TypeVar("T")


class BatchError(ScenarioError):
    """A batch that cannot start (no variants, an unknown run, a step budget overrun): one line."""


def format_value(value: Any) -> str:
    """The ``VALUE`` text of an assignment: floats as their shortest round-trip repr (bit for bit)."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if value is None:
        return "none"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        return ",".join(format_value(v) for v in value)
    return str(value)


def assignments_of(variant: Variant) -> tuple[str, ...]:
    """A variant as ``NAME=VALUE`` strings (a mapping's values through :func:`format_value`)."""
    if isinstance(variant, Mapping):
        return tuple(f"{name}={format_value(v)}" for name, v in variant.items())
    if isinstance(variant, str):
        raise TypeError("a variant is a sequence of NAME=VALUE strings or a mapping, not one string")
    return tuple(variant)


@dataclass(frozen=True)
class _Outcome:
    """One (variant, run): status, reason, values[metric, channel] and steps simulated."""

    status: str
    reason: str
    values: np.ndarray
    steps: int = 0


def _outcome(sc: Scenario, run_index: int, tr: Any) -> _Outcome:
    """A trace's scores: every metric of :func:`all_metrics` (a diverged run is never scored) and the bounds."""
    run = sc.runs[run_index]
    vals = np.full((len(METRIC_NAMES), sc.channels), np.nan)
    if tr.ok:  # a diverged run is flagged, never scored
        m = all_metrics(tr)
        for i, name in enumerate(METRICS):
            if m.get(name) is not None:
                vals[i] = m[name]
    for c, b in enumerate(scenario_bounds(sc, run.controller)):
        vals[len(METRICS):, c] = (b.reaching, b.sliding, b.total)
    return _Outcome(tr.status, tr.message, vals, int(tr.meta.get("steps", 0)))


def _score(sc: Scenario, run_index: int, packed: Any, cancel: Callable[[], bool] | None) -> _Outcome:
    return _outcome(sc, run_index, simulate(sc, sc.runs[run_index], packed, cancel=cancel))


def _lockstep_outcome(sc: Scenario, run_index: int, res: LockstepResult) -> _Outcome:
    """A lockstep run's scores, as :func:`_score` gives them (its trace carries no samples: the
    metrics come from the accumulators, as a per-run trace's do)."""
    run = sc.runs[run_index]
    ok = res.status == OK
    t_fail = None if ok else (res.steps + 1) * sc.dt  # the first bad state, as simulate() says it
    tr = make_trace(sc, run, np.zeros(0), {"x1": np.zeros((0, sc.channels))}, status="ok" if ok else "diverged",
                    message="" if t_fail is None else divergence_message(run.label, res.status, t_fail),
                    meta={"steps": res.steps}, step_metrics=res.metrics)
    return _outcome(sc, run_index, tr)


def _evaluate(sc: Scenario, runs: Sequence[int], cancel: Callable[[], bool] | None) -> list[_Outcome]:
    pk = pack(sc)
    return [_score(sc, r, pk, cancel) for r in runs]


@dataclass(frozen=True)
class BatchResult:
    """The metrics table of a batch: one entry per variant, run and channel.

    Attributes
    ----------
    base : Scenario
        The scenario every variant starts from.
    variants : tuple of tuple of str
        Each variant's ``NAME=VALUE`` assignments, in the order given.
    runs : tuple of str
        Labels of the runs simulated (of ``base``).
    status, reason : ndarray of str, shape (variants, runs)
        ``ok`` / ``diverged`` / ``refused`` and why (empty when ok).
    values : ndarray, shape (variants, runs, len(METRIC_NAMES), channels)
        NaN where a metric does not exist (never settled, no observer, refused).
    steps : int
        Kernel steps simulated in all.
    elapsed : float
        Wall time of the batch, s.
    scheduler : str
        ``threads`` or the Dask scheduler's address.
    run_indices : tuple of int
        Where the runs are in ``base.runs``.

    Examples
    --------
    >>> import ftsmc
    >>> res = ftsmc.run_batch(ftsmc.load("vdp-test1", t_final=1.0), [{"alpha2": 1}, {"alpha2": 2}],
    ...                       runs=["NFNTSMC", "NTSMC"])
    >>> res.variants, res.runs, res.status.shape, res.scheduler
    ((('alpha2=1',), ('alpha2=2',)), ('NFNTSMC', 'NTSMC'), (2, 2), 'threads')
    """

    base: Scenario
    variants: tuple[tuple[str, ...], ...]
    runs: tuple[str, ...]
    status: np.ndarray
    reason: np.ndarray
    values: np.ndarray
    steps: int
    elapsed: float
    scheduler: str = "threads"
    metric_names: tuple[str, ...] = field(default=METRIC_NAMES)
    run_indices: tuple[int, ...] = ()  # of the runs in ``base.runs``

    def __len__(self) -> int:
        return len(self.variants)

    @property
    def channels(self) -> int:
        return self.values.shape[3]

    def value(self, metric: str, run: int | str | None = None) -> np.ndarray:
        """``metric`` per variant, run and channel, shape (variants, runs, channels); with ``run``
        (index or label) shape (variants, channels)."""
        if metric not in self.metric_names:
            raise KeyError(f"{metric!r}; expected one of {', '.join(self.metric_names)}")
        v = self.values[:, :, self.metric_names.index(metric), :]
        return v if run is None else v[:, self.run_index(run)]

    def run_index(self, run: int | str) -> int:
        if isinstance(run, str):
            return self.runs.index(run)
        return int(run)

    def variant_status(self) -> np.ndarray:
        """Per variant: ``refused`` if refused, else ``diverged`` if any run diverged, else ``ok``."""
        out = np.full(len(self.variants), "ok", dtype=object)
        for i, row in enumerate(self.status):
            if "refused" in row:
                out[i] = "refused"
            elif "diverged" in row:
                out[i] = "diverged"
        return out

    def names(self) -> tuple[str, ...]:
        """Every assigned NAME, in order of first appearance (the table's parameter columns)."""
        seen: dict[str, None] = {}
        for v in self.variants:
            for a in v:
                seen.setdefault(parse_assignment(a)[0], None)
        return tuple(seen)

    def rows(self) -> Iterator[dict[str, Any]]:
        """Tidy records: variant, run, channel (1-based), each NAME's value text, status, reason, metrics."""
        names = self.names()
        for i, v in enumerate(self.variants):
            given = dict(parse_assignment(a) for a in v)
            for r, label in enumerate(self.runs):
                for c in range(self.channels):
                    row: dict[str, Any] = {"variant": i, "run": label, "channel": c + 1}
                    row.update({n: given.get(n, "") for n in names})
                    row["status"] = self.status[i, r]
                    row["reason"] = self.reason[i, r]
                    row.update({m: float(self.values[i, r, k, c]) for k, m in enumerate(self.metric_names)})
                    yield row

    def to_csv(self) -> str:
        """:meth:`rows` as CSV (:func:`rows_csv`)."""
        return rows_csv(self.rows())

    def to_pandas(self):
        """:meth:`rows` as a ``pandas.DataFrame`` (pandas is not a dependency of ftsmc)."""
        import pandas as pd  # noqa: PLC0415

        return pd.DataFrame.from_records(list(self.rows()))


def rows_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """Records as CSV, the first record's keys as the header; floats as their round-trip repr, NaN as ``nan``."""
    buf = io.StringIO()
    w = None
    for row in rows:
        if w is None:
            w = csv.DictWriter(buf, fieldnames=list(row), lineterminator="\n")
            w.writeheader()
        w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# Preparing: validation, run selection, the step budget


def _run_indices(base: Scenario, runs: Sequence[int | str] | None) -> list[int]:
    if runs is None:
        return list(range(len(base.runs)))
    labels = [r.label for r in base.runs]
    out = []
    for r in runs:
        if isinstance(r, str):
            if r not in labels:
                raise BatchError(f"run: {r!r} is not a run of {base.name}; expected one of {', '.join(labels)}")
            out.append(labels.index(r))
        else:
            if not 0 <= int(r) < len(labels):
                raise BatchError(f"run: {r} is not a run index of {base.name}; expected 0 to {len(labels) - 1}")
            out.append(int(r))
    if not out:
        raise BatchError("run: no runs chosen; expected at least one")
    return out


def prepare(
    base: Scenario, variants: Sequence[Variant], cancel: Callable[[], bool] | None = None
) -> tuple[tuple[tuple[str, ...], ...], list[Scenario | str]]:
    """Each variant's assignments and its validated scenario, or the validator's message.

    Validation costs about 0.25 ms a variant, so ``cancel`` is polled every :data:`POLL_S` s here too.
    """
    texts = tuple(assignments_of(v) for v in variants)
    out: list[Scenario | str] = []
    polled = time.monotonic()
    for a in texts:
        if cancel is not None and time.monotonic() - polled >= POLL_S:
            polled = time.monotonic()
            if cancel():
                raise Cancelled("batch")
        try:
            out.append(apply_overrides(base, a))
        except ScenarioError as exc:
            out.append(str(exc))
    return texts, out


def batch_steps(scenarios: Sequence[Scenario | str], n_runs: int) -> int:
    """Kernel steps a batch asks for (refused variants cost nothing)."""
    return sum((sc.n_steps + 1) * n_runs for sc in scenarios if isinstance(sc, Scenario))


# ---------------------------------------------------------------------------------------------
# Executing: threads or Dask


def _chunks(items: list, size: int) -> list[list]:
    return [items[i:i + size] for i in range(0, len(items), size)]


def _gated(stop: threading.Event, share: Any, owner: Any) -> tuple[Callable[[], bool], Callable[[], None]]:
    """A between-chunks callback that gives the slot back and waits for the next one, and its final release."""
    held = [False]

    def between() -> bool:
        if held[0]:
            share.release(owner)
            held[0] = False
        if stop.is_set():
            return True
        share.acquire(owner)
        held[0] = True
        return False

    def done() -> None:
        if held[0]:
            share.release(owner)
            held[0] = False

    return between, done


#: The gate a unit opens around each piece of its work: ``(between, release)`` of
#: :func:`_gated` (with a fair share), or the stop flag and nothing to release (without one).
OpenGate = Callable[[], tuple[Callable[[], bool], Callable[[], None]]]
#: A unit of local work: how many (variant, run) pairs it completes, and the function that
#: simulates them, given the gate it opens around each piece (a variant, a lockstep group): it
#: returns each pair's (variant index, position in ``runs``, outcome).
Unit = tuple[int, Callable[[OpenGate], list[tuple[int, int, "_Outcome"]]]]


def _gated_piece(open_gate: OpenGate, piece: Callable[[Callable[[], bool]], T]) -> T:
    """``piece(between)`` inside one opening of the gate; the first kernel chunk waits for a slot too."""
    between, release = open_gate()
    try:
        if between():
            raise Cancelled("batch")
        return piece(between)
    finally:
        release()


def _variant_unit(items: list[tuple[int, Scenario]], runs: Sequence[int], positions: Sequence[int]) -> Unit:
    """Variants simulated one by one with the per-run kernel: the runs at ``positions`` of ``runs``."""
    chosen = [runs[p] for p in positions]

    def work(open_gate: OpenGate) -> list[tuple[int, int, _Outcome]]:
        out: list[tuple[int, int, _Outcome]] = []
        for i, sc in items:
            outcomes = _gated_piece(open_gate, partial(_evaluate, sc, chosen))
            out.extend((i, p, o) for p, o in zip(positions, outcomes, strict=True))
        return out

    return len(items) * len(positions), work


def _lockstep_unit(cells: list[tuple[int, int, Scenario]], runs: Sequence[int]) -> Unit:
    """(variant, run) pairs of one lockstep group (:func:`ftsmc.core.lockstep.group_key`), advanced together."""

    def work(open_gate: OpenGate) -> list[tuple[int, int, _Outcome]]:
        items = [(sc, sc.runs[runs[p]], pack(sc)) for _, p, sc in cells]
        res = _gated_piece(open_gate, lambda between: simulate_lockstep(items, between))
        return [(i, p, _lockstep_outcome(sc, runs[p], r)) for (i, p, sc), r in zip(cells, res, strict=True)]

    return len(cells), work


def plan_units(jobs: list[tuple[int, Scenario]], runs: Sequence[int], chunk: int, workers: int) -> list[Unit]:
    """The local work of a batch: lockstep groups of at least :data:`LOCKSTEP_MIN` covered runs
    (:func:`ftsmc.core.lockstep.covers`) that share a group key, in pieces of at most
    :data:`LOCKSTEP_CHUNK` spread over the ``workers``; every other (variant, run) one by one, in
    chunks of ``chunk`` variants, as before."""
    groups: dict[tuple, list[tuple[int, int, Scenario]]] = {}
    for i, sc in jobs:
        pk = None
        for p, r in enumerate(runs):
            run = sc.runs[r]
            if covers(sc, run):
                pk = pk or pack(sc)
                groups.setdefault(group_key(sc, run, pk), []).append((i, p, sc))
    lockstep: set[tuple[int, int]] = set()
    units: list[Unit] = []
    for cells in groups.values():
        if len(cells) < LOCKSTEP_MIN:
            continue
        pieces = max(workers, math.ceil(len(cells) / LOCKSTEP_CHUNK))
        size = max(LOCKSTEP_MIN, math.ceil(len(cells) / pieces))
        for part in _chunks(cells, size):
            units.append(_lockstep_unit(part, runs))
        lockstep.update((i, p) for i, p, _ in cells)
    rest: dict[tuple[int, ...], list[tuple[int, Scenario]]] = {}
    for i, sc in jobs:
        positions = tuple(p for p in range(len(runs)) if (i, p) not in lockstep)
        if positions:
            rest.setdefault(positions, []).append((i, sc))
    for positions, items in rest.items():
        units.extend(_variant_unit(part, runs, positions) for part in _chunks(items, chunk))
    return units


def _run_units(units: list[Unit], runs: Sequence[int], workers: int, progress, cancel, total: int, n_jobs: int,
               share=None, owner=None) -> dict[int, list[_Outcome]]:
    """Run ``units`` on a pool of ``workers`` threads; each variant's outcomes in the order of ``runs``."""
    stop = threading.Event()
    lock = threading.Lock()
    done = [0]  # (variant, run) pairs finished
    nr = len(runs)

    def no_gate() -> tuple[Callable[[], bool], Callable[[], None]]:
        return stop.is_set, lambda: None

    def task(unit: Unit) -> list[tuple[int, int, _Outcome]]:
        pairs, work = unit
        if stop.is_set():
            raise Cancelled("batch")
        out = work(no_gate if share is None else lambda: _gated(stop, share, owner))
        with lock:
            done[0] += pairs
        return out

    cells: dict[int, list[_Outcome | None]] = {}
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ftsmc-batch")
    futures = [pool.submit(task, u) for u in units]
    try:
        pending = set(futures)
        reported = -1
        while pending:
            finished, pending = wait_futures(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            for f in finished:
                for i, p, o in f.result():  # re-raises a worker's error here
                    cells.setdefault(i, [None] * nr)[p] = o
            if progress is not None and done[0] // nr != reported:
                reported = done[0] // nr
                progress(total - n_jobs + reported, total)
            if cancel is not None and cancel():
                raise Cancelled("batch")
    finally:
        stop.set()
        for f in futures:
            f.cancel()
        pool.shutdown(wait=True)  # the running simulations stop within CANCEL_CHUNK steps
    return {i: [o for o in outs if o is not None] for i, outs in cells.items()}


class BatchPool:
    """Where one job's batches run, and what they may spend in all: pass it as ``scheduler=`` to
    :func:`run_batch` and to everything built on it (``run_map``, ``run_sweep``, ``tune``,
    ``pareto``, ``run_worst``), which hand it on unchanged.

    ``scheduler`` is None (local threads), a Dask address (connected on first use, then reused by
    every batch of the job: a tuning is one batch per generation) or a ``distributed.Client``
    (used, never closed). ``timeout`` bounds the connect and the wait for a worker
    (:func:`~ftsmc.core.dask.dask_timeout`); ``report`` is told about that wait. Locally, ``share`` and
    ``owner`` are :func:`run_batch`'s fair share. ``max_steps`` caps the kernel steps of all the
    job's batches together: a batch that would pass it is refused before it runs
    (:class:`BatchError`), so a job of many batches is bounded like one batch.
    """

    def __init__(self, scheduler: Any = None, *, timeout: float | None = None, share: Any = None, owner: Any = None,
                 max_steps: int | None = None, report: Callable[[str], None] | None = None,
                 what: str = "--scheduler") -> None:
        self.scheduler = scheduler
        # checked when a cluster is used: a bad $FTSMC_DASK_TIMEOUT must not stop local threads
        if scheduler is not None:
            from .dask import dask_timeout  # noqa: PLC0415 - ftsmc.core.dask builds on this module

            timeout = dask_timeout(timeout)
        self._timeout = timeout
        self.share, self.owner, self.max_steps = share, owner, max_steps
        self.report, self.what = report, what
        self.steps = 0  # asked by the batches run so far
        self._client: Any = None if isinstance(scheduler, str) else scheduler
        self._lock = threading.Lock()

    @property
    def dask(self) -> bool:
        return self.scheduler is not None

    @property
    def timeout(self) -> float:
        from .dask import dask_timeout  # noqa: PLC0415

        return dask_timeout(self._timeout)

    def client(self, cancel: Callable[[], bool] | None = None) -> Any:
        """The connected client, once the cluster has a worker (connects on the first call)."""
        from .dask import dask_client, wait_for_workers  # noqa: PLC0415

        with self._lock:
            if self._client is None:
                self._client = dask_client(self.scheduler, timeout=self.timeout, what=self.what)
            client = self._client
        wait_for_workers(client, self.timeout, cancel=cancel, report=self.report, what=self.what)
        return client

    def charge(self, steps: int, what: str) -> None:
        """Count ``steps`` against :attr:`max_steps`, or refuse them (nothing counted, nothing run)."""
        with self._lock:
            if self.max_steps is not None and self.steps + steps > self.max_steps:
                raise BatchError(
                    f"{what} asks for {steps:,} more steps after {self.steps:,} of the job's {self.max_steps:,}: "
                    f"{self.steps + steps - self.max_steps:,} over; fewer candidates, a shorter t_final or a larger dt")
            self.steps += steps

    def close(self) -> None:
        """Close the client this pool connected (a client it was given stays open)."""
        with self._lock:
            client, self._client = self._client, None
        if client is not None and isinstance(self.scheduler, str):
            client.close()

    def __enter__(self) -> BatchPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def default_workers() -> int:
    return os.cpu_count() or 1


def run_batch(
    base: Scenario,
    variants: Sequence[Variant],
    *,
    runs: Sequence[int | str] | None = None,
    workers: int | None = None,
    chunk: int | None = None,
    scheduler: Any = None,
    progress: Progress | None = None,
    cancel: Callable[[], bool] | None = None,
    max_steps: int = BATCH_STEP_BUDGET,
    share: Any = None,
    owner: Any = None,
    scheduler_timeout: float | None = None,
) -> BatchResult:
    """Simulate and score every variant of ``base``.

    Parameters
    ----------
    base : Scenario
        The scenario the variants modify.
    variants : sequence of variants
        Each a sequence of ``NAME=VALUE`` strings or a mapping ``{NAME: value}``.
    runs : sequence of int or str, optional
        The runs of ``base`` to simulate for every variant, by index or label; default all.
    workers : int, optional
        Threads of the local pool; default the number of cores.
    chunk : int, optional
        Variants per task; default a few tasks per thread (Dask: per worker thread).
    scheduler : str, distributed.Client or BatchPool, optional
        A Dask scheduler address (``tcp://host:8786``) or a connected client: run there; or a
        :class:`BatchPool`, which also carries a job's fair share and its step cap over batches.
    progress : callable, optional
        ``progress(done, total)`` in variants, from the calling thread.
    cancel : callable, optional
        Polled every :data:`POLL_S` s; once true the batch stops and raises ``Cancelled``.
    max_steps : int
        The largest total of kernel steps; more raises :class:`BatchError` before anything runs.
    share, owner : optional
        Local threads only: an object with ``acquire(owner)`` / ``release(owner)`` (the dashboard's
        fair share of the cores) that each kernel chunk (:data:`~ftsmc.core.simulate.CANCEL_CHUNK`
        steps) must hold a slot of, so that a batch shares the cores with other work.
    scheduler_timeout : float, optional
        Seconds a scheduler given by address has to answer, and an empty cluster to get a worker
        (default :func:`~ftsmc.core.dask.dask_timeout`: ``$FTSMC_DASK_TIMEOUT`` or 30); then :class:`BatchError`.

    Returns
    -------
    BatchResult
        In the variants' order, however the work was spread.

    Raises
    ------
    BatchError
        No variants, an unknown run, or a step budget overrun (nothing has run).
    Cancelled
        ``cancel()`` returned true.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> res = ftsmc.run_batch(sc, [["alpha2=1"], ["alpha2=4"]], runs=["NFNTSMC"])
    >>> res.status.tolist(), res.value("bound_total", "NFNTSMC").round(3).tolist()
    ([['ok'], ['ok']], [[2.086], [1.789]])
    >>> ftsmc.run_batch(sc, [])
    Traceback (most recent call last):
    ...
    ftsmc.core.batch.BatchError: ...
    """
    if len(variants) == 0:
        raise BatchError("variants: none given; expected at least one")
    run_idx = _run_indices(base, runs)
    texts, scenarios = prepare(base, variants, cancel)
    steps = batch_steps(scenarios, len(run_idx))
    if steps > max_steps:
        raise BatchError(f"the batch asks for too many steps ({len(texts)} variants x {len(run_idx)} run(s)): "
                         f"{over_budget(steps, max_steps)}; fewer variants, a shorter t_final or a larger dt")
    given = isinstance(scheduler, BatchPool)
    pool = scheduler if given else BatchPool(scheduler, timeout=scheduler_timeout)
    if given:
        pool.charge(steps, f"the batch ({len(texts)} variants x {len(run_idx)} run(s))")
        share = share if share is not None else pool.share
        owner = owner if owner is not None else pool.owner
    t0 = time.perf_counter()
    jobs = [(i, sc) for i, sc in enumerate(scenarios) if isinstance(sc, Scenario)]
    total = len(texts)
    where = "threads"
    results: dict[int, list[_Outcome]] = {}
    if jobs:
        if pool.dask:
            from .dask import dask_threads, run_dask  # noqa: PLC0415

            try:
                client = pool.client(cancel)  # bounded: an answer, then a worker, within the timeout
                where = str(client.scheduler.address)
                size = chunk or max(1, math.ceil(len(jobs) / (8 * dask_threads(client))))
                results = run_dask(jobs, run_idx, client, size, progress, cancel, total)
            finally:
                if not given:
                    pool.close()
        else:
            n = max(1, workers or default_workers())
            size = chunk or max(1, min(16, len(jobs) // (32 * n)))
            units = plan_units(jobs, run_idx, size, n)
            results = _run_units(units, run_idx, n, progress, cancel, total, len(jobs), share, owner)
    elif progress is not None:
        progress(total, total)
    nc = base.channels
    nr = len(run_idx)
    status = np.full((total, nr), "refused", dtype=object)
    reason = np.full((total, nr), "", dtype=object)
    values = np.full((total, nr, len(METRIC_NAMES), nc), np.nan)
    done_steps = 0
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            reason[i, :] = sc
            continue
        for r, o in enumerate(results[i]):
            status[i, r], reason[i, r] = o.status, o.reason
            values[i, r] = o.values
            done_steps += o.steps
    return BatchResult(
        base=base,
        variants=texts,
        runs=tuple(base.runs[r].label for r in run_idx),
        status=status,
        reason=reason,
        values=values,
        steps=done_steps,
        elapsed=time.perf_counter() - t0,
        scheduler=where,
        run_indices=tuple(run_idx),
    )
