"""A Dask scheduler that never answers, or has no workers, is one bounded, reported error (issue 20, item 12).

Before: distributed bounds the TCP connect but not its handshake, so ``--scheduler`` at a port that
accepts and never answers hung for ever, and a scheduler without workers held every task for ever.
Each call here runs under :func:`_within`, so the old code fails the test instead of hanging it.
"""

from __future__ import annotations

import io
import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from ftsmc.app.cli import main
from ftsmc.core.batch import BatchError, BatchPool, run_batch
from ftsmc.core.dask import SCHEDULER_TIMEOUT_ENV, dask_client
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.presets import load_preset

distributed = pytest.importorskip("distributed")

#: The timeout the tests give the scheduler, s; and what the call may take beyond it (the thread
#: that gives up, the CLI's own work on a loaded 2-core machine).
T = 1.0
SLACK = 6.0
# serial: every wait here is timed against T + SLACK
pytestmark = pytest.mark.serial


def _within(seconds: float, fn: Callable[[], Any]) -> Any:
    """``fn()``, which must return (or raise) within ``seconds``; a hang fails the test."""
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test's thread
            box["error"] = exc

    t = threading.Thread(target=run, daemon=True)
    t0 = time.monotonic()
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"still waiting after {seconds} s: the wait is not bounded"
    box["elapsed"] = time.monotonic() - t0
    if "error" in box:
        raise box["error"]
    return box["value"], box["elapsed"]


@pytest.fixture
def silent_port() -> Iterator[str]:
    """A TCP server on loopback that accepts every connection and never says a word."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.1)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    t.join()
    for c in held:
        c.close()
    srv.close()


@pytest.fixture(scope="module")
def empty_cluster() -> Iterator[Any]:
    """A real Dask scheduler on loopback (in this process) with no workers."""
    with distributed.LocalCluster(n_workers=0, processes=False, host="127.0.0.1", protocol="tcp",
                                  dashboard_address="127.0.0.1:0") as cluster:
        yield cluster


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    rc = main(list(argv), stdout=out, stderr=err)
    return rc, out.getvalue(), err.getvalue()


def _short(name: str = "vdp-test1", t_final: float = 0.05):
    return apply_overrides(load_preset(name), [f"t_final={t_final}"])


COMMANDS = {
    "sweep": ["sweep", "vdp-test1", "--n", "2", "--t-final", "0.05"],
    "map": ["map", "vdp-test1", "--t-final", "0.05", "--x", "alpha2=1:2:2", "--y", "beta2=1:2:2"],
    "tune": ["tune", "vdp-test1", "--t-final", "0.05", "--minimize", "settling_time", "--budget", "10"],
    "pareto": ["tune", "vdp-test1", "--t-final", "0.05", "--pareto", "settling_time,max_abs_u", "--budget", "10"],
    "worst": ["worst", "vdp-test3", "--t-final", "0.05", "--budget", "10"],
}


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_refuses_a_port_that_never_answers(command: str, silent_port: str, tmp_path) -> None:
    out = tmp_path / ("out.json" if command in ("tune", "worst") else "out")
    (rc, stdout, stderr), elapsed = _within(T + SLACK, lambda: _cli(
        *COMMANDS[command], "--out", str(out), "--scheduler", silent_port, "--scheduler-timeout", str(T)))
    assert rc == 2
    assert stderr == f"ftsmc: error: --scheduler {silent_port}: no Dask scheduler answered within {T:g} s\n"
    assert "Traceback" not in stderr and stdout == ""
    assert not out.exists()  # refused before anything ran or was written
    assert elapsed >= T * 0.9  # it did wait the timeout given, no less


def test_the_api_is_bounded_by_its_keyword_and_by_the_environment(silent_port: str, monkeypatch) -> None:
    sc = _short()
    with pytest.raises(BatchError, match=rf"^--scheduler {silent_port}: no Dask scheduler answered within 1 s$"):
        _within(T + SLACK, lambda: run_batch(sc, [["alpha2=2"]], scheduler=silent_port, scheduler_timeout=T))
    # without the keyword, $FTSMC_DASK_TIMEOUT (as set for the dashboard's $FTSMC_DASK_SCHEDULER) bounds it
    monkeypatch.setenv(SCHEDULER_TIMEOUT_ENV, "0.5")
    with pytest.raises(BatchError, match=r"no Dask scheduler answered within 0.5 s$"):
        _within(0.5 + SLACK, lambda: dask_client(silent_port))
    monkeypatch.setenv(SCHEDULER_TIMEOUT_ENV, "soon")
    with pytest.raises(BatchError, match=rf"^{SCHEDULER_TIMEOUT_ENV}: 'soon'; expected seconds"):
        dask_client(silent_port)
    # a bad value is no reason to refuse local threads
    assert run_batch(sc, [["alpha2=2"]]).status[0, 0] == "ok"


def test_a_closed_port_and_a_bad_address_are_one_line_each() -> None:
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        closed = f"tcp://127.0.0.1:{s.getsockname()[1]}"
    with pytest.raises(BatchError, match=rf"^--scheduler {closed}: no Dask scheduler answered: connection refused"):
        _within(T + SLACK, lambda: dask_client(closed, timeout=30))  # refused at once, not after 30 s
    rc, _, stderr = _cli(*COMMANDS["sweep"], "--scheduler", "nowhere", "--scheduler-timeout", "1")
    assert rc == 2 and stderr.startswith("ftsmc: error: --scheduler 'nowhere': not a scheduler address")
    assert stderr.count("\n") == 1


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e9"])
def test_a_timeout_that_is_no_bound_is_refused(value: str) -> None:
    rc, _, stderr = _cli(*COMMANDS["sweep"], "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", value)
    assert rc == 2
    assert stderr.startswith("ftsmc: error: --scheduler-timeout: ") and "expected seconds" in stderr


def test_a_scheduler_without_workers_is_a_reported_bounded_wait(empty_cluster, tmp_path) -> None:
    address = empty_cluster.scheduler_address
    assert address.startswith("tcp://127.0.0.1:")
    out = tmp_path / "sweep"
    (rc, stdout, stderr), elapsed = _within(T + SLACK, lambda: _cli(
        *COMMANDS["sweep"], "--out", str(out), "--scheduler", address, "--scheduler-timeout", str(T)))
    assert rc == 2
    lines = stderr.splitlines()
    assert lines[0] == f"ftsmc: {address} has no Dask worker yet; waiting up to {T:g} s for one to join"
    assert lines[1].startswith(f"ftsmc: error: --scheduler {address}: the scheduler answered but no worker "
                               f"joined within {T:g} s; start one (dask worker {address})")
    assert len(lines) == 2 and not out.exists()
    assert elapsed >= T * 0.9


def test_the_api_waits_for_a_worker_to_join_and_then_runs(empty_cluster) -> None:
    sc = _short()
    with pytest.raises(BatchError, match="no worker joined within 1 s"):
        _within(T + SLACK, lambda: run_batch(sc, [["alpha2=2"]], scheduler=empty_cluster.scheduler_address,
                                            scheduler_timeout=T))
    said: list[str] = []
    with BatchPool(empty_cluster.scheduler_address, timeout=30, report=said.append) as pool:
        box: dict[str, Any] = {}
        t = threading.Thread(target=lambda: box.update(res=run_batch(sc, [["alpha2=2"], ["alpha2=3"]], scheduler=pool)))
        t.start()
        deadline = time.monotonic() + 10
        while not said and time.monotonic() < deadline:
            time.sleep(0.05)
        assert said and "waiting up to 30 s" in said[0]
        assert t.is_alive()  # still waiting: no worker yet
        empty_cluster.scale(1)
        t.join(30)
        assert not t.is_alive()
    empty_cluster.scale(0)
    res = box["res"]
    assert list(res.status[:, 0]) == ["ok", "ok"] and res.scheduler == empty_cluster.scheduler_address
    np.testing.assert_array_equal(res.values, run_batch(sc, [["alpha2=2"], ["alpha2=3"]]).values)


def test_a_worker_address_is_not_taken_for_a_scheduler() -> None:
    with distributed.LocalCluster(n_workers=1, processes=False, host="127.0.0.1", protocol="tcp",
                                  dashboard_address="127.0.0.1:0") as cluster:
        worker = next(iter(cluster.workers.values())).address
        with pytest.raises(BatchError, match=rf"^--scheduler {worker}: answers as a Dask Worker, not as a Dask scheduler"):
            _within(T + SLACK, lambda: dask_client(worker, timeout=T))


def test_the_dashboards_cluster_from_its_environment_is_bounded_too(silent_port: str, monkeypatch) -> None:
    from tests.support.dash_tabs import served, tab, wait_until

    monkeypatch.setenv("FTSMC_DASK_SCHEDULER", silent_port)
    monkeypatch.setenv(SCHEDULER_TIMEOUT_ENV, str(T))
    with served("vdp-test1") as dash, tab(dash) as (client, app):
        app.model.set_timing(t_final=0.2)
        ex, tp = app.explore, app.tune
        ex.cells.value = 4
        tp.budget.value = 10
        t0 = time.monotonic()
        client.send({"type": "GuiUpdateMessage", "uuid": ex.draw._impl.uuid, "updates": {"value": True}})
        client.send({"type": "GuiUpdateMessage", "uuid": tp.start_button._impl.uuid, "updates": {"value": True}})
        for panel, said in ((ex, "Not drawn"), (tp, "Not tuned")):
            wait_until(lambda: said in panel.status.content, T + SLACK, f"{said}: the refusal")
            assert f"no Dask scheduler answered within {T:g} s" in panel.status.content
            assert not panel.running
        assert time.monotonic() - t0 < T + SLACK
