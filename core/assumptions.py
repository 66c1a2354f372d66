"""Did Theorem 2's assumptions hold in a run? One honest line per effect of the real loop.

Theorem 2 (and Theorem 1 for the observer) is proved for a continuous-time law (38) acting on
the exact state through an ideal actuator: any u, at once. A run with a saturated or
rate-limited actuator, a lag, an input delay, noisy or quantized measurements, or a controller
sample time too coarse for its reaching law is outside that proof, and a measured time "within
the bound" or "over it" then means nothing about the theorem. :func:`assumption_checks` says
which assumptions held, with the numbers (``"u saturated for 0.31 s"``).

The sample-time check is the discrete reaching law's own limit: with u held over Ts, the surface
moves like one explicit Euler step of s' = -r(s) (39), s_{k+1} = s_k - Ts r(s_k), which overshoots
0 (|s_{k+1}| > |s_k|) wherever Ts r(s)/|s| > 2. For (37) r(s)/|s| grows without bound as
|s| -> 0 (the phi2 < 1 term) and as |s| -> inf (the psi2 > 1 term), so every Ts > 0 leaves

* a band |s| < s_band(Ts) that the sampled law cannot hold s below (chattering at the sample
  rate instead of sliding), and
* a largest |s(0)| = s_over(Ts) beyond which the first samples overshoot (and may diverge).

The check fails when s_band exceeds the reaching metric's tolerance (the measured "reach" can
then not be kept) or |s(0)| exceeds s_over. See docs/paper-notes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .laws import law
from .layout import CONTROLLER_IDS
from .metrics import S_TOL, entered_and_kept
from .model import Scenario
from .plugin_laws import Evaluator
from .simulate import pack_gains
from .trace import Trace

__all__ = ["Assumption", "assumption_checks", "reaching_band", "overshoot_limit", "broken"]


@dataclass(frozen=True)
class Assumption:
    """One assumption of Theorem 2: a short name, whether it held in the run, and why (one line)."""

    name: str
    held: bool
    text: str


def _ratio(sc: Scenario, controller: str, c: int):
    """s -> r(s) / s of the controller's reaching law on channel c.

    A law with internal state is read at w = 0 (STA: k1 |s|^1/2 sign(s) alone), the memoryless part
    that one held sample applies on top of its state's value.
    """
    G, K = pack_gains(sc)
    ev, printed = Evaluator(law(controller), G, K, c), sc.options.reaching_as_printed
    return lambda s: ev.reaching(s, printed, 0.0) / s


def _last_safe(overshoots, *, safe: float, unsafe: float) -> float:
    """10**e at the boundary between the exponents e of |s| where one held sample does not
    overshoot 0 and where it does, by 60 bisections from ``safe`` towards ``unsafe`` (the safe side)."""
    for _ in range(60):
        mid = 0.5 * (safe + unsafe)
        if overshoots(mid):
            unsafe = mid
        else:
            safe = mid
    return 10.0**safe


def reaching_band(sc: Scenario, controller: str, c: int = 0, ts: float | None = None) -> float:
    """The |s| below which one sample of the held reaching law overshoots 0: Ts r(s) / s = 2.

    Bisection on log |s| over [1e-300, 1] (r(s)/s decreases there for every controller in
    ftsmc.core.controllers). 0 when Ts r(s)/s < 2 down to 1e-300.
    """
    ts = sc.ts if ts is None else ts
    _r_over_s = _ratio(sc, controller, c)
    if ts * _r_over_s(1e-300) < 2.0:
        return 0.0
    if ts * _r_over_s(1.0) > 2.0:
        return 1.0
    return _last_safe(lambda e: ts * _r_over_s(10.0**e) > 2.0, safe=0.0, unsafe=-300.0)


def overshoot_limit(sc: Scenario, controller: str, c: int = 0, ts: float | None = None) -> float:
    """The |s| above 1 beyond which one held sample overshoots 0 (inf when none below 1e12)."""
    ts = sc.ts if ts is None else ts
    _r_over_s = _ratio(sc, controller, c)
    if ts * _r_over_s(1e12) < 2.0:
        return math.inf
    if ts * _r_over_s(1.0) > 2.0:
        return 1.0
    return _last_safe(lambda e: ts * _r_over_s(10.0**e) > 2.0, safe=0.0, unsafe=12.0)


def _joints(values: tuple[float, ...] | list[float], unit: str, nc: int) -> str:
    if nc == 1:
        return f"{values[0]:.3g}{unit}"
    return ", ".join(f"{v:.3g}{unit} (joint {i + 1})" for i, v in enumerate(values) if v > 0) or f"0{unit}"


def _ms(x: float) -> str:
    return f"{x * 1e3:.3g} ms" if x < 1.0 else f"{x:.3g} s"


def assumption_checks(sc: Scenario, tr: Trace, *, s_tol: float = S_TOL) -> list[Assumption]:
    """What the run did to Theorem 2's assumptions; empty for the paper's ideal loop.

    Only effects that are switched on appear, plus the sample-time check whenever Ts > dt or it
    fails. ``s_tol`` is the reaching metric's tolerance on |s|.
    """
    lp, nc, out = sc.loop, sc.channels, []
    # The actuator's two limits: (name, limits, time cut per joint, the bound, what it did, what Theorem 2 assumes).
    for name, limits, meta, bound, did, assumes in (
        ("saturation", lp.u_max, "t_saturated", "|u| <= {}", "saturated", "any u is delivered"),
        ("rate limit", lp.rate_max, "t_rate_limited", "|du/dt| <= {} /s", "rate-limited", "u changes at once"),
    ):
        if limits is None:
            continue
        t_cut = tuple(tr.meta.get(meta, (0.0,) * nc))
        bound = bound.format("/".join(f"{x:g}" for x in limits))
        if max(t_cut) > 0:
            out.append(Assumption(name, False, f"u {did} for {_joints(t_cut, ' s', nc)} ({bound}): "
                                  f"Theorem 2 assumes {assumes}"))
        else:
            out.append(Assumption(name, True, f"{bound} never reached"))
    if lp.tau_a > 0:
        out.append(Assumption("actuator lag", False,
                              f"actuator lag tau_a = {_ms(lp.tau_a)}: Theorem 2 assumes u acts at once"))
    if lp.delay > 0:
        out.append(Assumption("input delay", False, f"input delay of {lp.delay} sample(s) = {_ms(lp.delay * sc.ts)}: "
                              "Theorem 2 assumes none"))
    if lp.actuator and lp.observer_input == "commanded" and tr.observer:
        out.append(Assumption("observer input", False, "the observer is fed the commanded u, not the applied one: "
                              "D_hat absorbs the actuator's shortfall (windup)"))
    sensed = []
    if sc.options.noise_std > 0 or lp.pos_noise_std > 0:
        sensed.append("noisy")
    if lp.quantum > 0:
        sensed.append(f"quantized to {lp.quantum:.3g}")
    if lp.vel_from_diff:
        sensed.append("velocities from finite differences")
    if sensed:
        out.append(Assumption("exact state", False, "measurements " + ", ".join(sensed) +
                              ": Theorem 2 assumes the exact state"))
    out += _premises(sc, tr)
    if tr.controller in CONTROLLER_IDS:
        out += _sampled_parts(sc, tr, s_tol)
        band = max(reaching_band(sc, tr.controller, c) for c in range(nc))
        s0 = float(np.max(np.abs(tr["s"][0]))) if tr.t.size else 0.0
        over = min(overshoot_limit(sc, tr.controller, c) for c in range(nc))
        ts = _ms(sc.ts)
        late = _discrete_reaching(sc, tr, s_tol)
        if s0 > over:
            out.append(Assumption("sample time", False, f"Ts = {ts}: the held reaching law overshoots for |s| > "
                                  f"{over:.3g}, and |s(0)| = {s0:.3g}"))
        elif band > s_tol:
            out.append(Assumption("sample time", False, f"Ts = {ts}: the held reaching law cannot keep |s| below "
                                  f"~{band:.2g} > {s_tol:g} (the proof is continuous-time)"))
        elif late:
            out.append(Assumption("sample time", False, f"Ts = {ts}: {late}"))
        elif sc.ts > sc.dt:
            out.append(Assumption("sample time", True, f"Ts = {ts}: the held reaching law's band ~{band:.2g} "
                                  f"< {s_tol:g}, no overshoot at |s(0)| = {s0:.3g}; the proof itself is continuous-time "
                                  "(ftsmc dt-study measures the rest)"))
    return out


#: Samples per T_r above which the reaching transient counts as resolved (Euler's relative error
#: in the reaching time is of order Ts / T_r there) and :func:`_discrete_reaching` does not iterate.
MAX_ITERATIONS = 2_000
#: Largest relative difference between the sampled and the continuous reaching law's time to s_tol.
REACH_REL_TOL = 0.05


def _continuous_reaching(r, s0: float, s_tol: float) -> float:
    """Time for s' = -r(s) to go from |s0| to s_tol: the integral of ds / r(s), on a log grid."""
    if s0 <= s_tol:
        return 0.0
    x = np.linspace(math.log(s_tol), math.log(s0), 2001)
    s = np.exp(x)
    f = s / np.array([r(v) for v in s])
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))


def _discrete_reaching(sc: Scenario, tr: Trace, s_tol: float) -> str:
    """Why the held reaching law, iterated at Ts from the run's s(0), is not the continuous one
    ("" when it is, or when Ts resolves T_r with more than MAX_ITERATIONS samples).

    With u held over Ts the surface moves by about one explicit Euler step of s' = -r(s) (39)
    per sample; iterating that map from |s(0)| gives the sampled reaching time to |s| <= s_tol,
    the integral of ds / r(s) the continuous one. When the first exceeds T_r, or the two differ by
    more than REACH_REL_TOL, the bound (for the continuous law) is no verdict on this loop: at
    dt = 0.01 s vdp-test1's NFNTSMC law iterates to 0.57 s against the continuous 0.68 s.
    """
    from .bounds import scenario_bounds  # noqa: PLC0415 - only this check needs the bounds

    ts, (G, K) = sc.ts, pack_gains(sc)
    printed = sc.options.reaching_as_printed
    for c, b in enumerate(scenario_bounds(sc, tr.controller)):
        n = int(b.reaching / ts) + 1 if math.isfinite(b.reaching) else 0
        if not tr.t.size or n == 0 or n > MAX_ITERATIONS:
            continue
        ev, s0 = Evaluator(law(tr.controller), G, K, c), abs(float(tr["s"][0, c]))
        r = lambda v, ev=ev: ev.reaching(v, printed, 0.0)  # noqa: E731
        s, k = s0, 0
        while s > s_tol and k < n:
            s = abs(s - ts * r(s))
            k += 1
        joint = f" (joint {c + 1})" if sc.channels > 1 else ""
        if s > s_tol:
            return (f"the held reaching law iterated at Ts from |s(0)| = {s0:.3g}{joint} is still above "
                    f"|s| = {s_tol:g} at T_r = {b.reaching:.4g} s: the bound is for the continuous law")
        t_cont = _continuous_reaching(r, s0, s_tol)
        if t_cont > 0 and abs(k * ts - t_cont) > REACH_REL_TOL * t_cont:
            return (f"Ts is not small against the reaching phase: from |s(0)| = {s0:.3g}{joint} the held reaching "
                    f"law reaches |s| <= {s_tol:g} at {k * ts:.3g} s, the continuous law at {t_cont:.3g} s "
                    f"({abs(k * ts - t_cont) / t_cont:.1%} apart; the bound is for the continuous law)")
    return ""


def _around_jump(tr: Trace, t_jump: float, s_tol: float = S_TOL) -> str:
    """What the trace shows of |s| before and after a jump at ``t_jump`` (its samples; "" if unknown)."""
    if not tr.ok or not tr.t.size or tr.t[-1] <= t_jump or tr.t[0] >= t_jump:
        return ""
    inside = np.abs(tr["s"]) <= s_tol
    before, after = tr.t < t_jump, tr.t >= t_jump
    t_before = entered_and_kept(tr.t[before], inside[before])
    t_after = entered_and_kept(tr.t[after], inside[after])
    if np.all(np.isfinite(t_after)) and np.all(t_after <= tr.t[after][0]):
        after_text = f"|s| stays <= {s_tol:g} through the jump"
    elif np.all(np.isfinite(t_after)):
        after_text = f"|s| is back within {s_tol:g} from {float(np.max(t_after)):.4g} s"
    else:
        after_text = f"|s| is not back within {s_tol:g} by the end"
    before_text = (f"|s| <= {s_tol:g} from {float(np.max(t_before)):.4g} s until the jump"
                   if np.all(np.isfinite(t_before)) else f"|s| not within {s_tol:g} before the jump")
    return f" (measured: {before_text}; {after_text})"


def _premises(sc: Scenario, tr: Trace) -> list[Assumption]:
    """Assumption 1 against jumps of the plant, and (38)'s cancellation of D, for a law with bounds."""
    out = []
    load = sc.plant.load_change
    if load is not None and load.t < sc.t_final and load.m2 != getattr(sc.plant.params, "m2", load.m2):
        # A step in a plant parameter makes the lumped disturbance D jump: D' is impulsive at that
        # instant, which Assumption 1 (|D'| < D1) excludes; Theorems 1 and 2 then cover only the
        # interval before it, and the state at the jump starts a new transient.
        m2 = sc.plant.params.m2  # type: ignore[union-attr]
        out.append(Assumption("Assumption 1", False, f"the load m2 jumps from {m2:g} kg to {load.m2:g} kg at "
                              f"t = {load.t:g} s, so D jumps and D' is unbounded there (Assumption 1: |D'| < D1): "
                              f"the bounds cover the run before t = {load.t:g} s; from the jump on a new fixed-time "
                              "transient starts from the state at the jump, if the gains' conditions hold for the "
                              f"new plant{_around_jump(tr, load.t)}"))
    if not tr.observer and tr.controller in CONTROLLER_IDS and tr.t.size and "D" in tr.signals:
        d = np.abs(tr["D"])
        d = d[np.isfinite(d)]  # a diverged run's last samples may be NaN; its verdict is "diverged" anyway
        d_max = float(d.max()) if d.size else 0.0
        if d_max > 1e-9:
            out.append(Assumption("D cancelled", False, f"no observer, and the lumped disturbance reaches |D| = "
                                  f"{d_max:.3g}: Theorem 2 is proved for (38), whose observer cancels D "
                                  "(without it s' = -r(s) + D)"))
    return out


def _inverse_reaching(sc: Scenario, controller: str, c: int, y: float) -> float:
    """The |s| at which the reaching law's magnitude r(s) equals y (r increases with |s|)."""
    G, K = pack_gains(sc)
    ev, printed = Evaluator(law(controller), G, K, c), sc.options.reaching_as_printed
    lo, hi = -300.0, 12.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if ev.reaching(10.0**mid, printed, 0.0) < y:
            lo = mid
        else:
            hi = mid
    return 10.0**hi


def _sampled_parts(sc: Scenario, tr: Trace, s_tol: float) -> list[Assumption]:
    """The observer's and the adaptive law's Euler steps over Ts (the reaching law is checked apart).

    * Observer (18): the term v sign(Lambda) moves D_hat by Ts v per sample, so the estimate
      chatters about D by about Ts v, and the reaching law holds |s| only where r(s) exceeds it:
      |s| ~ r^-1(Ts v_max) (vdp-test2: 1.2e-6 at Ts = 0.1 ms, 5.9e-5 at 1 ms; measured 2.2e-6 and
      0.9-1.2e-4 before the run degrades).
    * Adaptive law (22): one sample moves v by Ts (v0 + v1); if that exceeds the dead zone
      2 eps0, |eps| <= eps0 cannot be held, v1 integrates vd |eps| at every sample and grows
      without bound. v1 never decreases, so its largest value is its last.
    """
    if not tr.observer or not tr.t.size or "v" not in tr.signals:
        return []
    rows = np.all(np.isfinite(tr["v"]), axis=1) & np.all(np.isfinite(tr["v1"]), axis=1)
    if not rows.any():
        return []  # diverged at once: nothing to judge the sampled parts by
    out, ts, nc = [], sc.ts, sc.channels
    v_max = np.max(np.abs(tr["v"][rows]), axis=0)  # up to a divergence: the samples before it
    v1_max = np.max(tr["v1"][rows], axis=0)
    band = max(_inverse_reaching(sc, tr.controller, c, ts * float(v_max[c])) for c in range(nc))
    step_v = [ts * (sc.gain("v0", c) + float(v1_max[c])) for c in range(nc)]
    zone = [2.0 * sc.gain("eps0", c) for c in range(nc)]
    t_s = _ms(ts)
    if band > s_tol:
        out.append(Assumption("sample time (observer)", False, f"Ts = {t_s}: the observer's v sign(Lambda) moves "
                              f"D_hat by Ts v = {_joints([ts * float(x) for x in v_max], '', nc)} per sample, which "
                              f"the reaching law holds |s| only to ~{band:.2g} > {s_tol:g}"))
    elif sc.ts > sc.dt:
        out.append(Assumption("sample time (observer)", True, f"Ts = {t_s}: the observer's estimate chatters by "
                              f"Ts v = {_joints([ts * float(x) for x in v_max], '', nc)} per sample, holding |s| to "
                              f"~{band:.2g} < {s_tol:g}"))
    over = [c for c in range(nc) if step_v[c] > zone[c]]
    if over:
        out.append(Assumption("sample time (adaptive law)", False, f"Ts = {t_s}: one sample moves v by Ts (v0 + v1) = "
                              f"{_joints(step_v, '', nc)}, more than the dead zone 2 eps0 = "
                              f"{_joints(zone, '', nc)} of (22): |eps| <= eps0 cannot be held and v1 grows"))
    elif sc.ts > sc.dt:
        out.append(Assumption("sample time (adaptive law)", True, f"Ts = {t_s}: one sample moves v by Ts (v0 + v1) = "
                              f"{_joints(step_v, '', nc)} < the dead zone 2 eps0 = {_joints(zone, '', nc)} of (22)"))
    return out


def broken(checks: list[Assumption]) -> list[Assumption]:
    """The checks that did not hold."""
    return [a for a in checks if not a.held]
