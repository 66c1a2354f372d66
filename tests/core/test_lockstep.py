"""The lockstep batch kernel against the single-run kernel (the reference), bit for bit."""

from __future__ import annotations

import hashlib
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest

from ftsmc.core import batch, load_preset
from ftsmc.core.gainmap import coarse_cells, parse_axis, run_map, run_map_refined
from ftsmc.core.laws import LAW_NAMES
from ftsmc.core.lockstep import covers, group_key, simulate_lockstep
from ftsmc.core.metrics import StepMetrics
from ftsmc.core.model import Scenario
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.simulate import Cancelled, pack, simulate

#: Gains each variant sets: one per law family, so that every law's runs differ from one another.
VARIANTS = (
    {"alpha2": 1.5, "beta2": 0.7, "smc_k": 2.0, "sta_k1": 3.0},
    {"alpha2": 4.0, "beta2": 3.0, "smc_c": 3.0, "sta_k2": 4.0, "alpha4": 3.0},
    {"alpha2": 2.5, "beta2": 5.0, "smc_eps": 0.05, "psi2": 1.5},
)


def _variants(sc: Scenario) -> list[Scenario]:
    return [apply_overrides(sc, [f"{k}={x}" for k, x in v.items()]) for v in VARIANTS]


def _assert_equal_metrics(ref: StepMetrics, got: StepMetrics, what: str) -> None:
    for f in fields(StepMetrics):
        a, b = getattr(ref, f.name), getattr(got, f.name)
        if isinstance(a, np.ndarray):
            assert a.tobytes() == b.tobytes(), f"{what}: {f.name} {a} != {b}"
        else:
            assert a == b, f"{what}: {f.name} {a} != {b}"


def _check(scenarios: list[Scenario], controller: str, observer: bool, x0s=None) -> None:
    items = []
    for j, sc in enumerate(scenarios):
        run = replace(sc.runs[0], controller=controller, observer=observer)
        if x0s is not None:
            run = replace(run, x0=x0s[j])
        items.append((sc, run, pack(sc)))
    assert all(covers(sc, run) for sc, run, _ in items)
    assert len({group_key(sc, run, pk) for sc, run, pk in items}) == 1
    got = simulate_lockstep(items)
    for (sc, run, pk), res in zip(items, got, strict=True):
        tr = simulate(sc, run, pk)
        what = f"{sc.name} {controller} observer={observer} x0={run.x0}"
        assert (res.status, res.steps) == (tr.meta["status_code"], tr.meta["steps"]), what
        assert isinstance(tr.step_metrics, StepMetrics)
        if res.status == 0:
            _assert_equal_metrics(tr.step_metrics, res.metrics, what)


@pytest.mark.parametrize("preset", ["vdp-test2", "arm-test2"])
@pytest.mark.parametrize("observer", [False, True])
def test_every_law_equals_the_single_run_kernel(preset: str, observer: bool) -> None:
    # vdp-test2 has a disturbance, arm-test2 a disturbance and a desired trajectory: the shared signals count.
    sc = apply_overrides(load_preset(preset), ["t_final=0.15"])
    scs = _variants(sc)
    x0s = [sc.runs[0].x0, sc.runs[0].x0, tuple(0.5 * x for x in sc.runs[0].x0)]  # x0 differs too
    for law in LAW_NAMES:
        _check(scs, law, observer, x0s)


def test_options_load_change_and_printed_forms() -> None:
    # The load change switches the plant's parameters at t_load (the reference's true-model branch
    # then), and the printed forms of (55)/(36)/(60) take the kernel's other branches.
    sc = apply_overrides(load_preset("arm-load"), ["t_final=2.02", "options.reaching_as_printed=true",
                                                    "options.coriolis_as_printed=true",
                                                    "options.lambda_form=difference",
                                                    "options.disturbance_input=acceleration"])
    _check(_variants(sc)[:2], "nfntsmc", True)
    vdp = apply_overrides(load_preset("vdp-test1"), ["t_final=0.1", "options.omega_dot_as_printed=true",
                                                     "options.feedforward_as_printed=true", "plant.params.a=2.5"])
    _check(_variants(vdp), "fntsmc", True)  # the simulated plant is not the nominal model


def test_a_diverging_run_stops_alone_with_the_reference_status_and_step() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.5"])
    scs = [apply_overrides(sc, ["alpha2=1e6", "beta2=1e6"]), apply_overrides(sc, ["alpha2=2"])]
    items = [(s, s.runs[0], pack(s)) for s in scs]
    got = simulate_lockstep(items)
    assert got[0].status != 0 and got[1].status == 0
    _check(scs, "nfntsmc", False)


def test_chunks_give_the_same_numbers_and_cancel_stops() -> None:
    sc = apply_overrides(load_preset("arm-test1"), ["t_final=0.1"])
    items = [(s, s.runs[0], pack(s)) for s in _variants(sc)]
    whole = simulate_lockstep(items)
    chunked = simulate_lockstep(items, cancel=lambda: False, chunk=333)
    for a, b in zip(whole, chunked, strict=True):
        assert (a.status, a.steps) == (b.status, b.steps)
        _assert_equal_metrics(a.metrics, b.metrics, "chunked")
    calls = []

    def cancel() -> bool:
        calls.append(1)
        return len(calls) >= 2

    with pytest.raises(Cancelled):
        simulate_lockstep(items, cancel=cancel, chunk=100)
    assert len(calls) == 2  # asked after each chunk, stopped at the second


def test_the_real_loop_is_not_covered() -> None:
    sc = load_preset("vdp-1khz-adc")
    assert not covers(sc, sc.runs[0])
    assert covers(load_preset("vdp-test1"), load_preset("vdp-test1").runs[0])


def test_the_map_equals_the_per_run_map(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = apply_overrides(load_preset("vdp-test2"), ["t_final=0.3"])
    x, y = parse_axis("alpha2=0.5:5:4"), parse_axis("beta2=0.2:6:3:log", "--y")
    fast = run_map(sc, x, y, run="NFNTSMC-ADO", workers=2)
    monkeypatch.setattr(batch, "LOCKSTEP_MIN", 10**9)  # every cell through the per-run kernel
    slow = run_map(sc, x, y, run="NFNTSMC-ADO", workers=2)
    assert fast.batch.values.tobytes() == slow.batch.values.tobytes()
    assert fast.batch.status.tolist() == slow.batch.status.tolist()
    assert fast.batch.steps == slow.batch.steps


def test_a_map_with_diverged_and_uncovered_cells_equals_the_per_run_map(monkeypatch: pytest.MonkeyPatch) -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.2"])
    variants = [{"alpha2": a, "beta2": b} for a in (1.0, 2.0, 3.0, 1e6) for b in (1.0, 2.0, 1e6)]
    variants += [{"alpha2": 2.0, "dt": 2e-4}, {"psi2": 0.5}]  # its own group (one run: per run), refused
    fast = batch.run_batch(sc, variants, runs=["NFNTSMC", "FNTSMC"], workers=2)
    monkeypatch.setattr(batch, "LOCKSTEP_MIN", 10**9)
    slow = batch.run_batch(sc, variants, runs=["NFNTSMC", "FNTSMC"], workers=2)
    assert "diverged" in fast.status.ravel().tolist() and "refused" in fast.status.ravel().tolist()
    assert fast.values.tobytes() == slow.values.tobytes()
    assert fast.status.tolist() == slow.status.tolist() and fast.reason.tolist() == slow.reason.tolist()
    assert fast.steps == slow.steps


def test_the_refined_map_equals_the_map_and_its_coarse_pass_spans_the_grid() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.2"])
    x, y = parse_axis("alpha2=0.5:5:5"), parse_axis("beta2=0.2:6:4", "--y")
    seen = []
    done = []
    refined = run_map_refined(sc, x, y, on_coarse=seen.append, progress=lambda d, n: done.append((d, n)), workers=2)
    whole = run_map(sc, x, y, workers=2)
    assert refined.batch.values.tobytes() == whole.batch.values.tobytes()
    assert refined.batch.variants == whole.batch.variants and refined.batch.steps == whole.batch.steps
    keep = coarse_cells(5, 4)
    assert np.flatnonzero(keep.any(axis=1)).tolist() == [0, 2, 3] and keep.sum() == 9  # the last row too
    assert np.flatnonzero(keep.any(axis=0)).tolist() == [0, 2, 4]
    (coarse,) = seen
    assert coarse.shape == (4, 5) and coarse.batch.variants == whole.batch.variants
    grid, full = coarse.grid("iae"), whole.grid("iae")
    assert grid[keep].tobytes() == full[keep].tobytes()  # the coarse cells are already the map's
    assert grid[1, 1] == full[0, 0] and grid[1, 3] == full[0, 2]  # the others show a coarse neighbour
    assert done[-1] == (20, 20) and [d for d, _ in done] == sorted(d for d, _ in done)


def test_the_cache_is_keyed_on_every_inlined_source() -> None:
    from ftsmc.core import controllers, functions, kernel, laws, layout, lockstep, metrics, observer, plants
    from ftsmc.core.jitcache import source_stamp

    digest = hashlib.sha256()
    for module in (lockstep, controllers, functions, kernel, laws, layout, metrics, observer, plants):
        digest.update(Path(module.__file__).read_bytes())
    assert source_stamp(lockstep.run_lockstep) == ("sources", digest.hexdigest())
