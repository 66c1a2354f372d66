"""The tour's computed facts: every number a step's text quotes, by running the code.

Each ``facts_*`` function returns the :class:`~ftsmc.app.dashboard.tour.model.Facts` of one step
(:mod:`ftsmc.app.dashboard.tour.steps`): simulations of the scenario exactly as the dashboard shows
it (:func:`~ftsmc.app.dashboard.tour.model.shown`), Theorem 2's bounds, the paper's functions, and
the fixed-time sweep (:func:`sweep`). The overrides a step and its facts share (a far initial
state, the printed formulas) are named here once.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

import numpy as np

from ftsmc.app.dashboard.panels.timeseries import observer_converged_time, unit_of
from ftsmc.app.dashboard.tour.model import Facts, Shown, Version, once, shown
from ftsmc.app.views.bounds import channel_bounds
from ftsmc.core.batch import run_batch
from ftsmc.core.bounds import lemma1_bound
from ftsmc.core.functions import omega0_coeffs, omega0_prime, omega1_prime, omega_coeffs
from ftsmc.core.metrics import CHATTER_FROM, F_CUT, S_TOL, chattering, entered_and_kept, observer_rmse, zero_time
from ftsmc.core.model import Scenario, Signal
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.plants import free_swing_energy_drift
from ftsmc.core.presets import load_preset
from ftsmc.core.scenario import scenario_to_dict
from ftsmc.core.simulate import simulate, simulate_all
from ftsmc.core.trace import Trace
from ftsmc.core.worst import ddot_bound


def f3(x: float) -> str:
    """Three decimals (times in s)."""
    return "n/a" if not math.isfinite(x) else f"{x:.3f}"


def t3(x: float) -> str:
    """A measured time in s: "never" when the signal does not enter and stay (the dwell rule)."""
    return "never" if math.isnan(x) else f"{f3(x)} s"


def g3(x: float) -> str:
    """Three significant digits."""
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


def pct(x: float) -> str:
    return f"{100 * x:.0f}"


def _num(x: float) -> str:
    return f"{x:g}"


def signal_text(sig: Signal, channel: int = 0, var: str = "t") -> str:
    """A channel's terms as the paper writes them: ``3 sin(0.5πt) + 0.5 sin(2πt)``."""
    parts = []
    for term in sig[channel]:
        if term.kind in ("sin", "cos"):
            w = 2 * term.freq_hz  # angular frequency in units of π
            arg = ("π" if w == 1 else f"{_num(w)}π") + var
            if term.phase:
                arg += f" + {_num(term.phase)}"
            parts.append(f"{_num(term.amp)} {term.kind}({arg})")
        elif term.kind == "exp":
            parts.append(f"{_num(term.amp)} e^(−{_num(term.rate)}{var})")
        else:
            parts.append(_num(term.amp))
    return " + ".join(parts).replace("+ -", "− ") if parts else "0"


def state_text(x: tuple[float, ...]) -> str:
    return "(" + ", ".join(_num(v) for v in x) + ")"


#: Times after which the observer, chattering and offset numbers are taken (past the transient).
OBS_FROM = 1.0
STEADY_FROM = 2.0
#: The window after the load change in which its effect is measured.
LOAD_WINDOW = 2.0
#: Energy check of (60): free swing duration.
SWING_SECONDS = 3.0


def _time_below(tr: Trace, name: str, limit: float, channel: int = 0, t_from: float = 0.0) -> float:
    """First time >= t_from after which |signal| <= limit holds to the end."""
    keep = tr.t >= t_from
    return float(entered_and_kept(tr.t[keep], np.abs(tr[name][keep][:, [channel]]) <= limit)[0])


def _max_after(tr: Trace, name: str, t_from: float, channel: int = 0, t_to: float = math.inf) -> float:
    keep = (tr.t >= t_from) & (tr.t <= t_to)
    return float(np.abs(tr[name][keep, channel]).max())


# ---------------------------------------------------------------------------------------------
# The fixed-time sweep: reaching and settling time against the distance of the initial state


SWEEP_PRESET = "vdp-test3"
#: Magnitudes |x1(0)| of the sweep over three decades, in two directions of the phase plane (26
#: initial states); above about 10 the sampled NFNTSMC diverges at the preset's dt (:func:`largest_x0`).
SWEEP_RADII = tuple(float(r) for r in np.geomspace(1e-2, 10.0, 13))
SWEEP_DIRECTIONS = ((1.0, 0.0), (-0.8, 0.6))
#: The finite-time comparison. (37) cannot lose its fixed-time term within the paper's conditions
#: (psi2 > 1, alpha2 > 0, which the gain specs enforce: psi2 = 1 is refused), so the comparison is
#: the super-twisting law on the classical surface, whose reaching time grows with |s(0)|.
FINITE_LAW = "sta"
FINITE_TIME = ("runs=" + json.dumps([{"label": "STA", "controller": FINITE_LAW, "observer": False, "x0": [1.0, 0.0]}]),)
#: The sweep's duration and recording (shared by the sweep and the search for the largest state).
_SWEEP_BASE = ("t_final=6", "options.max_samples=3000")


@dataclass(frozen=True)
class Sweep:
    norm: np.ndarray  # |x(0)|
    reaching: np.ndarray
    settling: np.ndarray
    status: tuple[str, ...]
    bound_reaching: float
    bound_total: float


def _sweep_scenario(overrides: tuple[str, ...]) -> Scenario:
    return apply_overrides(load_preset(SWEEP_PRESET), [*_SWEEP_BASE, *overrides])


@once
def sweep(overrides: tuple[str, ...] = ()) -> Sweep:
    """The sweep's initial states simulated with the scenario's first run (NFNTSMC-ADO by default;
    :data:`FINITE_TIME` for the finite-time law, which has no Theorem 2 bound: nan)."""
    sc = _sweep_scenario(overrides)
    states = [(r * a, r * b) for a, b in SWEEP_DIRECTIONS for r in SWEEP_RADII]
    res = run_batch(sc, [{"x0": x0} for x0 in states], runs=[0])
    ctrl = sc.runs[0].controller
    b = channel_bounds(sc, 0, ctrl) if ctrl == "nfntsmc" else None
    return Sweep(
        norm=np.array([math.hypot(*x) for x in states]),
        reaching=res.value("reaching_time", 0)[:, 0],
        settling=res.value("settling_time", 0)[:, 0],
        status=tuple(res.status[:, 0]),
        bound_reaching=b.reaching if b else math.nan,
        bound_total=b.total if b else math.nan,
    )


#: The search for the largest initial state: |x1(0)| from LIMIT_LO (known to run) to LIMIT_HI,
#: halved in log scale LIMIT_STEPS times (LIMIT_HI/LIMIT_LO = 100: within 100^(1/2^9) - 1 < 1 %).
LIMIT_LO, LIMIT_HI, LIMIT_STEPS = 1.0, 100.0, 9
#: Each run of the search lasts twice T* + T_r (about 1 s: on the surface by then, whatever the start).
LIMIT_T_FINAL = 2.0


@dataclass(frozen=True)
class Limit:
    largest: float  # the largest |x1(0)| found that runs (status ok, on the surface in time)
    smallest_failed: float  # the smallest found that does not
    failed_status: str  # how that one failed (e.g. "diverged")
    dt: float


def _runs_ok(sc: Scenario, x1: float) -> tuple[bool, str]:
    res = run_batch(sc, [{"x0": (x1, 0.0)}], runs=[0])
    status = str(res.status[0, 0])
    return status == "ok" and bool(np.isfinite(res.value("reaching_time", 0)[0, 0])), status


@once
def largest_x0(overrides: tuple[str, ...] = ()) -> Limit:
    """Bisection on |x1(0)| (direction (1, 0)) for the largest initial state the sampled controller
    takes at the scenario's dt: a run counts when it neither diverges nor is flagged and is on the
    surface (the reaching time) within :data:`LIMIT_T_FINAL`."""
    sc = apply_overrides(_sweep_scenario(overrides), [f"t_final={LIMIT_T_FINAL!r}"])
    lo, hi = LIMIT_LO, LIMIT_HI
    ok_lo, _ = _runs_ok(sc, lo)
    ok_hi, status_hi = _runs_ok(sc, hi)
    if not ok_lo or ok_hi:
        raise RuntimeError(f"largest_x0: the search needs |x1(0)| = {lo:g} to run and {hi:g} not to")
    for _ in range(LIMIT_STEPS):
        mid = math.sqrt(lo * hi)
        ok, status = _runs_ok(sc, mid)
        if ok:
            lo = mid
        else:
            hi, status_hi = mid, status
    return Limit(largest=lo, smallest_failed=hi, failed_status=status_hi, dt=sc.dt)


# ---------------------------------------------------------------------------------------------
# Facts of each step


def _zero(sh: Shown, label: str, joint: int = 0) -> str:
    """When run ``label`` is on s = 0 itself (:func:`~ftsmc.core.metrics.zero_time`, from every step),
    quoted beside the Metrics tab's reaching time (|s| within the tolerance)."""
    return f3(float(zero_time(sh.by_label()[label])[joint]))


def _tr_text(sc: Scenario, channel: int = 0, controller: str = "nfntsmc") -> str:
    """T_r (42) as the Metrics tab's bound table shows it."""
    return g3(channel_bounds(sc, channel, controller).reaching)


def facts_welcome() -> Facts:
    sh = shown("arm-test1")
    sc = sh.scenario
    b = [channel_bounds(sc, c, "nfntsmc") for c in (0, 1)]
    f = Facts({"Tr": g3(b[0].reaching), "T": g3(b[0].total), "n_steps": f"{sc.n_steps:,}", "dt": g3(sc.dt),
               "s_tol": g3(S_TOL), "delta": g3(sc.gain("delta"))})
    f.cell("r1", sh, "NFNTSMC", "reaching", 0)
    f.cell("r2", sh, "NFNTSMC", "reaching", 1)
    f.cell("set1", sh, "NFNTSMC", "settling", 0)
    # How tight each bound is: measured / bound, for |s| <= s_tol, for s = 0 itself and for R.
    tr = sh.by_label()["NFNTSMC"]
    zero = zero_time(tr)
    rows = {r["joint"]: r for r in sh.rows if r["label"] == "NFNTSMC"}
    for c in (0, 1):
        f[f"z{c + 1}"] = f3(zero[c])
        f[f"pr{c + 1}"] = pct(rows[c]["reaching"] / b[c].reaching)
        f[f"pz{c + 1}"] = pct(zero[c] / b[c].reaching)
    f["pset"] = pct(rows[0]["settling"] / b[0].total)
    return f


#: Step 2 slows the surface (15) so that the two phases follow one another on screen: with the
#: preset's alpha1 = beta1 = 2 the state enters R before |s| is within the tolerance.
REGIONS_OVERRIDES = ("alpha1=0.5", "beta1=0.5")


def facts_regions() -> Facts:
    sh, preset = shown("fig2-surface", REGIONS_OVERRIDES), shown("fig2-surface")
    sc, trs = sh.scenario, sh.traces
    g = {k: sc.gain(k) for k in ("alpha1", "beta1", "psi1", "phi1", "delta", "theta")}
    r_x2 = g["alpha1"] * g["delta"] + g["beta1"] * g["delta"] ** g["phi1"]
    varpi, sigma = omega_coeffs(g["phi1"], g["delta"], g["theta"])
    slope0 = omega1_prime(0.0, g["phi1"], g["delta"], g["theta"], varpi, sigma)
    f = Facts({
        "delta": g3(g["delta"]), "Rx2": g3(r_x2),
        "slope_in": g3(g["alpha1"] + g["beta1"] * g["phi1"]),
        "slope_out": g3((g["alpha1"] + g["beta1"]) * g["psi1"]),
        "far_time": g3(1.0 / ((g["alpha1"] + g["beta1"]) * (g["psi1"] - 1.0))),
        "Tr": _tr_text(sc), "labels": ", ".join(tr.label for tr in trs),
        "rate0": g3(g["alpha1"] + g["beta1"] * slope0),
    })
    for i, tr in enumerate(trs):
        f.cell(f"reach{i}", sh, tr.label, "reaching")
        f[f"zero{i}"] = _zero(sh, tr.label)
    f["reach_list"] = " s, ".join(f[f"reach{i}"] for i in range(len(trs)))
    f["zero_list"] = " s, ".join(f[f"zero{i}"] for i in range(len(trs)))
    f["s_tol"] = g3(S_TOL)
    for i, tr in enumerate(trs):
        f.cell(f"settle{i}", sh, tr.label, "settling")
        f.cell(f"reach_p{i}", preset, tr.label, "reaching", version=1)
        f.cell(f"settle_p{i}", preset, tr.label, "settling", version=1)
    for key in ("settle", "reach_p", "settle_p"):
        f[f"{key}_list"] = " s, ".join(f[f"{key}{i}"] for i in range(len(trs)))
    # The sliding phase's share of the time to R, measured: R entered after |s| is within the tolerance.
    f["slide_min"] = g3(min(r["settling"] - r["reaching"] for r in sh.rows))
    f["a1"], f["a1_p"] = g3(sc.gain("alpha1")), g3(preset.scenario.gain("alpha1"))
    return f


def facts_omega() -> Facts:
    sh = shown("fig1-omega")
    sc, trs = sh.scenario, sh.traces
    phi1, delta, theta = sc.gain("phi1"), sc.gain("delta"), sc.gain("theta")
    varpi, sigma = omega_coeffs(phi1, delta, theta)
    varpi0, sigma0 = omega0_coeffs(phi1, delta)
    s1 = omega1_prime(0.0, phi1, delta, theta, varpi, sigma)
    s0 = omega0_prime(0.0, phi1, delta, varpi0, sigma0)
    nf = next(tr for tr in trs if tr.controller == "nfntsmc")
    fn = next(tr for tr in trs if tr.controller == "fntsmc")
    target = delta / 100
    t1, t0 = _time_below(nf, "x1", target), _time_below(fn, "x1", target)
    f = Facts({"frac": _num(target / delta), "delta": g3(delta), "phi1": g3(phi1), "theta": g3(theta),
               "slope1": f"{s1:.2f}", "slope0": f"{s0:.2f}", "ratio": f"{s1 / s0:.1f}", "target": g3(target),
               "t1": f3(t1), "t0": f3(t0), "x0": state_text(sc.runs[0].x0), "s0": f"{float(nf['s'][0, 0]):.2f}",
               "x1_end": f"{float(np.abs(nf['x1'][-1, 0])):.1e}", "t_end": g3(float(nf.t[-1]))})
    f.cell("r1", sh, nf.label, "reaching")
    f.cell("r0", sh, fn.label, "reaching")
    f["z1"], f["z0"] = _zero(sh, nf.label), _zero(sh, fn.label)
    return f


#: The far initial state of the control-effort step.
FAR_X0 = (12.0, 0.0)
EFFORT_OVERRIDES = ("runs=" + json.dumps([{"label": "NFNTSMC far", "controller": "nfntsmc", "observer": False,
                                          "x0": list(FAR_X0)}]),)


def facts_test1() -> Facts:
    sh = shown("vdp-test1")
    sc = sh.scenario
    f = Facts({"x0": state_text(sc.runs[0].x0), "s_tol": g3(S_TOL), "u_unit": unit_of(sc, "u")})
    for tr in sh.traces:
        ctrl = tr.controller
        f.cell(f"r_{ctrl}", sh, tr.label, "reaching")
        f.cell(f"u_{ctrl}", sh, tr.label, "max_u")
        f[f"b_{ctrl}"] = _tr_text(sc, 0, ctrl)
        f[f"z_{ctrl}"] = _zero(sh, tr.label)
    return f


def first_step_x2(overrides: tuple[str, ...], x1: float) -> float:
    """x2 after the first held step from x(0) = (x1, 0): how far one sample's u moves the plant."""
    base = _sweep_scenario(overrides)
    sc = apply_overrides(base, [f"t_final={base.dt!r}"])
    return float(simulate(sc, dataclasses.replace(sc.runs[0], x0=(x1, 0.0)))["x2"][-1, 0])


#: The finer step at which the largest initial state is searched again (the sampling step's dt).
FINE_DT = 1e-5


def facts_fixed_time() -> Facts:
    sh = shown(SWEEP_PRESET, FIXED_TIME_OVERRIDES)
    sc, trs = sh.scenario, sh.traces
    fixed, finite = sweep(), sweep(FINITE_TIME)
    small, large = np.argmin(fixed.norm), np.argmax(fixed.norm)
    ok_f, ok_l = np.isfinite(fixed.reaching), np.isfinite(finite.reaching)
    reach = [r["reaching"] for r in sh.rows]
    settle = [r["settling"] for r in sh.rows]
    b = channel_bounds(sc, 0, "nfntsmc")
    fine = (f"dt={FINE_DT:g}",)
    lim, lim_fine = largest_x0(), largest_x0(fine)
    # On s = 0 itself, and T*, when D̂ has converged (the Lyapunov chart's envelope starts there):
    # Theorem 2 counts T_r from T*, so a run on s = 0 after T_r but before T* + T_r breaks nothing.
    zero = {tr.label: float(zero_time(tr)[0]) for tr in trs}
    late = [lab for lab, z in zero.items() if z > b.reaching]
    t_star = max(observer_converged_time(tr, 0) for tr in trs)
    return Facts({
        "zero_max": f3(max(zero.values())), "n_late": str(len(late)),
        "late_list": ", ".join(f"{lab}: {f3(zero[lab])} s" for lab in late),
        "t_star": g3(t_star), "t_star_tr": g3(t_star + b.reaching),
        "n": str(fixed.norm.size), "rmin": g3(fixed.norm.min()), "rmax": g3(fixed.norm.max()),
        "decades": f"{math.log10(fixed.norm.max() / fixed.norm.min()):.0f}",
        "f_small": f3(fixed.reaching[small]), "f_large": f3(fixed.reaching[large]),
        "f_max": f3(np.nanmax(fixed.reaching)), "f_set_max": f3(np.nanmax(fixed.settling)),
        "l_small": f3(finite.reaching[small]), "l_large": f3(finite.reaching[large]),
        "l_ratio": f"{finite.reaching[large] / finite.reaching[small]:.0f}",
        "f_ok": f"{int(ok_f.sum())}/{fixed.norm.size}", "l_ok": f"{int(ok_l.sum())}/{finite.norm.size}",
        "Tr": g3(fixed.bound_reaching), "T": g3(fixed.bound_total),
        "x_lim": g3(lim.largest), "x_fail": g3(lim.smallest_failed), "fail_status": lim.failed_status,
        "dt": g3(lim.dt), "dt_fine": g3(lim_fine.dt), "x_lim_fine": g3(lim_fine.largest),
        "jump": f"{first_step_x2((), lim.largest):.0f}", "jump_fine": f"{first_step_x2(fine, lim_fine.largest):.0f}",
        "runs": str(len(trs)), "reach_max": g3(max(reach)), "settle_max": g3(max(settle)),
        "x0_far": ", ".join(f"({x[0]:g}, {x[1]:g})" for x in FIXED_TIME_EXTRA),
        "Tr_test3": g3(b.reaching), "T_test3": g3(b.total),
        "psi1": g3(sc.gain("psi1")), "psi2": g3(sc.gain("psi2")),
        "d": signal_text(sc.disturbance), "delta": g3(sc.gain("delta")),
    })


def facts_observer_vdp() -> Facts:
    sh = shown("vdp-test2")
    sc = sh.scenario
    tr = sh.by_label()["NFNTSMC-ADO"]
    late = tr.t > OBS_FROM
    f = Facts({
        "d": signal_text(sc.disturbance), "from": g3(OBS_FROM),
        "rmse": g3(float(_rmse(tr)[0])),
        "dmax": g3(float(np.abs(tr["D_dot"][tr.t > 0.01, 0]).max())),
        "vmin": g3(float(tr["v"][late, 0].min())), "vmax": g3(float(tr["v"][late, 0].max())),
        "eta1": g3(sc.gain("eta1")), "vd": _num(sc.gain("vd")), "eps0": _num(sc.gain("eps0")),
        "v_unit": unit_of(sc, "v"), "D_unit": unit_of(sc, "D"),
    })
    f.cell("gain_t", sh, "NFNTSMC-ADO", "gain_condition")
    f.cell("rmse_all", sh, "NFNTSMC-ADO", "observer_rmse")
    return f


def _rmse(tr: Trace) -> np.ndarray:
    """The observer's RMS error per channel after OBS_FROM, of a run that has the observer."""
    rmse = observer_rmse(tr, t_start=OBS_FROM)
    assert rmse is not None
    return rmse


def facts_observer_arm() -> Facts:
    sh = shown("arm-test2")
    sc = sh.scenario
    tr = sh.by_label()["NFNTSMC-ADO"]
    rmse = _rmse(tr)
    dmax = np.abs(tr["D_dot"][tr.t > 0.01]).max(axis=0)
    d = f"({signal_text(sc.disturbance, 0)}, {signal_text(sc.disturbance, 1)})"
    f = Facts({"d": d, "from": g3(OBS_FROM), "rmse1": g3(rmse[0]), "rmse2": g3(rmse[1]),
               "dmax1": g3(dmax[0]), "dmax2": g3(dmax[1]), "v_unit": unit_of(sc, "v"), "D_unit": unit_of(sc, "D"),
               "a4_1": g3(sc.gain("alpha4", 0)),
               "a4_2": g3(sc.gain("alpha4", 1))})
    f.cell("gt1", sh, "NFNTSMC-ADO", "gain_condition", 0)
    f.cell("gt2", sh, "NFNTSMC-ADO", "gain_condition", 1)
    return f


def facts_chattering() -> Facts:
    v, a = shown("vdp-test2").by_label(), shown("arm-test2").by_label()
    cv = {k: float(chattering(tr)[0]) for k, tr in v.items()}  # the Metrics tab's definition
    ca = {k: chattering(tr) for k, tr in a.items()}
    half = {k: tr.t >= 0.5 * tr.t[-1] for k, tr in a.items()}
    ua = {k: np.sqrt(np.mean(tr["u"][half[k]] ** 2, axis=0)) for k, tr in a.items()}  # u's own RMS there
    uv = {k: float(np.sqrt(np.mean(tr["u"][tr.t >= 0.5 * tr.t[-1], 0] ** 2))) for k, tr in v.items()}
    share = max([cv[k] / uv[k] for k in cv] + [float(x) for k in ca for x in ca[k] / ua[k]])
    sv = {k: _max_after(tr, "s", STEADY_FROM) for k, tr in v.items()}
    sa = {k: [_max_after(tr, "s", STEADY_FROM, c) for c in (0, 1)] for k, tr in a.items()}
    ado, no = "NFNTSMC-ADO", "NFNTSMC"
    vsc = shown("vdp-test2").scenario
    return Facts({"from": g3(STEADY_FROM), "f_cut": g3(F_CUT), "share": f"{100 * share:.2g}",
        "s_unit": unit_of(vsc, "s"),
        "cv_ado": g3(cv[ado]), "cv_no": g3(cv[no]), "uv": g3(uv[ado]),
        "ca1_ado": g3(ca[ado][0]), "ca1_no": g3(ca[no][0]), "ca2_ado": g3(ca[ado][1]), "ca2_no": g3(ca[no][1]),
        "ua1": g3(ua[ado][0]), "ua2": g3(ua[ado][1]),
        "sv_ado": g3(sv[ado]), "sv_no": g3(sv[no]),
        "sa1_ado": g3(sa[ado][0]), "sa1_no": g3(sa[no][0]), "sa2_ado": g3(sa[ado][1]), "sa2_no": g3(sa[no][1]),
    })


def facts_load() -> Facts:
    sh = shown("arm-load")
    sc = sh.scenario
    by, no_load = sh.by_label(), shown("arm-load", ("plant.load_change=none",)).by_label()
    lc = sc.plant.load_change
    assert lc is not None
    out = Facts({"t_load": g3(lc.t), "m2_new": g3(lc.m2), "m2": g3(sc.plant.params.m2),
                 "win": g3(LOAD_WINDOW), "s_tol": g3(S_TOL)})
    t = by["NFNTSMC-ADO"].t
    window = (t >= lc.t) & (t <= lc.t + LOAD_WINDOW)
    for key, label in (("ado", "NFNTSMC-ADO"), ("no", "NFNTSMC")):
        tr, ref = by[label], no_load[label]
        for c in (0, 1):
            out[f"de{c + 1}_{key}"] = g3(float(np.abs(tr["e1"][window, c] - ref["e1"][window, c]).max()))
            out[f"s{c + 1}_{key}"] = g3(_max_after(tr, "s", lc.t, c, lc.t + LOAD_WINDOW))
    ado = by["NFNTSMC-ADO"]
    parts = []
    for c in (0, 1):
        if _max_after(ado, "s", lc.t, c) <= S_TOL:
            parts.append(f"joint {c + 1}'s s never leaves |s| ≤ {g3(S_TOL)}")
        else:
            back = _time_below(ado, "s", S_TOL, c, lc.t) - lc.t
            parts.append(f"joint {c + 1}'s s is back within |s| ≤ {g3(S_TOL)} {f3(back)} s after the jump")
    out["recovery"] = " and ".join(parts)
    return out


LOG_OVERRIDES = ("alpha2=0.5", "beta2=4")
CG_PRINTED = ("options.coriolis_as_printed=true", "options.gravity_as_printed=true")
#: The critical step's versions, in its table's order (version k of the step is entry k - 1).
CRITICAL_VERSIONS = (
    Version("(42) log term: α2 ≠ β2, derived", LOG_OVERRIDES, "vdp-test1"),
    Version("(42) log term: α2 ≠ β2, as printed", LOG_OVERRIDES + ("options.bounds_as_printed=true",), "vdp-test1"),
    Version("(35)-(36) ω̇ as printed", ("options.omega_dot_as_printed=true",), "vdp-test1"),
    Version("(53)/(55) reaching term as printed", ("options.reaching_as_printed=true",), "vdp-test3"),
    Version("(63) feed-forward as printed", ("options.feedforward_as_printed=true",), "arm-test1"),
    Version("(60) C and G as printed", CG_PRINTED, "arm-test1"),
)


def _log_term(alpha: float, beta: float, phi: float, printed: bool) -> float:
    """The log term of (8): ln(1 + α/β) / (α(1 − φ)) derived, β in the denominator as printed."""
    return math.log(1.0 + alpha / beta) / ((beta if printed else alpha) * (1.0 - phi))


def facts_critical() -> Facts:
    f = Facts()
    # 1. the log term
    log_d, log_p = shown("vdp-test1", LOG_OVERRIDES), shown("vdp-test1", LOG_OVERRIDES + ("options.bounds_as_printed=true",))
    sc = log_d.scenario
    a2, b2, phi2 = sc.gain("alpha2"), sc.gain("beta2"), sc.gain("phi2")
    tr_ratio = channel_bounds(sc, 0, 'nfntsmc').reaching / channel_bounds(log_p.scenario, 0, 'nfntsmc').reaching
    f.update({"a2": g3(a2), "b2": g3(b2), "ratio": g3(b2 / a2),
              "Tr_d": _tr_text(sc), "Tr_p": _tr_text(log_p.scenario),
              "Tr_ratio": f"{tr_ratio:.1f}",
              "log_d": g3(_log_term(a2, b2, phi2, False)), "log_p": g3(_log_term(a2, b2, phi2, True))})
    f.cell("log_reach", log_d, "NFNTSMC", "reaching", version=1)
    f["log_zero"] = _zero(log_d, "NFNTSMC")
    # 2. ω̇
    od_d, od_p = shown("vdp-test1"), shown("vdp-test1", ("options.omega_dot_as_printed=true",))
    f["Tr1"] = _tr_text(od_d.scenario)
    f.cell("od_d", od_d, "NFNTSMC", "reaching")
    f.cell("od_p", od_p, "NFNTSMC", "reaching", version=3)
    f["od_zp"], f["od_zd"] = _zero(od_p, "NFNTSMC"), _zero(od_d, "NFNTSMC")
    f.cell("od_u", od_p, "NFNTSMC", "max_u", version=3)
    # 3. the reaching exponent
    rx_d, rx_p = shown("vdp-test3"), shown("vdp-test3", ("options.reaching_as_printed=true",))
    tr3 = channel_bounds(rx_d.scenario, 0, "nfntsmc").reaching
    f["Tr3"] = g3(tr3)
    f["Tr_l2"] = _tr_text(rx_p.scenario)
    rp = [r for r in rx_p.rows]
    for i, r in enumerate(rp):
        f.cell(f"rx{i}", rx_p, r["label"], "reaching", version=4)
    f["rx_list"] = " s, ".join(f[f"rx{i}"] for i in range(len(rp)))
    f["above"] = str(sum(r["reaching"] > tr3 for r in rp))
    f["n3"] = str(len(rp))
    f["pass_l2"] = str(sum(r["reaching"] <= r["T_r"] for r in rp))
    # 4. the feed-forward
    ff_p = shown("arm-test1", ("options.feedforward_as_printed=true",))
    f.cell("ff1", ff_p, "NFNTSMC", "reaching", 0, version=5, unit=True)
    f.cell("ff2", ff_p, "NFNTSMC", "reaching", 1, version=5, unit=True)
    f["Tr_arm"] = _tr_text(ff_p.scenario)
    # 5. Coriolis and gravity
    f.update({"swing": g3(SWING_SECONDS),
              "drift_ok": f"{free_swing_energy_drift(False, False, SWING_SECONDS):.1g}",
              "drift_c": pct(free_swing_energy_drift(True, False, SWING_SECONDS)),
              "drift_g": pct(free_swing_energy_drift(False, True, SWING_SECONDS))})
    cg_d, cg_p = shown("arm-test1"), shown("arm-test1", CG_PRINTED)
    d0, p0 = cg_d.by_label()["NFNTSMC"], cg_p.by_label()["NFNTSMC"]
    f["cg_de"] = g3(float(np.abs(d0["e1"] - p0["e1"]).max()))
    return f


#: Times after which the far start's largest |u| is quoted again (s).
EFFORT_AFTER = (1e-3, 0.1)


def facts_effort() -> Facts:
    base, far = shown("vdp-test1"), shown("vdp-test1", EFFORT_OVERRIDES)
    f = Facts({"x0": state_text(base.scenario.runs[0].x0), "x0_far": state_text(FAR_X0),
               "Tr": _tr_text(base.scenario), "u_unit": unit_of(base.scenario, "u")})
    for tr in base.traces:
        f.cell(f"u_{tr.controller}", base, tr.label, "max_u")
    f.cell("u_far", far, "NFNTSMC far", "max_u", version=1)
    f.cell("r_far", far, "NFNTSMC far", "reaching", version=1)
    f["z_far"] = _zero(far, "NFNTSMC far")
    f["s_tol"] = g3(S_TOL)
    tr = far.traces[0]
    f["u_far_1ms"] = g3(float(np.abs(tr["u"][tr.t >= EFFORT_AFTER[0], 0]).max()))
    f["u_far_01"] = g3(float(np.abs(tr["u"][tr.t >= EFFORT_AFTER[1], 0]).max()))
    f["ms"], f["later"] = g3(1e3 * EFFORT_AFTER[0]), g3(EFFORT_AFTER[1])
    return f


def _first(sh, joints: tuple[int, ...] = (0, 1)) -> str:
    """The label of the run whose last joint comes within the tolerance first (the Metrics tab's times)."""
    by: dict[str, float] = {}
    for r in sh.rows:
        if r["joint"] in joints:
            by[r["label"]] = max(by.get(r["label"], 0.0), r["reaching"])
    return min(by, key=lambda k: by[k])


def facts_actuator() -> Facts:
    lim, free = shown("arm-torque-limit"), shown("arm-torque-limit", ACTUATOR_FREE)
    sc = lim.scenario
    by = lim.by_label()
    tr = by["NFNTSMC"]
    f = Facts({"umax1": g3(sc.loop.u_max[0]), "umax2": g3(sc.loop.u_max[1]), "Tr": _tr_text(sc, 1),
               "t_sat1": g3(tr.meta["t_saturated"][0]), "t_sat2": g3(tr.meta["t_saturated"][1]),
               "t_sat2_nt": g3(by["NTSMC"].meta["t_saturated"][1]),
               "u_free2": g3(float(np.abs(free.by_label()["NFNTSMC"]["u"][:, 1]).max())),
               "Tr_nt": _tr_text(sc, 1, "ntsmc"),
               "first_lim": _first(lim), "first_free": _first(free),
               "z_lim2": f3(float(zero_time(tr)[1])), "z_free2": f3(float(zero_time(free.by_label()["NFNTSMC"])[1]))})
    for label, key in (("NFNTSMC", "nf"), ("FNTSMC", "fn"), ("NTSMC", "nt")):
        for c in (0, 1):
            f.cell(f"r_{key}{c + 1}", lim, label, "reaching", joint=c)
            f.cell(f"rf_{key}{c + 1}", free, label, "reaching", joint=c, version=1)
    f["r_lim"], f["r_free"] = f["r_nf2"], f["rf_nf2"]
    return f


ACTUATOR_FREE = ("loop.u_max=null",)
SAMPLING_DTS = (1e-3, 1e-2)
#: When the sampling step compares x1 of the slowest and the fastest loop (mid-approach, s).
SAMPLING_AHEAD_AT = 0.5


def facts_sampling() -> Facts:
    base = shown("vdp-test1")
    f = Facts({"dt0": g3(base.scenario.dt), "Tr": _tr_text(base.scenario)})
    f.cell("r_base", base, "NFNTSMC", "reaching")
    f.cell("s_base", base, "NFNTSMC", "settling")
    f.cell("nt_base", base, "NTSMC", "reaching")
    f.cell("u0", base, "NFNTSMC", "max_u")
    f["z_base"] = f3(float(zero_time(base.by_label()["NFNTSMC"])[0]))
    f["first_base"] = _first(base, (0,))
    runs = {0: base}
    for k, dt in enumerate(SAMPLING_DTS, start=1):
        sh = runs[k] = shown("vdp-test1", (f"dt={dt:g}",))
        f[f"dt{k}"] = g3(dt)
        f.cell(f"r{k}", sh, "NFNTSMC", "reaching", version=k)
        f.cell(f"s{k}", sh, "NFNTSMC", "settling", version=k)
        f.cell(f"nt{k}", sh, "NTSMC", "reaching", version=k)
        f[f"z{k}"] = f3(float(zero_time(sh.by_label()["NFNTSMC"])[0]))
        f[f"first{k}"] = _first(sh, (0,))
    # The quasi-sliding band: where V levels off once the state has settled (the largest dt's and the base's).
    last = len(SAMPLING_DTS)
    for key, sh in (("0", base), ("2", runs[last])):
        tr = sh.by_label()["NFNTSMC"]
        late = tr.t >= STEADY_FROM
        f[f"V{key}"] = f"{float(np.median(0.5 * tr['s'][late, 0] ** 2)):.1g}"
        f[f"band{key}"] = f"{_max_after(tr, 's', STEADY_FROM):.1g}"
    # Once on the surface, the slowest loop's s changes sign from one step to the next (the trace
    # keeps every step there: fewer steps than samples kept).
    held_s = runs[last].by_label()["NFNTSMC"]
    on = held_s.t >= zero_time(held_s)[0]
    signs = np.sign(held_s["s"][on, 0])
    f["flip2"] = pct(float(np.mean(signs[1:] != signs[:-1])))
    # The peak u held over the whole first step: x2 after it, against the fast loop at the same time.
    held, fast = runs[last].by_label()["NFNTSMC"], base.by_label()["NFNTSMC"]
    t1 = float(held.t[1])
    f["t_first"] = g3(t1)
    f["x2_held"] = g3(float(held["x2"][1, 0]))
    f["x2_fast"] = g3(float(np.interp(t1, fast.t, fast["x2"][:, 0])))
    f["x1_held"] = g3(float(np.interp(SAMPLING_AHEAD_AT, held.t, held["x1"][:, 0])))
    f["x1_fast"] = g3(float(np.interp(SAMPLING_AHEAD_AT, fast.t, fast["x1"][:, 0])))
    f["t_mid"] = g3(SAMPLING_AHEAD_AT)
    return f


NOISE_STD = 1e-3
NOISE_OVERRIDES = (f"options.noise_std={NOISE_STD:g}", "options.lambda_form=difference")


def facts_noise() -> Facts:
    clean, noisy = shown("vdp-test2"), shown("vdp-test2", NOISE_OVERRIDES)
    ideal = shown("vdp-test2", (f"options.noise_std={NOISE_STD:g}",))
    f = Facts({"from": g3(STEADY_FROM), "std": g3(NOISE_STD), "dt": g3(noisy.scenario.dt),
               "D_unit": unit_of(noisy.scenario, "D"), "x2_unit": unit_of(noisy.scenario, "x2"),
               "amplified": g3(NOISE_STD / noisy.scenario.dt)})
    f.cell("rmse_clean", clean, "NFNTSMC-ADO", "observer_rmse", version=1)
    f.cell("rmse_noisy", noisy, "NFNTSMC-ADO", "observer_rmse")
    f.cell("rmse_ideal", ideal, "NFNTSMC-ADO", "observer_rmse", version=2)
    f.cell("reach_noisy", noisy, "NFNTSMC-ADO", "reaching")
    f["s_noisy"] = g3(_max_after(noisy.by_label()["NFNTSMC-ADO"], "s", STEADY_FROM))
    f["s_clean"] = g3(_max_after(clean.by_label()["NFNTSMC-ADO"], "s", STEADY_FROM))
    f["f_cut"] = g3(F_CUT)
    f.cell("cu_noisy", noisy, "NFNTSMC-ADO", "chattering")
    f.cell("cu_clean", clean, "NFNTSMC-ADO", "chattering", version=1)
    # The adaptive gain under the noise: v at its floor eta1 while |D'| is far above it (Theorem 1's premise).
    tr, ref = noisy.by_label()["NFNTSMC-ADO"], clean.by_label()["NFNTSMC-ADO"]
    late = tr.t > OBS_FROM
    v, d_dot = tr["v"][late, 0], np.abs(tr["D_dot"][late, 0])
    f.update({"obs_from": g3(OBS_FROM), "v_lo": g3(float(v.min())), "v_hi": g3(float(v.max())),
              "eta1": g3(noisy.scenario.gain("eta1")), "ddot": g3(float(d_dot.max())),
              "share_v": pct(float(np.mean(v > d_dot))),
              "chi_noisy": g3(float(np.median(np.abs(tr["chi"][late, 0])))),
              "chi_clean": g3(float(np.median(np.abs(ref["chi"][ref.t > OBS_FROM, 0])))),
              "lam_noisy": g3(float(np.median(np.abs(tr["Lambda"][late, 0]))))})
    f.cell("gain_noisy", noisy, "NFNTSMC-ADO", "gain_condition", unit=True)
    return f


OBS_INIT_OVERRIDES = ("init.D_hat=100", "alpha4=0.5", "beta4=0.5")


def facts_observer_init() -> Facts:
    sh = shown("vdp-test2", OBS_INIT_OVERRIDES)
    base = shown("vdp-test2")
    sc = sh.scenario
    f = Facts({"D0": g3(sc.init.D_hat), "a4": g3(sc.gain("alpha4")), "a4_paper": g3(base.scenario.gain("alpha4")),
               "Tr": _tr_text(sc)})
    f.cell("reach", sh, "NFNTSMC-ADO", "reaching")
    f.cell("gain_t", sh, "NFNTSMC-ADO", "gain_condition")
    f.cell("reach_paper", base, "NFNTSMC-ADO", "reaching", version=1)
    # Once v > |D'| (from t0), (20)-(21) are Lemma 1's system (3) on Lambda: converged within (4).
    g = {k: sc.gain(k) for k in ("alpha4", "beta4", "psi4", "phi4")}
    t_lam = lemma1_bound(g["alpha4"], g["beta4"], g["psi4"], g["phi4"])
    row = next(r for r in sh.rows if r["label"] == "NFNTSMC-ADO")
    total = row["gain_condition"] + t_lam + channel_bounds(sc, 0, "nfntsmc").reaching
    f.update({"psi4": g3(g["psi4"]), "phi4": g3(g["phi4"]), "T_lam": g3(t_lam), "T_all": g3(total),
              "z_reach": f3(float(zero_time(sh.by_label()["NFNTSMC-ADO"])[0])),
              "share_all": pct(row["reaching"] / total)})
    return f


def facts_live() -> Facts:
    sc = load_preset("arm-test2")
    b = [channel_bounds(sc, c, "nfntsmc") for c in (0, 1)]
    return Facts({"Tr": g3(max(x.reaching for x in b)), "m2": g3(sc.plant.params.m2)})  # type: ignore[union-attr]


# The fixed-time step adds far initial states to vdp-test3's three.
FIXED_TIME_EXTRA = ((12.0, 0.0), (-9.6, 7.2), (0.3, 0.0))


def _fixed_time_runs(controller: str, observer: bool, tag: str = "") -> tuple[str, ...]:
    return ("runs=" + json.dumps([{"label": f"{tag}x0 = ({a:g}, {b:g})", "controller": controller,
                                   "observer": observer, "x0": [a, b]}
                                  for a, b in ((2.5, -0.5), (5.0, -2.0), (8.0, -1.0)) + FIXED_TIME_EXTRA]),)


FIXED_TIME_OVERRIDES = _fixed_time_runs("nfntsmc", True)
#: The step's version: the same initial states under the finite-time law.
FIXED_TIME_FINITE = _fixed_time_runs(FINITE_LAW, False, "STA ")


# Chattering and its remedies (steps 11-13): vdp-test2 without the observer, the nominal model equal
# to the plant (so the lumped disturbance is D = d). The sign law -K sign(s) chatters; its boundary
# layer -K sat(s/eps) removes the chattering and loses accuracy (|s| of order eps |D|/K); the
# super-twisting algorithm removes it and keeps |s| near 0 when its gains dominate |D'|. None of the
# three is in the paper (docs/paper-notes.md, "The classical SMC baseline" and "Super-twisting").
# Chattering is the Metrics tab's (the RMS of u above F_CUT Hz over the second half, from every
# integration step); the steady |s| is the largest over the same second half, at the trace's samples.

REMEDY_PRESET = "vdp-test2"
_X0 = [2.0, -1.0]  # vdp-test2's initial state, so the runs start where the paper's do


def _runs(*runs: tuple[str, str, bool]) -> str:
    return "runs=" + json.dumps([{"label": lab, "controller": c, "observer": o, "x0": _X0} for lab, c, o in runs])


_SMC = ("SMC", "smc", False)
_BL = ("SMC-BL", "smc_bl", False)
_STA = ("STA", "sta", False)

#: (a) the sign law beside the paper's law with its observer (the chattering step's run, which does not chatter).
SIGN_OVERRIDES = (_runs(_SMC, ("NFNTSMC-ADO", "nfntsmc", True)),)
#: Every integration step recorded, to count the sign law's switches (the tab's trace keeps 4000 samples).
FULL_SAMPLES = "options.max_samples=200000"

#: (b) the boundary layer at the default width, then thinner layers: one that reaches |s| <= S_TOL, one
#: thinner than K Ts / 2, where the layer's own discrete loop oscillates.
BL_OVERRIDES = (_runs(_BL, _SMC), "smc_eps=0.05")
BL_EPS = (0.01, 0.001, 0.0002)
BL_VERSIONS = tuple(Version(f"ε = {e:g}", (f"smc_eps={e:g}",)) for e in BL_EPS)

#: (c) Levant's gains from L, the bound of |D'| that d's terms give (sum of amp 2πf): attained here at
#: t = 0, where every sine term has its largest slope.
STA_L = ddot_bound(scenario_to_dict(load_preset(REMEDY_PRESET))["disturbance"], 0)
LEVANT_K1, LEVANT_K2 = 1.5, 1.1  # k1 = 1.5 sqrt(L), k2 = 1.1 L (Levant 2003; paper-notes)
STA_K1, STA_K2 = round(LEVANT_K1 * math.sqrt(STA_L), 4), round(LEVANT_K2 * STA_L, 4)
STA_OVERRIDES = (_runs(_STA, _BL, _SMC), f"sta_k1={STA_K1:g}", f"sta_k2={STA_K2:g}", "smc_eps=0.05")
#: The version that breaks the necessary condition k2 > |D'|.
STA_LOW_K2 = round(0.5 * STA_L, 4)
STA_VERSIONS = (Version(f"k2 = {STA_LOW_K2:g} < |Ḋ| (half of L)", (f"sta_k2={STA_LOW_K2:g}",)),)


def _second_half(tr: Trace) -> np.ndarray:
    """The chattering metric's window: t >= CHATTER_FROM x t_final."""
    return tr.t >= CHATTER_FROM * tr.t[-1]


def _steady(tr: Trace, name: str) -> float:
    """Largest |signal| over the second half of the run."""
    return float(np.abs(tr[name][_second_half(tr), 0]).max())


def _tol(f: Facts) -> None:
    f.update({"s_tol": g3(S_TOL), "f_cut": g3(F_CUT)})


@once
def sign_law_switching() -> tuple[float, float, float]:
    """The sign law at every integration step (a direct core run): over the second half, the sign
    changes of s per second, the mean number of steps between two, and the largest |s|."""
    sc = apply_overrides(load_preset(REMEDY_PRESET), [_runs(_SMC), FULL_SAMPLES])
    tr = simulate_all(sc)[0]
    keep = _second_half(tr)
    s = tr["s"][keep, 0]
    changes = int(np.count_nonzero(np.signbit(s[1:]) != np.signbit(s[:-1])))
    span = float(tr.t[keep][-1] - tr.t[keep][0])
    return changes / span, (s.size - 1) / changes, float(np.abs(s).max())


def facts_sign_law() -> Facts:
    sh = shown(REMEDY_PRESET, SIGN_OVERRIDES)
    sc, tr = sh.scenario, sh.by_label()["SMC"]
    k, ts = sc.gain("smc_k"), sc.ts
    keep = _second_half(tr)
    d = tr["D"][keep, 0]
    rate, every, band = sign_law_switching()
    f = Facts({"K": g3(k), "jump": g3(2 * k), "c": g3(sc.gain("smc_c")), "d_max": g3(float(np.abs(tr["D"][:, 0]).max())),
               # ±K about the average the switching must take (the equivalent control, = D here): its RMS
               "rms_pred": g3(math.sqrt(k ** 2 - float(np.mean(d ** 2)))),
               "rate": f"{rate:.0f}", "every": f"{every:.1f}", "ts": g3(ts),
               "band": g3(band), "band_pred": g3(ts * (k + float(np.abs(tr["D"][:, 0]).max())))})
    _tol(f)
    f.cell("c_smc", sh, "SMC", "chattering")
    f.cell("c_ado", sh, "NFNTSMC-ADO", "chattering")
    f.cell("r_smc", sh, "SMC", "reaching", unit=True)
    f.cell("u_smc", sh, "SMC", "max_u")
    f["ratio"] = f"{float(f['c_smc']) / float(f['c_ado']):.0f}"
    return f


def _bl_shown(version: int) -> Shown:
    return shown(REMEDY_PRESET, BL_OVERRIDES + (BL_VERSIONS[version - 1].overrides if version else ()))


def facts_boundary_layer() -> Facts:
    f = Facts()
    _tol(f)
    base = _bl_shown(0)
    k, ts = base.scenario.gain("smc_k"), base.scenario.ts
    rows = []
    for v in range(len(BL_EPS) + 1):
        sh = _bl_shown(v)
        tr = sh.by_label()["SMC-BL"]
        eps = sh.scenario.gain("smc_eps")
        s, dmax = _steady(tr, "s"), _steady(tr, "D")
        pred = eps * dmax / k
        f[f"eps{v}"], f[f"s{v}"], f[f"pred{v}"] = g3(eps), g3(s), g3(pred)
        f[f"ratio{v}"] = f"{s / pred:.2f}"
        f.cell(f"c{v}", sh, "SMC-BL", "chattering", version=v)
        f.cell(f"r{v}", sh, "SMC-BL", "reaching", version=v, unit=True)
        rows.append(f"| {f[f'eps{v}']} | {f[f's{v}']} | {f[f'pred{v}']} | {f[f'c{v}']} | {f[f'r{v}']} |")
    f["table"] = "\n".join(rows)
    dmax = _steady(base.by_label()["SMC-BL"], "D")
    f.update({"K": g3(k), "ts": g3(ts), "d_max": g3(dmax), "tau": g3(base.scenario.gain("smc_eps") / k),
              "eps_tol": g3(S_TOL * k / dmax), "eps_min": g3(k * ts / 2),
              "s_smc": g3(_steady(base.by_label()["SMC"], "s")), "kts": g3(k * ts / BL_EPS[-1])})
    f.cell("c_smc", base, "SMC", "chattering")
    return f


def facts_super_twisting() -> Facts:
    sh, low = shown(REMEDY_PRESET, STA_OVERRIDES), shown(REMEDY_PRESET, STA_OVERRIDES + STA_VERSIONS[0].overrides)
    sc, by = sh.scenario, sh.by_label()
    f = Facts({"L": g3(STA_L), "L_meas": g3(float(np.abs(by["STA"]["D_dot"][:, 0]).max())),
               "lev1": g3(LEVANT_K1), "lev2": g3(LEVANT_K2),
               "k1": f"{sc.gain('sta_k1'):g}", "k2": f"{sc.gain('sta_k2'):g}", "k2_low": f"{STA_LOW_K2:g}",
               "eps": g3(sc.gain("smc_eps")), "K": g3(sc.gain("smc_k")),
               # Levant's 1998 sufficient condition k1 >= 2 sqrt(L (k2 + L)/(k2 - L)), at this k2
               "k1_suff": g3(math.sqrt(4 * STA_L * (STA_K2 + STA_L) / (STA_K2 - STA_L))),
               "s_low": g3(_steady(low.by_label()["STA"], "s"))})
    _tol(f)
    for key, label in (("sta", "STA"), ("bl", "SMC-BL"), ("smc", "SMC")):
        f[f"s_{key}"] = g3(_steady(by[label], "s"))
        f.cell(f"c_{key}", sh, label, "chattering")
        f.cell(f"r_{key}", sh, label, "reaching", unit=True)
        f.cell(f"u_{key}", sh, label, "max_u")
    f.cell("r_low", low, "STA", "reaching", version=1, unit=True)
    f.cell("c_low", low, "STA", "chattering", version=1)
    return f


# ---------------------------------------------------------------------------------------------
# The concepts (issue 23, item 13): the reaching condition, the equivalent control, matched and
# unmatched disturbances, the singularity of a terminal surface without its patch.


def _d_abs_s(tr: Trace, t_to: float) -> tuple[np.ndarray, np.ndarray]:
    """(|s|, d|s|/dt) between consecutive samples up to ``t_to``, both outside the tolerance (an
    interval over the crossing of s = 0 would show the sampling, not the law)."""
    t, s = tr.t, np.abs(tr["s"][:, 0])
    rate = np.diff(s) / np.diff(t)
    keep = (t[:-1] < t_to) & (s[:-1] > S_TOL) & (s[1:] > S_TOL)
    return s[:-1][keep], rate[keep]


def facts_reaching_condition() -> Facts:
    """s s' < 0 and the eta-condition s s' <= -eta |s|, measured on the sign law and on (37)."""
    sh = shown(REMEDY_PRESET, SIGN_OVERRIDES)
    sc, by = sh.scenario, sh.by_label()
    k = sc.gain("smc_k")
    f = Facts({"K": g3(k), "s_tol": g3(S_TOL)})
    smc, ado = by["SMC"], by["NFNTSMC-ADO"]
    d_max = float(np.abs(smc["D"][:, 0]).max())
    eta = k - d_max
    for key, tr in (("smc", smc), ("ado", ado)):
        z = float(zero_time(tr)[0])
        s, rate = _d_abs_s(tr, z)
        f[f"share_{key}"] = pct(float(np.mean(rate < 0.0)))  # s s' < 0 <=> d|s|/dt < 0
        f[f"slowest_{key}"] = g3(float(-rate.max()))  # the smallest rate at which |s| falls
        f[f"fastest_{key}"] = g3(float(-rate.min()))
        f[f"s0_{key}"] = g3(float(abs(tr["s"][0, 0])))
        f[f"z_{key}"] = f3(z)
    # The sign law: |s|' = -K sign(s) s/|s| + D s/|s| >= ... at most -(K - max|D|): eta = K - max|D|,
    # so |s| reaches 0 within |s(0)| / eta.
    f.update({"d_max": g3(d_max), "eta": g3(eta), "t_eta": f3(abs(float(smc["s"][0, 0])) / eta)})
    # (37): |s|' = -(alpha2 |s|^kappa2 + beta2 |s|^gamma2) - e_D s/|s|: no eta > 0 holds near s = 0,
    # but |s|' <= -beta2 |s|^phi2 for |s| < 1 (once e_D = 0), a finite-time law.
    z = float(zero_time(ado)[0])
    s, rate = _d_abs_s(ado, z)
    near = s < 1.0
    t_star = observer_converged_time(ado, 0)
    t_pair = ado.t[:-1][(ado.t[:-1] < z) & (np.abs(ado["s"][:-1, 0]) > S_TOL) & (np.abs(ado["s"][1:, 0]) > S_TOL)]
    after = near & (t_pair >= t_star)
    f.update({"beta2": g3(sc.gain("beta2")), "phi2": g3(sc.gain("phi2")),
              "ratio_min": g3(float(np.min(-rate[after] / s[after] ** sc.gain("phi2")))) if after.any() else "n/a",
              "slow_near": g3(float(-rate[near].max())), "s_near": g3(float(s[near][np.argmax(rate[near])])),
              "t_star": g3(t_star)})
    f.cell("r_smc", sh, "SMC", "reaching")
    f.cell("r_ado", sh, "NFNTSMC-ADO", "reaching")
    return f


#: The equivalent-control step: the sign law beside super-twisting (continuous, same surface).
EQ_RUNS = (_runs(_SMC, _STA), f"sta_k1={STA_K1:g}", f"sta_k2={STA_K2:g}")
#: The averaging window (integration steps) over which the switching is compared with u_eq.
EQ_WINDOW = 100


@once
def equivalent_control() -> tuple[float, float, float]:
    """Over the second half, at every integration step: the RMS of (SMC's u averaged over EQ_WINDOW
    steps minus STA's u), the same without averaging, and the window in s."""
    sc = apply_overrides(load_preset(REMEDY_PRESET), [*EQ_RUNS, FULL_SAMPLES])
    smc, sta = simulate_all(sc)
    keep = _second_half(smc)
    avg = np.convolve(smc["u"][:, 0], np.ones(EQ_WINDOW) / EQ_WINDOW, mode="same")
    inner = keep & (np.arange(smc.t.size) < smc.t.size - EQ_WINDOW)  # where the window is full
    diff = (avg - sta["u"][:, 0])[inner]
    raw = (smc["u"][:, 0] - sta["u"][:, 0])[keep]
    return (float(np.sqrt(np.mean(diff ** 2))), float(np.sqrt(np.mean(raw ** 2))),
            EQ_WINDOW * float(smc.t[1] - smc.t[0]))


def facts_equivalent_control() -> Facts:
    sh = shown(REMEDY_PRESET, EQ_RUNS)
    sc = sh.scenario
    rms_avg, rms_raw, window = equivalent_control()
    f = Facts({"K": g3(sc.gain("smc_k")), "c": g3(sc.gain("smc_c")), "rms_avg": g3(rms_avg), "rms_raw": g3(rms_raw),
               "win": g3(1e3 * window), "steps": str(EQ_WINDOW), "share": f"{100 * rms_avg / sc.gain('smc_k'):.2g}",
               "u_unit": unit_of(sc, "u")})
    f.cell("c_smc", sh, "SMC", "chattering")
    f.cell("c_sta", sh, "STA", "chattering")
    return f


#: The constant unmatched disturbance of the matched/unmatched step: x1' = x2 + d_u (not simulated:
#: the plants have no such input; its sliding motion is computed from (15)).
UNMATCHED_D = (0.1, 0.5)


def sliding_offset(sc: Scenario, d_u: float) -> float:
    """Where the sliding motion x1' = -(alpha1 sig(x1)^kappa1 + beta1 omega(x1)) + d_u of (15), held
    at s = 0, comes to rest: the root x1* of alpha1 sig(x1)^kappa1 + beta1 omega(x1) = d_u."""
    from scipy.optimize import brentq

    from ftsmc.core.functions import kappa, omega, sig

    g = {k: sc.gain(k) for k in ("alpha1", "beta1", "psi1", "phi1", "delta", "theta")}
    varpi, sigma = omega_coeffs(g["phi1"], g["delta"], g["theta"])

    def rhs(x: float) -> float:
        return (g["alpha1"] * sig(x, kappa(x, g["psi1"]))
                + g["beta1"] * omega(x, g["psi1"], g["phi1"], g["delta"], g["theta"], varpi, sigma) - d_u)

    return float(brentq(rhs, 0.0, 10.0 * max(1.0, d_u), xtol=1e-14))


def facts_matched() -> Facts:
    d2, d0 = shown("vdp-test2"), shown("vdp-test1")
    sc = d2.scenario
    by, ref = d2.by_label(), d0.by_label()
    ado, no = by["NFNTSMC-ADO"], by["NFNTSMC"]
    f = Facts({"d": signal_text(sc.disturbance), "from": g3(STEADY_FROM), "s_tol": g3(S_TOL),
               "x1_ado": f"{_max_after(ado, 'x1', STEADY_FROM):.1e}",
               "x1_free": f"{_max_after(ref['NFNTSMC'], 'x1', STEADY_FROM):.1e}",
               "x1_no": g3(_max_after(no, "x1", STEADY_FROM)), "s_no": g3(_max_after(no, "s", STEADY_FROM)),
               "rmse": g3(float(_rmse(ado)[0])), "obs_from": g3(OBS_FROM),
               "a1": g3(sc.gain("alpha1")), "b1": g3(sc.gain("beta1")), "delta": g3(sc.gain("delta"))})
    for i, d_u in enumerate(UNMATCHED_D):
        f[f"du{i}"] = g3(d_u)
        f[f"xs{i}"] = g3(sliding_offset(sc, d_u))
    f.cell("r_ado", d2, "NFNTSMC-ADO", "reaching", unit=True)
    f.cell("r_no", d2, "NFNTSMC", "reaching", unit=True)
    f.cell("r_free", d0, "NFNTSMC", "reaching", version=1, unit=True)
    return f


#: The singularity step: a start that crosses x1 = 0 with x2 != 0 on its way to the surface, with the
#: sine patch of (16) shrunk to nothing (delta = 0 itself is outside 0 < delta < 1 and divides by 0
#: in varpi) against the preset's patch.
SING_X0 = (0.2, -3.0)
PATCH_OFF_DELTA = 1e-9
SING_RUNS = ("runs=" + json.dumps([{"label": "NFNTSMC", "controller": "nfntsmc", "observer": False,
                                   "x0": list(SING_X0)}]),)
SING_OFF = SING_RUNS + (f"delta={PATCH_OFF_DELTA:g}",)
#: The steps at which the crossing is resolved (the preset's and ten times finer), and the runs' length
#: (the crossing is at about 0.11 s; on the surface by 1 s).
SING_DTS = (1e-4, 1e-5)
SING_T_FINAL = 1.0
#: |x1| below which the control is "at the crossing" (the preset's patch half-width).
SING_BAND = 0.01


@dataclass(frozen=True)
class Crossing:
    u_peak: float  # largest |u| while |x1| <= SING_BAND
    term: float  # largest |beta1 omega'(x1) x2|, the term of (35)-(36) that the patch keeps finite
    x1_min: float  # |x1| at the sample nearest 0 during the crossing (off the surface)
    x2: float  # x2 there


@once
def crossing(delta: float, dt: float) -> Crossing:
    """A run of :data:`SING_RUNS` at ``delta`` and ``dt`` recorded at every step, measured at the
    crossing of x1 = 0 before the surface is reached."""
    from ftsmc.core.functions import omega_prime

    sc = apply_overrides(load_preset("vdp-test1"), [*SING_RUNS, f"delta={delta!r}", f"dt={dt!r}",
                                                    f"t_final={SING_T_FINAL!r}", FULL_SAMPLES])
    tr = simulate_all(sc)[0]
    g = {k: sc.gain(k) for k in ("beta1", "psi1", "phi1", "delta", "theta")}
    varpi, sigma = omega_coeffs(g["phi1"], g["delta"], g["theta"])
    x1, x2 = tr["x1"][:, 0], tr["x2"][:, 0]
    t_z = float(zero_time(tr)[0])
    band = (np.abs(x1) <= SING_BAND) & (tr.t < t_z)  # the crossing, before s = 0
    dw = np.array([omega_prime(float(x), g["psi1"], g["phi1"], g["delta"], g["theta"], varpi, sigma) for x in x1[band]])
    term = np.abs(g["beta1"] * dw * x2[band])
    near = int(np.argmin(np.abs(x1[band])))
    return Crossing(u_peak=float(np.abs(tr["u"][band, 0]).max()), term=float(term.max()),
                    x1_min=float(np.abs(x1[band][near])), x2=float(x2[band][near]))


def facts_singularity() -> Facts:
    off, on = shown("vdp-test1", SING_OFF), shown("vdp-test1", SING_RUNS)
    sc = on.scenario
    g = {k: sc.gain(k) for k in ("beta1", "phi1", "theta")}
    delta = sc.gain("delta")
    varpi, sigma = omega_coeffs(g["phi1"], delta, g["theta"])
    f = Facts({"x0": state_text(SING_X0), "delta": g3(delta), "delta_off": g3(PATCH_OFF_DELTA), "phi1": g3(g["phi1"]),
               "band": g3(SING_BAND), "u_unit": unit_of(sc, "u"),
               "slope0": g3(omega1_prime(0.0, g["phi1"], delta, g["theta"], varpi, sigma))})
    for k, dt in enumerate(SING_DTS):
        f[f"dt{k}"] = g3(dt)
        for key, d in (("on", delta), ("off", PATCH_OFF_DELTA)):
            c = crossing(d, dt)
            f[f"u_{key}{k}"], f[f"term_{key}{k}"] = g3(c.u_peak), g3(c.term)
            f[f"x1_{key}{k}"], f[f"x2_{key}{k}"] = f"{c.x1_min:.1e}", g3(c.x2)
    # Without the patch the term is beta1 phi1 |x1|^(phi1 - 1) |x2|: its value at the nearest sample.
    c = crossing(PATCH_OFF_DELTA, SING_DTS[-1])
    f["term_formula"] = g3(g["beta1"] * g["phi1"] * c.x1_min ** (g["phi1"] - 1.0) * abs(c.x2))
    f["growth"] = f"{crossing(PATCH_OFF_DELTA, SING_DTS[1]).u_peak / crossing(PATCH_OFF_DELTA, SING_DTS[0]).u_peak:.1f}"
    f["u0_on"] = g3(float(abs(on.by_label()["NFNTSMC"]["u"][0, 0])))  # the patched run's peak: at t = 0
    f.cell("u_cell_off", off, "NFNTSMC", "max_u")
    f.cell("u_cell_on", on, "NFNTSMC", "max_u", version=1)
    f.cell("r_off", off, "NFNTSMC", "reaching")
    f.cell("r_on", on, "NFNTSMC", "reaching", version=1)
    return f
