"""The guided tour through the paper, as data: one :class:`TourStep` per screen.

A step names a preset and ``NAME=VALUE`` overrides (:func:`ftsmc.core.overrides.apply_overrides`) to
load, says what to look at, and explains it in markdown. A step with an ``alt`` has a toggle in
the tour panel that loads a second version (the formula as printed, or a contrasting gain) so
both can be seen.

Every number a text quotes is a ``{placeholder}`` filled by the step's ``facts`` function, which
computes it by running the code (simulations, Theorem 2's bounds, the paper's functions); the
template texts hold no numbers of their own beyond equation, figure and step numbers (checked in
``tests/test_tour.py``). Simulations are cached per (preset, overrides), so a step's numbers are
computed once per process.
"""

from __future__ import annotations

import functools
import json
import math
import threading
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from ftsmc.core.batch import run_batch
from ftsmc.core.functions import omega0_coeffs, omega0_prime, omega1_prime, omega_coeffs
from ftsmc.core.metrics import F_CUT, S_TOL, chattering, entered_and_kept, gain_condition_time, observer_rmse
from ftsmc.core.metrics import reaching_time, settling_time
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.plants import free_swing_energy_drift
from ftsmc.core.presets import load_preset
from ftsmc.core.scenario import Scenario, Signal
from ftsmc.core.simulate import simulate_all
from ftsmc.core.trace import Trace

from ftsmc.app.dashboard.views.bounds import channel_bounds

Facts = dict[str, str]


@dataclass(frozen=True)
class TourStep:
    """One screen of the tour."""

    key: str
    title: str
    preset: str
    text: str  # markdown; {name} placeholders are filled from facts()
    look: str  # what to look at, and where (markdown; placeholders allowed)
    overrides: tuple[str, ...] = ()
    alt: tuple[str, tuple[str, ...]] | None = None  # (short toggle label, extra overrides)
    facts: Callable[[], Facts] | None = None
    figure: str | None = None  # an extra chart the panel shows: "sweep"
    notes: str = ""  # the section of docs/paper-notes.md the step explains, if any

    def scenario(self, alt: bool = False) -> Scenario:
        """The scenario this step loads (with the alternative overrides when ``alt``)."""
        extra = self.alt[1] if (alt and self.alt is not None) else ()
        return apply_overrides(load_preset(self.preset), list(self.overrides) + list(extra))

    def numbers(self) -> Facts:
        return self.facts() if self.facts is not None else {}

    def render(self, facts: Facts | None = None) -> tuple[str, str]:
        """(text, look) with the numbers filled in."""
        f = self.numbers() if facts is None else facts
        return self.text.format(**f), self.look.format(**f)


# ---------------------------------------------------------------------------------------------
# Running the code


_cache_lock = threading.Lock()
_locks: dict[tuple, threading.Lock] = {}


def _once(fn):
    """lru_cache that also computes each key once when several tabs ask at the same time."""
    cached = functools.lru_cache(maxsize=None)(fn)

    @functools.wraps(fn)
    def wrapper(*args):
        with _cache_lock:
            lock = _locks.setdefault((fn.__name__, args), threading.Lock())
        with lock:
            return cached(*args)

    wrapper.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
    return wrapper


@_once
def run(preset: str, overrides: tuple[str, ...] = ()) -> tuple[Scenario, tuple[Trace, ...]]:
    """Simulate every run of a preset with overrides (cached)."""
    sc = apply_overrides(load_preset(preset), list(overrides))
    return sc, tuple(simulate_all(sc))


def _by_label(traces: tuple[Trace, ...]) -> dict[str, Trace]:
    return {tr.label: tr for tr in traces}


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


def _bounds(sc: Scenario, channel: int = 0, controller: str = "nfntsmc"):
    return channel_bounds(sc, channel, controller)


def _reach(tr: Trace, channel: int = 0) -> float:
    """The run's reaching time on one channel (NaN if it never reaches)."""
    return float(reaching_time(tr)[channel])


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
#: Magnitudes |x1(0)| of the sweep, in two directions of the phase plane (24 initial states).
SWEEP_RADII = tuple(float(r) for r in np.round(np.geomspace(0.3, 12.0, 12), 3))
SWEEP_DIRECTIONS = ((1.0, 0.0), (-0.8, 0.6))
#: Exponents that make the far-field laws almost linear (a finite-time-like controller).
PSI_LIN = 1.05
NEAR_LINEAR = (f"psi1={PSI_LIN}", f"psi2={PSI_LIN}")


@dataclass(frozen=True)
class Sweep:
    norm: np.ndarray  # |x(0)|
    reaching: np.ndarray
    settling: np.ndarray
    status: tuple[str, ...]
    bound_reaching: float
    bound_total: float


@_once
def sweep(overrides: tuple[str, ...] = ()) -> Sweep:
    """The sweep's 24 initial states simulated with the preset's first run (NFNTSMC-ADO)."""
    sc = apply_overrides(load_preset(SWEEP_PRESET), ["t_final=6", "options.max_samples=3000", *overrides])
    states = [(r * a, r * b) for a, b in SWEEP_DIRECTIONS for r in SWEEP_RADII]
    res = run_batch(sc, [{"x0": x0} for x0 in states], runs=[0])
    b = _bounds(sc)
    return Sweep(
        norm=np.array([math.hypot(*x) for x in states]),
        reaching=res.value("reaching_time", 0)[:, 0],
        settling=res.value("settling_time", 0)[:, 0],
        status=tuple(res.status[:, 0]),
        bound_reaching=b.reaching,
        bound_total=b.total,
    )


# ---------------------------------------------------------------------------------------------
# Facts of each step


def facts_welcome() -> Facts:
    sc, trs = run("arm-test1")
    tr = _by_label(trs)["NFNTSMC"]
    r = reaching_time(tr)
    b = [_bounds(sc, c) for c in (0, 1)]
    return {"Tr": f3(b[0].reaching), "T": f3(b[0].total), "r1": f3(r[0]), "r2": f3(r[1]),
            "n_steps": f"{sc.n_steps:,}", "dt": g3(sc.dt), "s_tol": g3(S_TOL)}


def facts_regions() -> Facts:
    sc, trs = run("fig2-surface")
    g = {k: sc.gain(k) for k in ("alpha1", "beta1", "psi1", "phi1", "delta")}
    r_x2 = g["alpha1"] * g["delta"] + g["beta1"] * g["delta"] ** g["phi1"]
    reach = [_reach(tr) for tr in trs]
    b = _bounds(sc)
    return {
        "delta": g3(g["delta"]), "Rx2": g3(r_x2),
        "slope_in": g3(g["alpha1"] + g["beta1"] * g["phi1"]),
        "slope_out": g3((g["alpha1"] + g["beta1"]) * g["psi1"]),
        "far_time": f3(1.0 / ((g["alpha1"] + g["beta1"]) * (g["psi1"] - 1.0))),
        "reach_min": f3(min(reach)), "reach_max": f3(max(reach)), "Tr": f3(b.reaching),
        "labels": ", ".join(tr.label for tr in trs),
    }


def facts_omega() -> Facts:
    sc, trs = run("fig1-omega")
    phi1, delta, theta = sc.gain("phi1"), sc.gain("delta"), sc.gain("theta")
    varpi, sigma = omega_coeffs(phi1, delta, theta)
    varpi0, sigma0 = omega0_coeffs(phi1, delta)
    s1 = omega1_prime(0.0, phi1, delta, theta, varpi, sigma)
    s0 = omega0_prime(0.0, phi1, delta, varpi0, sigma0)
    nf = next(tr for tr in trs if tr.controller == "nfntsmc")
    fn = next(tr for tr in trs if tr.controller == "fntsmc")
    target = delta / 100
    t1, t0 = _time_below(nf, "x1", target), _time_below(fn, "x1", target)
    return {"frac": _num(target / delta), "delta": g3(delta), "phi1": g3(phi1), "theta": g3(theta), "slope1": f"{s1:.2f}", "slope0": f"{s0:.2f}",
            "ratio": f"{s1 / s0:.1f}", "target": g3(target), "t1": f3(t1), "t0": f3(t0)}


def facts_test1() -> Facts:
    sc, trs = run("vdp-test1")
    by = {tr.controller: tr for tr in trs}
    out = {"x0": state_text(sc.runs[0].x0), "s_tol": g3(S_TOL)}
    for ctrl in ("nfntsmc", "fntsmc", "ntsmc"):
        out[f"r_{ctrl}"] = f3(_reach(by[ctrl]))
        out[f"b_{ctrl}"] = f3(_bounds(sc, 0, ctrl).reaching)
    return out


def facts_fixed_time() -> Facts:
    sc, trs = run(SWEEP_PRESET, FIXED_TIME_OVERRIDES)
    fixed, linear = sweep(), sweep(NEAR_LINEAR)
    small, large = np.argmin(fixed.norm), np.argmax(fixed.norm)
    ok_f, ok_l = np.isfinite(fixed.reaching), np.isfinite(linear.reaching)
    reach = [_reach(tr) for tr in trs]
    settle = [float(settling_time(tr)[0]) for tr in trs]
    b = _bounds(sc)
    bl = _bounds(apply_overrides(sc, list(NEAR_LINEAR)))
    return {
        "n": str(fixed.norm.size), "rmin": g3(fixed.norm.min()), "rmax": g3(fixed.norm.max()),
        "f_small": f3(fixed.reaching[small]), "f_large": f3(fixed.reaching[large]),
        "f_max": f3(np.nanmax(fixed.reaching)), "f_set_max": f3(np.nanmax(fixed.settling)),
        "l_small": f3(linear.reaching[small]), "l_large": f3(linear.reaching[large]),
        "l_set_small": f3(linear.settling[small]), "l_set_large": f3(linear.settling[large]),
        "f_ok": f"{int(ok_f.sum())}/{fixed.norm.size}", "l_ok": f"{int(ok_l.sum())}/{linear.norm.size}",
        "Tr": f3(fixed.bound_reaching), "T": f3(fixed.bound_total),
        "Tr_lin": f3(bl.reaching), "T_lin": f3(bl.total),
        "runs": str(len(trs)), "reach_max": f3(max(reach)), "settle_max": f3(max(settle)),
        "x0_far": ", ".join(f"({x[0]:g}, {x[1]:g})" for x in FIXED_TIME_EXTRA),
        "Tr_test3": f3(b.reaching), "T_test3": f3(b.total),
        "psi1": g3(sc.gain("psi1")), "psi2": g3(sc.gain("psi2")), "psi_lin": g3(PSI_LIN),
        "d": signal_text(sc.disturbance),
    }


def facts_observer_vdp() -> Facts:
    sc, trs = run("vdp-test2")
    tr = _by_label(trs)["NFNTSMC-ADO"]
    late = tr.t > OBS_FROM
    return {
        "d": signal_text(sc.disturbance), "from": g3(OBS_FROM),
        "rmse": g3(float(observer_rmse(tr, t_start=OBS_FROM)[0])),
        "gain_t": f3(float(gain_condition_time(tr)[0])),
        "dmax": g3(float(np.abs(tr["D_dot"][tr.t > 0.01, 0]).max())),
        "vmin": g3(float(tr["v"][late, 0].min())), "vmax": g3(float(tr["v"][late, 0].max())),
        "eta1": g3(sc.gain("eta1")), "vd": _num(sc.gain("vd")), "eps0": _num(sc.gain("eps0")),
    }


def facts_observer_arm() -> Facts:
    sc, trs = run("arm-test2")
    tr = _by_label(trs)["NFNTSMC-ADO"]
    rmse = observer_rmse(tr, t_start=OBS_FROM)
    gt = gain_condition_time(tr)
    dmax = np.abs(tr["D_dot"][tr.t > 0.01]).max(axis=0)
    d = f"({signal_text(sc.disturbance, 0)}, {signal_text(sc.disturbance, 1)})"
    return {"d": d, "from": g3(OBS_FROM), "rmse1": g3(rmse[0]), "rmse2": g3(rmse[1]), "gt1": f3(gt[0]), "gt2": f3(gt[1]),
            "dmax1": g3(dmax[0]), "dmax2": g3(dmax[1]), "a4_1": g3(sc.gain("alpha4", 0)), "a4_2": g3(sc.gain("alpha4", 1))}


def facts_chattering() -> Facts:
    _, vdp = run("vdp-test2")
    _, arm = run("arm-test2")
    v, a = _by_label(vdp), _by_label(arm)
    cv = {k: float(chattering(tr)[0]) for k, tr in v.items()}  # the Metrics tab's definition
    ca = {k: chattering(tr) for k, tr in a.items()}
    half = {k: tr.t >= 0.5 * tr.t[-1] for k, tr in a.items()}
    ua = {k: np.sqrt(np.mean(tr["u"][half[k]] ** 2, axis=0)) for k, tr in a.items()}  # u's own RMS there
    uv = {k: float(np.sqrt(np.mean(tr["u"][tr.t >= 0.5 * tr.t[-1], 0] ** 2))) for k, tr in v.items()}
    share = max([cv[k] / uv[k] for k in cv] + [float(x) for k in ca for x in ca[k] / ua[k]])
    sv = {k: _max_after(tr, "s", STEADY_FROM) for k, tr in v.items()}
    sa = {k: [_max_after(tr, "s", STEADY_FROM, c) for c in (0, 1)] for k, tr in a.items()}
    ado, no = "NFNTSMC-ADO", "NFNTSMC"
    return {"from": g3(STEADY_FROM), "f_cut": g3(F_CUT), "share": f"{100 * share:.2g}",
        "cv_ado": g3(cv[ado]), "cv_no": g3(cv[no]), "uv": g3(uv[ado]),
        "ca1_ado": g3(ca[ado][0]), "ca1_no": g3(ca[no][0]), "ca2_ado": g3(ca[ado][1]), "ca2_no": g3(ca[no][1]),
        "ua1": g3(ua[ado][0]), "ua2": g3(ua[ado][1]),
        "sv_ado": g3(sv[ado]), "sv_no": g3(sv[no]),
        "sa1_ado": g3(sa[ado][0]), "sa1_no": g3(sa[no][0]), "sa2_ado": g3(sa[ado][1]), "sa2_no": g3(sa[no][1]),
    }


def facts_load() -> Facts:
    sc, trs = run("arm-load")
    _, base = run("arm-load", ("plant.load_change=none",))
    by, no_load = _by_label(trs), _by_label(base)
    lc = sc.plant.load_change
    assert lc is not None
    out = {"t_load": g3(lc.t), "m2_new": g3(lc.m2), "m2": g3(sc.plant.params.m2),  # type: ignore[union-attr]
           "win": g3(LOAD_WINDOW), "s_tol": g3(S_TOL)}
    window = (trs[0].t >= lc.t) & (trs[0].t <= lc.t + LOAD_WINDOW)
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


def _reaching_pair(preset: str, overrides: tuple[str, ...], alt: tuple[str, ...], controller: str = "nfntsmc"):
    sc, default = run(preset, overrides)
    _, printed = run(preset, overrides + alt)
    d = [tr for tr in default if tr.controller == controller]
    p = [tr for tr in printed if tr.controller == controller]
    return sc, d, p


LOG_OVERRIDES = ("alpha2=0.5", "beta2=4")


def facts_log_term() -> Facts:
    sc, trs = run("vdp-test1", LOG_OVERRIDES)
    tr = next(t for t in trs if t.controller == "nfntsmc")
    derived = channel_bounds(sc, 0, "nfntsmc")
    printed = channel_bounds(apply_overrides(sc, ["options.bounds_as_printed=true"]), 0, "nfntsmc")
    paper = load_preset("vdp-test1")
    p_derived = channel_bounds(paper, 0, "nfntsmc")
    p_printed = channel_bounds(apply_overrides(paper, ["options.bounds_as_printed=true"]), 0, "nfntsmc")
    a2, b2 = sc.gain("alpha2"), sc.gain("beta2")
    return {"a2": g3(a2), "b2": g3(b2), "Tr_d": f3(derived.reaching), "Tr_p": f3(printed.reaching),
            "reach": f3(_reach(tr)), "ratio": g3(b2 / a2),
            "paper_d": f3(p_derived.reaching), "paper_p": f3(p_printed.reaching),
            "a2_paper": g3(paper.gain("alpha2")), "b2_paper": g3(paper.gain("beta2"))}


def facts_omega_dot() -> Facts:
    sc, d, p = _reaching_pair("vdp-test1", (), ("options.omega_dot_as_printed=true",), "nfntsmc")
    _, dall = run("vdp-test1")
    _, pall = run("vdp-test1", ("options.omega_dot_as_printed=true",))
    out = {"Tr": f3(_bounds(sc).reaching),
           "r_d": f3(_reach(d[0])), "r_p": f3(_reach(p[0])),
           "u_d": f"{float(np.abs(d[0]['u']).max()):.0f}", "u_p": f"{float(np.abs(p[0]['u']).max()):.3g}"}
    for tr in pall:
        out[f"p_{tr.controller}"] = f3(_reach(tr))
    for tr in dall:
        out[f"d_{tr.controller}"] = f3(_reach(tr))
    return out


def facts_reaching_exponent() -> Facts:
    sc, d, p = _reaching_pair("vdp-test3", (), ("options.reaching_as_printed=true",))
    lemma2 = channel_bounds(apply_overrides(sc, ["options.reaching_as_printed=true"]), 0, "nfntsmc").reaching
    rd = [_reach(tr) for tr in d]
    rp = [_reach(tr) for tr in p]
    return {"Tr": f3(_bounds(sc).reaching), "Tr_l2": f3(lemma2),
            "d_list": " / ".join(f3(x) for x in rd), "p_list": " / ".join(f3(x) for x in rp),
            "above": str(sum(x > _bounds(sc).reaching for x in rp)), "n": str(len(rp))}


def facts_feedforward() -> Facts:
    sc, d, p = _reaching_pair("arm-test1", (), ("options.feedforward_as_printed=true",))
    rd, rp = reaching_time(d[0]), reaching_time(p[0])
    return {"Tr": f3(_bounds(sc).reaching), "d1": t3(rd[0]), "d2": t3(rd[1]), "p1": t3(rp[0]), "p2": t3(rp[1])}


CG_PRINTED = ("options.coriolis_as_printed=true", "options.gravity_as_printed=true")


def facts_coriolis_gravity() -> Facts:
    sc, d, p = _reaching_pair("arm-test1", (), CG_PRINTED)
    rd, rp = reaching_time(d[0]), reaching_time(p[0])
    diff_ms = 1e3 * float(np.nanmax(np.abs(rd - rp)))
    de = float(np.abs(d[0]["e1"] - p[0]["e1"]).max())
    spacing = 1e3 * float(d[0].t[1] - d[0].t[0])
    apart = (f"the same at the trace's sample spacing of {g3(spacing)} ms" if diff_ms == 0
             else f"{g3(diff_ms)} ms apart")
    return {"de": g3(de), "apart": apart, "swing": g3(SWING_SECONDS), "drift_ok": f"{free_swing_energy_drift(False, False, SWING_SECONDS):.1g}",
            "drift_c": pct(free_swing_energy_drift(True, False, SWING_SECONDS)), "drift_g": pct(free_swing_energy_drift(False, True, SWING_SECONDS)),
            "d1": f3(rd[0]), "d2": f3(rd[1]), "p1": f3(rp[0]), "p2": f3(rp[1]), "diff_ms": f"{diff_ms:.2g}"}


def facts_live() -> Facts:
    sc = load_preset("arm-test2")
    b = [_bounds(sc, c) for c in (0, 1)]
    return {"Tr": f3(max(x.reaching for x in b)), "m2": g3(sc.plant.params.m2)}  # type: ignore[union-attr]


# The fixed-time step adds far initial states to vdp-test3's three.
FIXED_TIME_EXTRA = ((12.0, 0.0), (-9.6, 7.2), (0.3, 0.0))
FIXED_TIME_OVERRIDES = (
    "runs=" + json.dumps([{"label": f"x0 = ({a:g}, {b:g})", "controller": "nfntsmc", "observer": True, "x0": [a, b]}
                          for a, b in ((2.5, -0.5), (5.0, -2.0), (8.0, -1.0)) + FIXED_TIME_EXTRA]),
)


# ---------------------------------------------------------------------------------------------
# The steps


STEPS: tuple[TourStep, ...] = (
    TourStep(
        key="welcome",
        title="What the paper promises",
        preset="arm-test1",
        facts=facts_welcome,
        text="""The paper controls **second-order systems** (1): ẋ1 = x2, ẋ2 = F(x) + B(x)u + D, where D lumps
every disturbance and model error. Its controller, **NFNTSMC-ADO**, has three parts:

1. a **sliding surface** s (15) with three regions, on which the error dies out in *fixed time*;
2. a **reaching law** (37)-(38) that brings s to zero in fixed time;
3. an **adaptive disturbance observer** (18)-(25) whose estimate D̂ is subtracted in u.

*Fixed time* means one time bound for every initial state. For the two-link arm loaded now
(Section IV.B, test 1, {n_steps} steps of dt = {dt} s), Theorem 2 gives T_r = {Tr} s to reach s = 0
and T = {T} s in all; the simulated NFNTSMC reaches its surfaces at {r1} s (joint 1) and {r2} s
(joint 2).

Each step of this tour loads a scenario into the dashboard (your own edits are replaced) and tells
you where to look. Use **Next** and **Back**; where a step has a tick box (*as printed*), it loads a second version.""",
        look="The **3D view**: each arm follows its grey ghost (the desired q_d). The **Metrics** tab lists "
             "every run's reaching and settling times against the bounds.",
    ),
    TourStep(
        key="regions",
        title="The three regions of the surface (Fig. 2)",
        preset="fig2-surface",
        facts=facts_regions,
        notes="Modelling choices: switched exponents at |y| = 1",
        text="""On s = 0 the surface (15) fixes the velocity as a function of the position, x2 = −(α1 sig(x1)^κ1 + β1 ω(x1)),
and (17) splits it into three laws:

- **|x1| > 1** (pink): x2 = −(α1 + β1) sig(x1)^ψ1. A power above one pulls hard from far away: back to
  |x1| = 1 within 1/((α1+β1)(ψ1−1)) = {far_time} s *from any distance*.
- **δ < |x1| ≤ 1** (blue): x2 = −α1 x1 − β1 sig(x1)^φ1. The fractional power φ1 < 1 is a *terminal*
  law: it would reach 0 in finite time.
- **|x1| ≤ δ = {delta}** (green): the patch ω = ϖ sin x1 + σ sig(x1)^θ of (16) replaces sig(x1)^φ1,
  whose slope is infinite at 0 and would make u (38) singular.

This preset widens δ to {delta} so the inner region is visible. The state ends in Theorem 2's region R:
|x1| ≤ δ, |x2| ≤ α1δ + β1δ^φ1 = {Rx2}. The surface is continuous at |x1| = 1, but its slope jumps from
α1 + β1φ1 = {slope_in} to (α1 + β1)ψ1 = {slope_out}, so u jumps (finitely) when x1 crosses ±1.

The three runs ({labels}) reach s = 0 between {reach_min} s and {reach_max} s (bound T_r = {Tr} s).""",
        look="The **Phase plane** tab: the shaded regions, the black surface and the three trajectories "
             "landing on it; the zoom below shows the green patched region.",
    ),
    TourStep(
        key="omega",
        title="Why ω1 beats ω0 near zero (Fig. 1)",
        preset="fig1-omega",
        facts=facts_omega,
        text="""Inside |x1| ≤ δ both patches are smooth at 0, so there the error decays exponentially, not in
finite time (Remark 4). What matters is how steep the patch is: on s = 0 the decay rate near 0 is
α1 + β1 ω'(0).

With the paper's Fig. 1 values (δ = {delta}, φ1 = {phi1}, θ = {theta}) the paper's sine patch ω1 (14)
starts with slope ω1'(0) = {slope1}, the quadratic patch ω0 (13) of [37] with ω0'(0) = {slope0}: {ratio}
times less. ω1 lies above ω0 on the whole of (0, δ).

The two runs start at x1 = δ on the surface. NFNTSMC (ω1) gets below {frac} δ = {target} at {t1} s,
FNTSMC (ω0) at {t0} s.""",
        look="The **Phase plane** tab, bottom chart: ω0 and ω1 on [0, δ] (left) and x1(t) on the surface from "
             "x1 = δ (right, log scale). The **Time series** show the two runs' x1.",
    ),
    TourStep(
        key="test1",
        title="Three controllers compared (Fig. 3)",
        preset="vdp-test1",
        facts=facts_test1,
        text="""The Van der Pol circuit (50) from x(0) = {x0}, no disturbance, three controllers with the same gains:

| controller | surface, law | reaching time | its bound |
| --- | --- | --- | --- |
| NFNTSMC | (54)-(55), Lemma 3 | {r_nfntsmc} s | {b_nfntsmc} s |
| FNTSMC | (56)-(57), Lemma 2 | {r_fntsmc} s | {b_fntsmc} s |
| NTSMC | (58)-(59), Lemma 1 | {r_ntsmc} s | {b_ntsmc} s |

Reaching time: |s| ≤ {s_tol} from then on. The ordering is the paper's claim: Lemma 3's switched
exponents γ make the reaching law (37) stronger than Lemma 2's and Lemma 1's.""",
        look="**Time series**: s of the three runs (Fig. 3c) with the T_r marker; **Metrics** for the table.",
    ),
    TourStep(
        key="fixed_time",
        title="Fixed time, not finite time (Fig. 7)",
        preset=SWEEP_PRESET,
        overrides=FIXED_TIME_OVERRIDES,
        alt=(f"ψ = {PSI_LIN:g}", NEAR_LINEAR),
        facts=facts_fixed_time,
        figure="sweep",
        text="""*Finite-time* control reaches the target in a time that grows with the distance of the initial
state; *fixed-time* control (Definition 1) has one bound for all of them. Loaded: test 3's three
initial states plus {x0_far}, NFNTSMC-ADO under test 2's disturbance d = {d}. All {runs} runs reach s = 0
by {reach_max} s and settle in R by {settle_max} s: T_r = {Tr_test3} s and T = {T_test3} s hold.

The chart below is a sweep of {n} initial states with |x(0)| from {rmin} to {rmax} (two directions):

- **the paper's gains** (ψ1 = {psi1}, ψ2 = {psi2}): the reaching time goes from {f_small} s to {f_large} s and never
  exceeds {f_max} s (bound {Tr} s); settling at most {f_set_max} s (bound {T} s). It saturates.
- **ψ1 = ψ2 = {psi_lin}** (the far-field powers almost linear, close to a finite-time design): the reaching
  time grows from {l_small} s to {l_large} s, settling from {l_set_small} s to {l_set_large} s, and the
  bound becomes T_r = {Tr_lin} s (T = {T_lin} s): the 1/(ψ−1) terms of (42) and (45) blow up as ψ → 1.

Runs that stayed finite: {f_ok} and {l_ok}. Tick **ψ = {psi_lin}** above to load that version into the dashboard.""",
        look="The **Metrics** tab (every run against T_r and T) and the **Phase plane**; the sweep chart below "
             "this text.",
    ),
    TourStep(
        key="observer_vdp",
        title="The observer and its adaptive gain (Figs. 4, 5)",
        preset="vdp-test2",
        facts=facts_observer_vdp,
        notes="Modelling choices: Λ needs ė; gaps v_d, ε0",
        text="""Test 2 adds d = {d}. The observer (18) runs a copy φ of the velocity
driven by the model plus D̂; by (19) its sliding variable Λ equals D̂ − D, and the sliding-mode law
for D̂ drives Λ to 0 in finite time (Theorem 1) as long as the switching gain **v(t) > |Ḋ|**.

|Ḋ| is not known (it reaches {dmax} here), so v adapts (22)-(25): a fal filter χ tracks −v sign(Λ),
whose average on Λ = 0 is Ḋ, and v is pushed to |χ|/η0 + η1 (η1 = {eta1}). From t = {from} s, v stays
between {vmin} and {vmax}.

Measured: v > |Ḋ| holds from t = {gain_t} s to the end; after {from} s the RMS of D̂ − D is {rmse}. The
paper leaves v_d and ε0 open; v_d = {vd}, ε0 = {eps0} satisfy Proposition 1's (27) (see the notes).""",
        look="**Time series**: D against D̂ (Fig. 4) and v against |Ḋ| (Fig. 5) for NFNTSMC-ADO.",
    ),
    TourStep(
        key="observer_arm",
        title="The arm's observer (Figs. 11, 12)",
        preset="arm-test2",
        facts=facts_observer_arm,
        notes="Modelling choices: where d enters the arm",
        text="""On the arm (60) d = {d} is a joint torque, so by (61) the observer estimates the
lumped **D = M0⁻¹ d**, an acceleration, not d itself (Figs. 11-12 label it d). That is what the
charts plot.

Measured per joint: v > |Ḋ| from t = {gt1} s and {gt2} s to the end (max |Ḋ| = {dmax1} and {dmax2});
after {from} s the RMS of D̂ − D is {rmse1} and {rmse2}. Joint 2's estimate law has α4 = β4 = {a4_2}
against joint 1's {a4_1}.""",
        look="**Time series**, Joint 1 then Joint 2 (the Joint menu): D against D̂ and v against |Ḋ|.",
    ),
    TourStep(
        key="chattering",
        title="Chattering with and without the observer (Figs. 6, 13, 14)",
        preset="vdp-test2",
        facts=facts_chattering,
        notes="Modelling choices: chattering; NFNTSMC without the observer",
        text="""The paper says NFNTSMC-ADO "substantially" reduces chattering. With the continuous reaching laws
simulated here, neither run chatters: chattering, as the Metrics tab measures it, is the RMS of u above
{f_cut} Hz over the second half of the run (u's own RMS there in brackets):

| | NFNTSMC-ADO | NFNTSMC |
| --- | --- | --- |
| Van der Pol | {cv_ado} ({uv}) | {cv_no} |
| arm, joint 1 | {ca1_ado} ({ua1}) | {ca1_no} |
| arm, joint 2 | {ca2_ado} ({ua2}) | {ca2_no} |

At most {share} % of u: (38) has no discontinuous term, and the only sign() terms are inside the
observer ((18), (22)), in rates that are integrated into D̂. (The total variation of u per second would
measure d itself: u cancels d.)

The clear difference is **accuracy**: without the observer (55) has no term that rejects d, so s does
not converge. Largest |s| for t ≥ {from} s: {sv_ado} with the observer against {sv_no} without (Van der
Pol); on the arm {sa1_ado} / {sa2_ado} against {sa1_no} / {sa2_no}.""",
        look="**Time series**: s and u of both runs (Fig. 6); the offset of NFNTSMC's s is the visible difference.",
    ),
    TourStep(
        key="load",
        title="A sudden load (Figs. 15, 16)",
        preset="arm-load",
        facts=facts_load,
        text="""At t = {t_load} s the second link's mass jumps from {m2} kg to {m2_new} kg; the controller's model
keeps {m2} kg, so D gains a state- and input-dependent part that the observer has to pick up.

What the load adds to the tracking error ξ1 in the {win} s after the jump (the same run without the
load subtracted), joint 1 / joint 2: **{de1_ado} / {de2_ado} rad** with the observer, {de1_no} / {de2_no}
rad without. Largest |s| in that window: {s1_ado} / {s2_ado} with the observer, {s1_no} / {s2_no} without.

With the observer, {recovery}: the "nominal performance recovery" of the paper.""",
        look="**Time series** around t = {t_load} s: ξ1 (Fig. 15) and s (Fig. 16). To do it yourself, open the "
             "**Live** tab, switch live mode on and press **Load**.",
    ),
    TourStep(
        key="log_term",
        title="Printed vs theory: the log term of the bounds",
        preset="vdp-test1",
        overrides=LOG_OVERRIDES,
        alt=("as printed", ("options.bounds_as_printed=true",)),
        facts=facts_log_term,
        notes="Errors 1: the logarithmic term of (6), (8), (42), (45), (47)",
        text="""Lemma 2 (6), Lemma 3 (8) and Theorem 2 (42), (45), (47) print the log term as
ln(1 + α/β) / (β(1 − φ)). Carrying out the integral of (10) gives **ln(1 + α/β) / (α(1 − φ))**: the
printed form has β where α belongs.

In every example of the paper α = β, and the two forms agree (Van der Pol, α2 = β2 = {a2_paper}: T_r =
{paper_d} s derived, {paper_p} s printed). Here α2 = {a2}, β2 = {b2}: the derived T_r is {Tr_d} s, the printed one {Tr_p} s,
and the simulated NFNTSMC reaches s = 0 at **{reach} s**: the printed "bound" is broken, the derived one
holds. For α ≠ β the printed value is off by the factor β/α = {ratio}.""",
        look="The **Metrics** tab: T_r and the measured reaching time. Tick **as printed** to switch the bounds "
             "to the printed form: the simulation does not change, the bound does.",
    ),
    TourStep(
        key="omega_dot",
        title="Printed vs theory: x2 twice in ω̇ (35), (36)",
        preset="vdp-test1",
        alt=("as printed", ("options.omega_dot_as_printed=true",)),
        facts=facts_omega_dot,
        notes="Errors 2: ω̇ in (35), (36), (38)",
        text="""(36) defines ω̇(x1) with x2 already inside, and (35)/(38) multiply it by x2 again: β1 ω̇ x2 has the
units of x2². The chain rule on (16) gives d/dt ω(x1) = ω'(x1) x2, once.

With the printed form u no longer cancels the surface's drift and the reaching law (37) does not hold.
Reaching times, chain rule → as printed: NFNTSMC {d_nfntsmc} s → {p_nfntsmc} s (bound {Tr} s),
FNTSMC {d_fntsmc} s → {p_fntsmc} s, NTSMC {d_ntsmc} s → {p_ntsmc} s. The largest |u| of NFNTSMC goes
from {u_d} to {u_p}.""",
        look="**Time series**: s and u; tick **as printed** to load the printed form (NFNTSMC misses T_r).",
    ),
    TourStep(
        key="reaching_exponent",
        title="Printed vs theory: the reaching exponent of (53), (55)",
        preset="vdp-test3",
        alt=("as printed", ("options.reaching_as_printed=true",)),
        facts=facts_reaching_exponent,
        notes="Errors 3: the reaching term of (53) and (55)",
        text="""The Van der Pol laws (53) and (55) print the reaching term −β2 sig(s)^φ2, whereas (37) and (38) use
sig(s)^γ2. With φ2 the reaching dynamics are Lemma 2's system, whose bound is {Tr_l2} s; the bound the
paper reports for test 3 is Lemma 3's value, T_r = {Tr} s, so the paper's own number implies γ2.

Test 3's three runs reach s = 0 at {d_list} s with γ2 (all below {Tr} s) and at {p_list} s as printed:
{above} of {n} above it.""",
        look="**Metrics**: the three reaching times against T_r; tick **as printed** to load the printed law.",
    ),
    TourStep(
        key="feedforward",
        title="Printed vs theory: the tracking feed-forward of (63)",
        preset="arm-test1",
        alt=("as printed", ("options.feedforward_as_printed=true",)),
        facts=facts_feedforward,
        notes="Errors 4: the feed-forward of (63)",
        text="""For tracking, (63) writes the error dynamics with F(ξ) = f(x) − q̇d. But ξ̇2 = q̈ − q̈d, so the
feed-forward must be **f(x) − q̈d** (units of acceleration).

NFNTSMC reaching times, joint 1 / joint 2: {d1} / {d2} with q̈d, {p1} / {p2} as printed (bound
T_r = {Tr} s; "never": |s| does not stay within the tolerance for the last second of the run).""",
        look="**Time series**: ξ1 and s of both joints; tick **as printed** to load the printed F.",
    ),
    TourStep(
        key="coriolis_gravity",
        title="Printed vs theory: Coriolis and gravity of (60)",
        preset="arm-test1",
        alt=("as printed", CG_PRINTED),
        facts=facts_coriolis_gravity,
        notes="Errors 5: Coriolis matrix and gravity vector of (60)",
        text="""The printed C(q, q̇) of (60) swaps the velocity indices, and G1 has cos q2 where the potential gives
cos q1. A check: let the arm swing freely (u = d = 0) for {swing} s. With the energy-consistent C and
G its energy changes by a relative {drift_ok}; with the printed C by {drift_c} %, with the printed G by
{drift_g} %.

In the closed loop the effect is small, because the controller's model uses the same equations and
cancels them: NFNTSMC reaches its surfaces at {d1} / {d2} s with the consistent model and {p1} / {p2} s
with the printed one ({apart}); the tracking
errors ξ1 of the two runs differ by at most {de} rad.""",
        look="**Time series** and the **3D arm**; tick **as printed** to load the printed C and G (plant and model).",
    ),
    TourStep(
        key="live",
        title="Now push it yourself: live mode",
        preset="arm-test2",
        facts=facts_live,
        text="""The smaller typos of the paper ((13) lacks a separator, (62) writes Λ̇ for Λ, (41) and (44) swap V
indices, g in "N/s²", (34) needs |Ḋ|) change no result; docs/paper-notes.md lists them with the gaps
the paper leaves open.

Last: the **Live** tab runs the arm (or the circuit) at wall-clock speed. Switch it on and, while it
runs, move a gain in **Gains**, **kick** a joint, change the **load** (m2 = {m2} kg now) or add
measurement **noise**, and watch D̂ follow D and s return to zero, within T_r = {Tr} s of a kick that
knocks s off the surface.""",
        look="The **Live** tab (left) and the live charts (right).",
    ),
)


def step_index(key: str) -> int:
    for i, s in enumerate(STEPS):
        if s.key == key:
            return i
    raise KeyError(key)
