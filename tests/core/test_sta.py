"""The super-twisting law (``controller: sta``): the kernel against the plain-Python reference, its
chattering against the sign law's on vdp-test2, the law-state row (zero for every other law), no
Theorem 2 verdict, and the CLI's ``--set controller=sta`` / ``--add sta`` with the labels following."""

from __future__ import annotations

import io
import json
from dataclasses import replace

import numpy as np
import pytest

from bench.reference import simulate_reference
from ftsmc.core import load_preset, simulate
from ftsmc.core.controllers import law_state_rate
from ftsmc.core.laws import LAWS, law
from ftsmc.core.layout import CONTROLLER_IDS, N_SIGNALS, OK, SIG_S, STA, STA_K2, X_W, gains_of
from ftsmc.core.metrics import all_metrics
from ftsmc.core.model import GAIN_SPEC_BY_NAME, Run, Scenario
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.simulate import initial_state, pack, pack_flags, step_kernel
from ftsmc.core.trace import Trace

#: The tolerance tests/core/test_kernel_reference.py uses: rtol of each signal's own scale.
RTOL = 1e-9
COMPARED = ("x1", "x2", "s", "u", "e1", "e2", "D", "D_hat", "xd1", "xd2")
#: STA's reaching time and the sign law's may differ by at most this factor on vdp-test2 (measured: 0.914 s
#: against 0.956 s).
REACH_FACTOR = 1.5
#: STA's chattering must be below the sign law's by at least this factor (measured: ~4000).
CHATTER_RATIO = 100.0


def _sta(run: Run) -> Run:
    return replace(run, controller="sta", label=f"STA {run.label}")


def _close(tr: Trace, ref, name: str) -> None:
    a, b = tr[name], ref[name][:: int(tr.meta["stride"])]
    scale = np.max(np.abs(b), axis=0)
    tol = RTOL * np.where(scale > 0.0, scale, 1.0)
    assert np.all(np.max(np.abs(a - b), axis=0) <= tol), (name, np.max(np.abs(a - b), axis=0), tol)


@pytest.mark.parametrize("name", ["vdp-test2", "arm-test2"])
def test_sta_matches_the_plain_python_reference(name: str) -> None:
    """Every recorded step of the kernel's STA equals bench/reference.py's, with and without the observer."""
    sc = replace(load_preset(name), t_final=0.3)
    for run in sc.runs[:2]:
        run = _sta(run)
        tr, ref = simulate(sc, run), simulate_reference(sc, run)
        assert tr.ok, tr.message
        for signal in COMPARED:
            _close(tr, ref, signal)


def test_the_integral_term_matters() -> None:
    """Dropping w (k2 = 0 in effect) changes u far beyond the reference tolerance: the comparison
    above checks the law's state, not only its memoryless part."""
    sc = replace(load_preset("vdp-test2"), t_final=0.3)
    run = _sta(sc.runs[1])
    a = simulate(sc, run)
    b = simulate(apply_overrides(sc, ["sta_k2=1e-9"]), run)
    assert np.max(np.abs(a["u"] - b["u"])) > 1e-3


def _final_state(sc: Scenario, run: Run) -> np.ndarray:
    """The kernel's resumable state X after the whole run (simulate keeps it to itself)."""
    pk = pack(sc)
    n = sc.n_steps + 1
    rows = n // pk.stride + 2
    out, tout = np.zeros((N_SIGNALS, rows, sc.channels)), np.zeros(rows)
    X = initial_state(run, pk)
    status, done, _ = step_kernel(pk, CONTROLLER_IDS[run.controller], pack_flags(sc, run), X, 0, sc.dt, n, False,
                                  pk.stride, pk.noise, out, tout)
    assert status == OK and done == n
    return X


@pytest.mark.parametrize("controller", [x.name for x in LAWS])
def test_the_law_state_row(controller: str) -> None:
    """X_W stays 0.0 for a law with no state (their traces stay bit-identical: bench/trace_digest.py);
    STA's w learns -D: sliding, s' = -k1 |s|^(1/2) sign(s) + w + D stays near 0 and w moves in
    steps of Ts k2, so |w + D| is a few such steps (t = 2.5 s: D = -3 sin(pi/4) = -2.12)."""
    sc = replace(load_preset("vdp-test2"), t_final=2.5)
    run = replace(sc.runs[1], controller=controller)
    X = _final_state(sc, run)
    if law(controller).state:
        d_end = simulate(sc, run)["D"][-1, 0]
        assert abs(d_end) > 2.0
        assert abs(X[X_W, 0] + d_end) < 3.0 * sc.ts * sc.gain("sta_k2"), (X[X_W, 0], d_end)
    else:
        assert np.all(X[X_W] == 0.0)
    g = gains_of(pack(sc).G, 0)
    for s in (-2.0, -1e-6, 0.0, 1e-6, 2.0):
        rate = law_state_rate(CONTROLLER_IDS[controller], s, 0.3, g)
        assert rate == (-g[STA_K2] * np.sign(s) if CONTROLLER_IDS[controller] == STA else 0.0)


def test_w_is_one_euler_step_of_minus_k2_sign_s_per_sample() -> None:
    """w starts at 0, moves by exactly -Ts k2 sign(s_k) at each controller sample k and is held
    in between (vdp-1khz-adc: Ts = 10 dt), also when the run is advanced one plant step at a time."""
    sc = apply_overrides(load_preset("vdp-1khz-adc"), ["controller=sta", "sta_k2=7"])
    run, pk = sc.runs[1], pack(sc)
    ns = int(round(sc.ts / sc.dt))
    assert ns == 10
    X = initial_state(run, pk)
    assert X[X_W, 0] == 0.0
    n = 3 * ns
    out, tout = np.zeros((N_SIGNALS, n, 1)), np.zeros(n)
    flags = pack_flags(sc, run)
    for k in range(n):
        before = X[X_W, 0]
        status, done, _ = step_kernel(pk, STA, flags, X, k, sc.dt, 1, True, 1, pk.noise, out, tout, row0=k)
        assert status == OK and done == 1
        s_k = out[SIG_S, k, 0]  # the s the controller computed at its last sample (held)
        expected = before - sc.ts * 7.0 * np.sign(s_k) if k % ns == 0 else before
        assert X[X_W, 0] == pytest.approx(expected, rel=1e-12, abs=0.0), k
    assert X[X_W, 0] != 0.0


def test_the_sta_gains_do_not_touch_the_other_laws() -> None:
    sc = replace(load_preset("vdp-test2"), t_final=1.0)
    for run in (sc.runs[0], replace(sc.runs[1], controller="smc")):
        a = simulate(sc, run)
        b = simulate(apply_overrides(sc, ["sta_k1=30", "sta_k2=70"]), run)
        for name in a.signals:
            assert a[name].tobytes() == b[name].tobytes(), name


def test_sta_chatters_far_less_than_the_sign_law_on_vdp_test2() -> None:
    """Chattering (RMS of u above 20 Hz, second half) and reaching time at dt = 1e-4, the gains of
    docs/paper-notes.md ("Super-twisting"): SMC smc_k = 5 against STA at its defaults."""
    sc = apply_overrides(load_preset("vdp-test2"), ["smc_k=5", "smc_eps=0.05"])
    assert sc.dt == 1e-4
    x0 = sc.runs[0].x0
    m = {c: all_metrics(simulate(sc, Run(c, c, False, x0))) for c in ("smc", "sta")}
    smc, sta = (float(np.asarray(m[c]["chattering"])[0]) for c in ("smc", "sta"))
    assert sta * CHATTER_RATIO < smc, (sta, smc)
    t_smc, t_sta = (float(np.asarray(m[c]["reaching_time"])[0]) for c in ("smc", "sta"))
    assert np.isfinite(t_sta) and t_smc / REACH_FACTOR <= t_sta <= REACH_FACTOR * t_smc, (t_sta, t_smc)


def test_sta_is_a_registered_law_with_gains_and_no_theorem2_bound() -> None:
    x = law("sta")
    assert (x.label, x.id, x.surface_family, x.has_theorem2_bounds, x.state) == ("STA", STA, "linear", False, ("w",))
    assert x.gains == ("smc_c", "sta_k1", "sta_k2")
    for name in ("sta_k1", "sta_k2"):
        spec = GAIN_SPEC_BY_NAME[name]
        assert spec.default is not None and spec.contains(spec.default)
    # Levant's condition against vdp-test2's |d'| <= 3 (0.5 pi) + 0.5 (2 pi) = 7.85 holds at the defaults.
    big_l = 3 * 0.5 * np.pi + 0.5 * 2 * np.pi
    assert GAIN_SPEC_BY_NAME["sta_k1"].default >= 1.5 * np.sqrt(big_l)
    assert GAIN_SPEC_BY_NAME["sta_k2"].default >= 1.1 * big_l
    from ftsmc.app.dashboard.model.ranges import GAIN_GROUPS, RANGES

    assert any(names == ("sta_k1", "sta_k2") for _, _, names in GAIN_GROUPS)
    assert RANGES["sta_k2"].lo < 9.0 < RANGES["sta_k2"].hi


def test_cli_set_controller_sta_labels_and_verdict() -> None:
    from ftsmc.app.cli import main

    out, err = io.StringIO(), io.StringIO()
    assert main(["run", "vdp-test2", "--t-final", "2", "--set", "controller=sta", "--set", "sta_k1=5",
                 "--json"], stdout=out, stderr=err) == 0, err.getvalue()
    runs = json.loads(out.getvalue())["runs"]
    assert [r["label"] for r in runs] == ["STA-ADO", "STA"]
    assert all(r["controller"] == "sta" for r in runs)
    for r in runs:
        assert r["metrics"]["bound_reaching"] is None and r["metrics"]["bound_total"] is None
        assert r["verdict"]["reaching"] == "n/a"

    out = io.StringIO()
    assert main(["run", "vdp-test2", "--t-final", "2", "--add", "smc,sta"], stdout=out, stderr=io.StringIO()) == 0
    table = out.getvalue()
    sta_row = next(line for line in table.splitlines() if line.startswith("STA "))
    assert " sta " in sta_row and "n/a" in sta_row and "pass" not in sta_row
    # its failed premises (no observer against D) are listed under n/a, not as a voided bound
    assert "  [STA] n/a: Theorem 2 does not cover STA; of its premises these did not hold: D cancelled" in table
    assert "[STA] no verdict" not in table and "[SMC] no verdict" not in table

    err = io.StringIO()
    assert main(["run", "vdp-test2", "--set", "sta_k2=0"], stdout=io.StringIO(), stderr=err) == 2
    assert err.getvalue().count("\n") == 1 and "sta_k2" in err.getvalue()


@pytest.mark.parametrize("preset", ["vdp-1khz-adc", "arm-test2"])
def test_live_chunks_carry_w_over(preset: str) -> None:
    """Live mode keeps w in the resumable state: chunks that end between samples give the whole run."""
    from ftsmc.core.live import LiveRun

    sc = apply_overrides(load_preset(preset), ["t_final=0.5", "controller=sta"])
    run = sc.runs[0]
    whole = simulate(replace(sc, options=replace(sc.options, max_samples=10**6)), run)
    live = LiveRun(sc, run)
    sizes = (1, 13, 997, sc.n_steps - 1 - 13 - 997)
    parts = [live.advance(n) for n in sizes]
    assert live.X[X_W].any()
    for name in ("s", "u", "x1", "D_hat"):
        got = np.concatenate([p[1][name] for p in parts])
        assert np.array_equal(got, whole[name][: got.shape[0]]), name


@pytest.mark.parametrize("assignment", ["sta_k1=0", "sta_k1=-1", "sta_k2=0", "sta_k2=-3", "sta_k1=nan"])
def test_the_gains_must_be_positive(assignment: str) -> None:
    from ftsmc.core.scenario import ScenarioError

    with pytest.raises(ScenarioError) as exc:
        apply_overrides(load_preset("vdp-test2"), [assignment])
    message = str(exc.value)
    assert assignment.split("=")[0] in message and "\n" not in message


def test_the_dashboard_offers_sta_without_an_observer_variant() -> None:
    from ftsmc.app.dashboard.model.state import variants
    from ftsmc.app.views.phase import rival_laws

    labels = [v.label for v in variants()]
    assert "STA" in labels and "STA-ADO" not in labels  # the paper compares no STA with the observer
    assert [(v.controller, v.observer) for v in variants() if v.label == "STA"] == [("sta", False)]
    assert "sta" not in [x.name for x in rival_laws()]  # its surface is the linear one SMC draws


def test_the_phase_view_draws_the_linear_surface_for_sta() -> None:
    from ftsmc.app.views.phase import phase_figure

    sc = apply_overrides(load_preset("vdp-test2"), ["t_final=1", "controller=sta"])
    fig = phase_figure(sc, [simulate(sc, r) for r in sc.runs])
    lines = [t for t in fig.data if t.name and t.name.endswith("(linear)")]
    assert len(lines) == 1
    assert np.allclose(lines[0].y, -sc.gain("smc_c") * np.asarray(lines[0].x))


def test_the_metrics_tab_says_n_a_for_sta() -> None:
    from ftsmc.app.views.metrics import metrics_html

    sc = apply_overrides(load_preset("vdp-test2"), ["t_final=2", "controller=sta"])
    html = metrics_html(sc, [simulate(sc, r) for r in sc.runs])
    assert "<b>STA</b>: n/a: Theorem 2 does not cover STA; of its premises these did not hold" in html
    assert "STA</b>: no verdict" not in html and ">pass<" not in html
