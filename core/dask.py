"""The batch engine on a Dask cluster: connecting, bounded waits, tasks and the worker plugin.

:func:`ftsmc.core.batch.run_batch` with ``scheduler=ADDRESS`` (or a ``distributed.Client``, or a
:class:`~ftsmc.core.batch.BatchPool`) sends its variants here: chunks of many variants become Dask
tasks (:func:`run_dask`), each evaluated on one worker thread exactly as locally (lockstep groups
included); results come
back in the variants' order. The scheduler must answer, and an empty cluster get a worker, within
:func:`dask_timeout` s (30 by default): a silent port or a cluster without workers is one
:class:`~ftsmc.core.batch.BatchError`, never a hang. Cancelling sets a ``distributed.Event`` that
running tasks poll every :data:`DASK_POLL_S` s.

Dask is optional (the ``cluster`` extra): this module imports ``distributed`` only inside the
functions that use it, so importing it (for :func:`dask_timeout`, or :func:`dask_client`'s install
hint) costs nothing without a cluster. It builds on :mod:`ftsmc.core.batch`, which imports it only
where a cluster is used.
"""

from __future__ import annotations

import functools
import os
import socket
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from .batch import POLL_S, BatchError, _chunks, _Outcome, plan_units
from .extras import install_hint
from .model import Plant, Scenario
from .simulate import Cancelled

__all__ = [
    "DASK_POLL_S", "MAX_SCHEDULER_TIMEOUT", "SCHEDULER_TIMEOUT", "SCHEDULER_TIMEOUT_ENV", "WORKER_POLL_S",
    "WARM_PRESETS", "dask_client", "dask_threads", "dask_timeout", "kernel_warmup", "run_dask", "wait_for_workers",
    "warm_kernel", "warm_scenarios",
]

#: How often, in s, a Dask task asks the scheduler whether the batch was cancelled.
DASK_POLL_S = 0.1
#: Seconds a Dask scheduler has to answer (connect, handshake, identity), and a worker to join an
#: empty cluster, before the batch gives up with one line (``--scheduler-timeout``).
SCHEDULER_TIMEOUT = 30.0
#: The environment variable that sets that timeout where no argument does (the dashboard's
#: ``FTSMC_DASK_SCHEDULER``, the API's ``scheduler="tcp://..."``).
SCHEDULER_TIMEOUT_ENV = "FTSMC_DASK_TIMEOUT"
#: Longest timeout accepted: an hour (a typo like 3e9 would be a hang by another name).
MAX_SCHEDULER_TIMEOUT = 3600.0
#: How often, in s, an empty cluster is asked again for its workers.
WORKER_POLL_S = 0.2


def dask_timeout(value: float | None = None, what: str = "--scheduler-timeout") -> float:
    """``value``, else ``$FTSMC_DASK_TIMEOUT``, else :data:`SCHEDULER_TIMEOUT`; checked to be
    finite and in (0, :data:`MAX_SCHEDULER_TIMEOUT`] s."""
    if value is None:
        text = os.environ.get(SCHEDULER_TIMEOUT_ENV, "").strip()
        if not text:
            return SCHEDULER_TIMEOUT
        what = SCHEDULER_TIMEOUT_ENV
        try:
            value = float(text)
        except ValueError:
            raise BatchError(f"{what}: {text!r}; expected seconds, e.g. 30") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= MAX_SCHEDULER_TIMEOUT:
        raise BatchError(f"{what}: {value!r}; expected seconds, more than 0 and at most {MAX_SCHEDULER_TIMEOUT:g}")
    return float(value)


def _bounded(fn: Callable[[], Any], timeout: float, name: str) -> Any:
    """``fn()`` on a thread of its own, waited for at most ``timeout`` s (:class:`TimeoutError` after).

    distributed bounds the TCP connect but not the handshake that follows it, so a port that
    accepts and never answers would block the caller for ever; the thread is left behind then
    (daemon: it cannot keep the process alive) and the caller is told.
    """
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller below
            box["error"] = exc

    t = threading.Thread(target=run, daemon=True, name=name)
    t.start()
    t.join(timeout)
    if t.is_alive():
        raise TimeoutError(f"no answer within {timeout:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


def _identity(address: str, timeout: float) -> Any:
    """The answer of ``address`` to Dask's ``identity`` request: connect, handshake, ask, in ``timeout`` s."""
    import asyncio  # noqa: PLC0415

    from distributed.comm import connect  # noqa: PLC0415
    from distributed.comm.addressing import parse_address, parse_host_port  # noqa: PLC0415

    scheme, loc = parse_address(address)
    if scheme == "tcp":
        # distributed retries a refused connect until its timeout; nothing listening is known at once
        with socket.create_connection(parse_host_port(loc), timeout=timeout):
            pass

    async def ask() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    return _bounded(lambda: asyncio.run(asyncio.wait_for(ask(), timeout)), timeout + 1.0, "ftsmc-dask-probe")


def _why(exc: BaseException) -> str:
    """A short reason for a failed connect: "connection refused" anywhere in the chain, else the first line."""
    chain: BaseException | None = exc
    seen: set[int] = set()
    while chain is not None and id(chain) not in seen:  # a chain can loop
        if isinstance(chain, ConnectionRefusedError):
            return "connection refused"
        seen.add(id(chain))
        chain = chain.__cause__ or chain.__context__
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text[:200]


def dask_client(address: str, *, timeout: float | None = None, what: str = "--scheduler"):
    """A ``distributed.Client`` for a scheduler address, or one clear :class:`BatchError`.

    The scheduler must answer within ``timeout`` s (default :func:`dask_timeout`): the TCP
    connect, distributed's handshake and an ``identity`` request are bounded together, and the
    answer must come from a scheduler (not a worker, not some other server).
    """
    try:
        from distributed import Client  # noqa: PLC0415
    except ImportError:
        raise BatchError(f"{what}: Dask is not installed; install the extra: {install_hint('cluster')}") from None
    t = dask_timeout(timeout)
    silent = f"{what} {address}: no Dask scheduler answered within {t:g} s"
    try:
        ident = _identity(address, t)
    except ConnectionRefusedError:
        raise BatchError(f"{what} {address}: no Dask scheduler answered: connection refused (nothing listens "
                         "on that port)") from None
    except TimeoutError:  # asyncio's too (the same class since Python 3.11)
        raise BatchError(silent) from None
    except (ValueError, TypeError) as exc:
        raise BatchError(f"{what} {address!r}: not a scheduler address ({_why(exc)}); "
                         "expected e.g. tcp://10.0.0.5:8786") from None
    except OSError as exc:  # an unknown host, a connection closed or reset
        raise BatchError(f"{what} {address}: no Dask scheduler answered ({_why(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - whatever a foreign server's bytes make distributed raise
        raise BatchError(f"{what} {address}: answers, but not as a Dask scheduler ({_why(exc)})") from None
    kind = ident.get("type") if isinstance(ident, dict) else None
    if kind != "Scheduler":
        raise BatchError(f"{what} {address}: answers as {'a Dask ' + str(kind) if kind else 'something'}, "
                         "not as a Dask scheduler; expected the scheduler's address (port 8786 by default)")
    try:
        return _bounded(lambda: Client(address, timeout=t, set_as_default=False), 2 * t + 5.0, "ftsmc-dask-connect")
    except TimeoutError:
        raise BatchError(silent) from None
    except Exception as exc:  # noqa: BLE001
        raise BatchError(f"{silent} ({_why(exc)})") from None


def _worker_threads(client: Any) -> int:
    """Threads of the cluster's running workers, asked of the scheduler now."""
    workers = client.scheduler_info()["workers"].values()
    return sum(int(w.get("nthreads", 1)) for w in workers if w.get("status", "running") == "running")


def wait_for_workers(client: Any, timeout: float, *, cancel: Callable[[], bool] | None = None,
                     report: Callable[[str], None] | None = None, what: str = "--scheduler") -> int:
    """The cluster's worker threads, once there is at least one: an empty cluster is asked again
    every :data:`WORKER_POLL_S` s for at most ``timeout`` s (said once through ``report``), then
    :class:`BatchError`. Without this a batch on a scheduler with no workers waits for ever."""
    address = str(client.scheduler.address)
    threads = _worker_threads(client)
    if threads:
        return threads
    if report is not None:
        report(f"{address} has no Dask worker yet; waiting up to {timeout:g} s for one to join")
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cancel is not None and cancel():
            raise Cancelled("batch")
        time.sleep(min(WORKER_POLL_S, max(0.0, deadline - time.monotonic())))
        threads = _worker_threads(client)
        if threads:
            return threads
    raise BatchError(f"{what} {address}: the scheduler answered but no worker joined within {timeout:g} s; "
                     f"start one (dask worker {address}) or allow it longer (--scheduler-timeout, ${SCHEDULER_TIMEOUT_ENV})")




def _throttled_event(name: str) -> Callable[[], bool]:
    from distributed import Event  # noqa: PLC0415

    ev = Event(name)
    state = {"t": 0.0, "set": False}

    def cancelled() -> bool:
        now = time.monotonic()
        if not state["set"] and now - state["t"] >= DASK_POLL_S:
            state["t"] = now
            state["set"] = bool(ev.is_set())
        return bool(state["set"])

    return cancelled


def _dask_task(items: list[tuple[int, Scenario]], runs: list[int], event: str) -> list[tuple[int, list[_Outcome]]]:
    """One Dask task: a chunk of variants on one worker thread, planned as the local engine plans
    them (:func:`~ftsmc.core.batch.plan_units`: lockstep groups of the covered runs, every other run
    by itself), so a cluster computes what threads do, in the same kernels, to the bit."""
    cancelled = _throttled_event(event)

    def gate() -> tuple[Callable[[], bool], Callable[[], None]]:
        return cancelled, lambda: None

    cells: dict[int, list[_Outcome | None]] = {i: [None] * len(runs) for i, _ in items}
    for _, work in plan_units(items, runs, len(items), 1):
        if cancelled():
            raise Cancelled("batch")
        for i, p, o in work(gate):
            cells[i][p] = o
    return [(i, [o for o in cells[i] if o is not None]) for i, _ in items]


#: The presets the kernel's warm-up runs, one per plant: the dashboard's default preset's plant first.
WARM_PRESETS = ("arm-test2", "vdp-test2")


def warm_scenarios() -> list[Scenario]:
    """Each of :data:`WARM_PRESETS` cut to 0.2 s and 400 samples: every step a run takes, in a moment;
    then, for each registered plug-in plant, the warm preset of its channel count on that plant (its
    default parameters and x(0)), which compiles the plug-in's kernel; and for each registered
    plug-in law, one of those per kernel it needs (one for both built-in plants, one per plug-in
    plant) with its runs under that law."""
    from .laws import all_laws  # noqa: PLC0415
    from .plant_types import PLANTS  # noqa: PLC0415
    from .presets import load_preset  # noqa: PLC0415

    out = []
    for name in WARM_PRESETS:
        sc = load_preset(name)
        out.append(replace(sc, t_final=0.2, options=replace(sc.options, max_samples=400)))
    for t in PLANTS.values():
        if t.builtin:
            continue
        base = next(sc for sc in out if sc.channels == t.channels)
        plant = Plant(kind=t.kind, params=t.defaults(), nominal=t.defaults())
        runs = tuple(replace(r, x0=t.x0) for r in base.runs)
        out.append(replace(base, name=f"warm-{t.kind}", plant=plant, runs=runs))
    per_kernel = [out[0]] + out[len(WARM_PRESETS):]
    for x in all_laws():
        if not x.builtin:
            out += [replace(sc, name=f"{sc.name}-{x.name}", runs=tuple(replace(r, controller=x.name, label=x.label)
                                                                       for r in sc.runs[:1]))
                    for sc in per_kernel]
    return out


def warm_kernel() -> float:
    """Compile (or load from numba's cache) the kernel and its Python-called helpers (the metrics
    fold among them): every run of :func:`warm_scenarios`. Dask workers run it when they join,
    ``ftsmc serve`` before its tabs simulate. Returns the seconds spent."""
    from .simulate import simulate_all  # noqa: PLC0415

    t0 = time.perf_counter()
    for sc in warm_scenarios():
        simulate_all(sc)
    return time.perf_counter() - t0


@functools.cache
def _kernel_warmup_class() -> type:
    from distributed.diagnostics.plugin import WorkerPlugin  # noqa: PLC0415 - imports distributed, ~0.4 s

    class KernelWarmup(WorkerPlugin):
        """Each worker compiles the kernels once, when it joins (numba's on-disk cache): the
        single-run kernel and the lockstep one."""

        name = "ftsmc-kernel-warmup"

        def setup(self, worker: Any) -> None:
            warm_kernel()
            from .lockstep import warm_lockstep  # noqa: PLC0415 - the tasks' lockstep groups run it

            warm_lockstep()

        def __reduce__(self) -> tuple[Callable[[], Any], tuple[()]]:
            # The class is made on first use (its base is distributed's); a worker rebuilds the
            # plugin by calling this module's kernel_warmup, which it imports by name.
            return kernel_warmup, ()

    return KernelWarmup


def kernel_warmup() -> Any:
    """The worker plugin that warms each worker's kernel (:func:`warm_kernel`) when it joins."""
    return _kernel_warmup_class()()


@functools.cache
def _plugin_files_class() -> type:
    from distributed.diagnostics.plugin import WorkerPlugin  # noqa: PLC0415

    class PluginFiles(WorkerPlugin):
        """The client's plug-in files (core/plugins.py), sent as text: each worker loads them when it
        joins (and at once, when the client registers this), before a task names a plug-in plant."""

        name = "ftsmc-plugin-files"

        def __init__(self, files: tuple[tuple[str, str], ...]) -> None:
            self.files = files

        def setup(self, worker: Any) -> None:
            load_plugin_files(self.files, Path(worker.local_directory) / "ftsmc-plugins")

        def __reduce__(self) -> tuple[Callable[..., Any], tuple[Any, ...]]:
            return plugin_files, (self.files,)

    return PluginFiles


def plugin_files(files: tuple[tuple[str, str], ...]) -> Any:
    """The worker plugin that loads ``files`` ((path, text) pairs) on each worker."""
    return _plugin_files_class()(files)


def load_plugin_files(files: tuple[tuple[str, str], ...], folder: Path) -> None:
    """Load each (path, text) plug-in here, in order (a worker's side of :func:`plugin_files`)."""
    from .plugins import load_plugin_text  # noqa: PLC0415

    for path, text in files:
        load_plugin_text(path, text, folder)


def run_dask(jobs, runs, client, chunk, progress, cancel, total) -> dict[int, list[_Outcome]]:
    """Evaluate ``jobs`` ((variant index, scenario) pairs) in Dask tasks of ``chunk`` variants each;
    ``progress`` and ``cancel`` as for :func:`~ftsmc.core.batch.run_batch`, from the calling thread."""
    from distributed import Event  # noqa: PLC0415

    batch_id = uuid.uuid4().hex
    event_name = f"ftsmc-cancel-{batch_id}"
    from .plugins import loaded_plugins  # noqa: PLC0415

    shipped = tuple((p.path, p.source) for p in loaded_plugins())
    if shipped:
        # before the warm-up and the tasks: a task's scenario names a plug-in plant only once it is loaded
        files = plugin_files(shipped)
        client.register_plugin(files, name=files.name)
    plugin = kernel_warmup()
    client.register_plugin(plugin, name=plugin.name)
    chunks = _chunks(jobs, chunk)
    futures = [client.submit(_dask_task, c, runs, event_name, key=f"ftsmc-batch-{batch_id}-{k}", pure=False)
               for k, c in enumerate(chunks)]
    size = {f.key: len(c) for f, c in zip(futures, chunks)}
    results: dict[int, list[_Outcome]] = {}
    pending = list(futures)
    done = 0
    try:
        while pending:
            # A future's state is kept current by the client's own event loop: polling it needs no
            # default client (distributed.wait does), so a client made with set_as_default=False works.
            time.sleep(POLL_S)
            states = [(f, f.done()) for f in pending]
            finished = [f for f, d in states if d]
            pending = [f for f, d in states if not d]
            for f in finished:
                results.update(f.result())  # re-raises a task's error here
                done += size[f.key]
            if finished and progress is not None:
                progress(total - len(jobs) + done, total)
            if cancel is not None and cancel():
                raise Cancelled("batch")
    except BaseException:
        Event(event_name, client=client).set()  # running tasks stop at their next poll
        client.cancel(futures)
        raise
    return results


def dask_threads(client: Any) -> int:
    """Worker threads of the cluster (sizes the default chunk)."""
    try:
        return max(1, sum(w.get("nthreads", 1) for w in client.scheduler_info()["workers"].values()))
    except Exception:  # noqa: BLE001 - a sizing hint only
        return 1

