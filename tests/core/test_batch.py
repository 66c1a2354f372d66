"""The batch engine: statuses, order, equality with single runs, budget, cancellation, Dask."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from ftsmc.core import load_preset
from ftsmc.core.batch import METRIC_NAMES, BatchError, format_value, run_batch
from ftsmc.core.bounds import scenario_bounds
from ftsmc.core.metrics import METRICS, all_metrics
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.simulate import Cancelled, simulate


def _short(name: str, t_final: float = 0.5):
    return apply_overrides(load_preset(name), [f"t_final={t_final}"])


def test_statuses_and_reasons() -> None:
    sc = _short("vdp-test1")
    res = run_batch(sc, [["alpha2=1.5"], ["psi2=0.5"], {"alpha2": 1e6, "beta2": 1e6}, ["nonsense=1"]],
                    runs=["NFNTSMC"])
    assert list(res.status[:, 0]) == ["ok", "refused", "diverged", "refused"]
    assert res.reason[0, 0] == ""
    assert res.reason[1, 0] == "gains.psi2: 0.5 is not allowed; expected psi2 > 1"
    assert "diverged at t = " in res.reason[2, 0] and "exceeded" in res.reason[2, 0]
    assert res.reason[3, 0].startswith("nonsense: unknown name")
    # refused and diverged variants are never scored; their bounds still describe the gains asked for
    assert np.isnan(res.values[1]).all()
    assert np.isnan(res.value("iae", 0)[2]).all() and np.isfinite(res.value("bound_total", 0)[2]).all()
    assert list(res.variant_status()) == ["ok", "refused", "diverged", "refused"]


def test_each_variant_equals_its_single_run_bit_for_bit() -> None:
    sc = _short("arm-test1")
    variants = [{"alpha2": a, "beta4[1]": b} for a in (1.25, 3.0) for b in (0.5, 2.0)]
    res = run_batch(sc, variants, workers=2, chunk=1)
    assert res.runs == tuple(r.label for r in sc.runs)
    for i, v in enumerate(variants):
        one = apply_overrides(sc, [f"{k}={format_value(x)}" for k, x in v.items()])
        assert one.gains["beta4"][0] == sc.gains["beta4"][0] and one.gains["beta4"][1] == v["beta4[1]"]
        for r, run in enumerate(one.runs):
            m = all_metrics(simulate(one, run))
            for k, name in enumerate(METRICS):
                want = np.full(2, np.nan) if m[name] is None else np.asarray(m[name])
                np.testing.assert_array_equal(res.values[i, r, k], want)
            b = scenario_bounds(one, run.controller)
            assert list(res.value("bound_total", r)[i]) == [x.total for x in b]
    # the tidy table has one row per variant, run and channel, with the assigned values as columns
    csv = res.to_csv().splitlines()
    assert len(csv) == 1 + 4 * 3 * 2
    assert csv[0].split(",")[:5] == ["variant", "run", "channel", "alpha2", "beta4[1]"]
    assert csv[0].split(",")[7:] == list(METRIC_NAMES)


def test_threads_keep_the_variants_order() -> None:
    sc = _short("vdp-test1", 0.3)
    variants = [[f"x0={x},0"] for x in np.linspace(-3, 3, 9)]
    serial = run_batch(sc, variants, workers=1, runs=[0])
    pooled = run_batch(sc, variants, workers=2, chunk=2, runs=[0], progress=lambda d, t: None)
    np.testing.assert_array_equal(serial.values, pooled.values)
    assert serial.variants == pooled.variants


def test_progress_reaches_the_total_from_the_calling_thread() -> None:
    sc = _short("vdp-test1", 0.2)
    seen: list[tuple[int, int, str]] = []
    run_batch(sc, [[f"alpha2={a}"] for a in (1, 2, 3, 4, 5)], runs=[0], workers=2, chunk=1,
              progress=lambda d, t: seen.append((d, t, threading.current_thread().name)))
    assert seen[-1][:2] == (5, 5)
    assert [d for d, _, _ in seen] == sorted(d for d, _, _ in seen)
    assert {name for _, _, name in seen} == {threading.current_thread().name}


def test_bad_batches_fail_before_anything_runs() -> None:
    sc = load_preset("arm-test1")
    with pytest.raises(BatchError, match="steps"):
        run_batch(sc, [["alpha2=2"]] * 10, max_steps=100_000)
    with pytest.raises(BatchError, match="'fast' is not a run of arm-test1"):
        run_batch(sc, [["alpha2=2"]], runs=["fast"])
    with pytest.raises(BatchError, match="none given"):
        run_batch(sc, [])
    # the budget counts the steps of each variant, dt and t_final overrides included
    with pytest.raises(BatchError, match="steps"):
        run_batch(_short("vdp-test1", 0.1), [["dt=1e-6"]], max_steps=50_000)


@pytest.mark.serial  # a cancel timed to 1 s
def test_cancel_stops_a_batch_promptly() -> None:
    sc = load_preset("arm-test1")  # 3 x 50 001 steps per variant: about 40 s for the 200 variants
    variants = [[f"alpha2={1 + i / 100}"] for i in range(200)]
    asked = threading.Event()
    t_cancel = []
    done = []

    def cancel() -> bool:
        return asked.is_set()

    def progress(d: int, total: int) -> None:
        done.append(d)
        if d >= 1 and not asked.is_set():
            t_cancel.append(time.perf_counter())
            asked.set()

    with pytest.raises(Cancelled):
        run_batch(sc, variants, workers=2, progress=progress, cancel=cancel)
    stopped = time.perf_counter() - t_cancel[0]
    assert max(done) < len(variants)
    assert stopped < 1.0, f"the batch took {stopped:.3f} s to stop (bench/batch.py measures the 0.2 s target)"


def test_dask_equals_threads_bit_for_bit(dask_cluster) -> None:
    sc = _short("arm-test2", 0.4)
    variants = [{"alpha2": a, "x0": [x, 0.5, 0.0, 0.0]} for a in (1.0, 2.5) for x in (-1.0, 2.0)]
    variants += [["psi1=1"], {"alpha2": 1e7, "beta2": 1e7}]
    local = run_batch(sc, variants, workers=2)
    remote = run_batch(sc, variants, scheduler=dask_cluster, chunk=2)
    assert remote.scheduler.startswith("tcp://127.0.0.1:")
    np.testing.assert_array_equal(local.values, remote.values)
    assert (local.status == remote.status).all() and (local.reason == remote.reason).all()
    assert list(remote.variant_status()) == ["ok"] * 4 + ["refused", "diverged"]
    # an address works as well as a client
    again = run_batch(sc, variants[:2], scheduler=dask_cluster.scheduler.address, runs=[0])
    np.testing.assert_array_equal(again.values[:, 0], local.values[:2, 0])


@pytest.mark.serial  # timed to 1.5 s
def test_dask_cancel_returns_promptly(dask_cluster) -> None:
    sc = load_preset("arm-test1")
    variants = [[f"alpha2={1 + i / 100}"] for i in range(40)]
    # The timing is of the cancel, not of a cluster's first batch (its workers import the kernel
    # then): the module's earlier tests used to warm it, which this test no longer runs after.
    run_batch(_short("arm-test1", 0.1), variants[:2], scheduler=dask_cluster, chunk=1)
    t0 = time.perf_counter()
    with pytest.raises(Cancelled):
        run_batch(sc, variants, scheduler=dask_cluster, chunk=10, cancel=lambda: time.perf_counter() - t0 > 0.5)
    assert time.perf_counter() - t0 < 1.5
    # the cluster is free again: a new batch runs to the end
    res = run_batch(_short("vdp-test1", 0.1), [["alpha2=2"]], scheduler=dask_cluster)
    assert res.status[0, 0] == "ok"


def test_unreachable_scheduler_is_one_clear_error() -> None:
    pytest.importorskip("distributed")
    with pytest.raises(BatchError, match="^--scheduler tcp://127.0.0.1:9: no Dask scheduler answered: connection refused"):
        from ftsmc.core.dask import dask_client

        dask_client("tcp://127.0.0.1:9", timeout=1)


def test_every_kind_of_variant_is_a_single_run_bit_for_bit() -> None:
    sc = _short("arm-test2", 0.3)
    variants = [["plant.params.m2=2.0"], ["disturbance.amp=1.5,0.5"], ["disturbance.freq_hz=2"], ["dt=2e-4"],
                ["x0=0.5,1.0,0.1,0.0"], ["init.v=2"], ["alpha4[0]=3", "options.noise_std=0.01"]]
    res = run_batch(sc, variants, runs=[0], workers=2, chunk=1)
    assert list(res.variant_status()) == ["ok"] * len(variants)
    for i, v in enumerate(variants):
        one = apply_overrides(sc, v)
        m = all_metrics(simulate(one, one.runs[0]))
        for k, name in enumerate(METRICS):
            np.testing.assert_array_equal(res.values[i, 0, k], np.asarray(m[name], dtype=float), err_msg=f"{v} {name}")
    assert res.steps == sum(apply_overrides(sc, v).n_steps + 1 for v in variants)


def test_importing_ftsmc_does_not_import_dask() -> None:
    """The cluster extra is optional and costs about a second to import: only a Dask run loads it."""
    import subprocess
    import sys

    code = "import sys, ftsmc, ftsmc.core.batch; print('distributed' in sys.modules, 'dask' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_a_shared_gate_holds_one_slot_per_kernel_chunk_and_gives_them_all_back() -> None:
    class Gate:
        def __init__(self) -> None:
            self.sem = threading.Semaphore(1)
            self.lock = threading.Lock()
            self.held = self.most = self.grants = 0

        def acquire(self, owner) -> None:
            self.sem.acquire()
            with self.lock:
                self.held += 1
                self.grants += 1
                self.most = max(self.most, self.held)

        def release(self, owner) -> None:
            with self.lock:
                self.held -= 1
            self.sem.release()

    sc = _short("vdp-test1", 1.2)  # 12 001 steps: three kernel chunks a run
    gate = Gate()
    variants = [[f"alpha2={a}"] for a in (1, 2, 3, 4)]
    gated = run_batch(sc, variants, runs=[0], workers=2, share=gate, owner="tab")
    free = run_batch(sc, variants, runs=[0], workers=2)
    np.testing.assert_array_equal(gated.values, free.values)
    assert gate.most == 1 and gate.held == 0 and gate.grants == 4 * 3
