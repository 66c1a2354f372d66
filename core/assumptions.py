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

from .controllers import reaching
from .layout import CONTROLLER_IDS, gains_of
from .metrics import S_TOL
from .scenario import Scenario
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
    """s -> r(s) / s of the controller's reaching law on channel c."""
    G, _ = pack_gains(sc)
    ctrl, printed = CONTROLLER_IDS[controller], sc.options.reaching_as_printed
    g = gains_of(G, c)
    return lambda s: float(reaching(ctrl, s, g, printed)) / s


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
    if tr.controller in CONTROLLER_IDS:
        band = max(reaching_band(sc, tr.controller, c) for c in range(nc))
        s0 = float(np.max(np.abs(tr["s"][0]))) if tr.t.size else 0.0
        over = min(overshoot_limit(sc, tr.controller, c) for c in range(nc))
        ts = _ms(sc.ts)
        if s0 > over:
            out.append(Assumption("sample time", False, f"Ts = {ts}: the held reaching law overshoots for |s| > "
                                  f"{over:.3g}, and |s(0)| = {s0:.3g}"))
        elif band > s_tol:
            out.append(Assumption("sample time", False, f"Ts = {ts}: the held reaching law cannot keep |s| below "
                                  f"~{band:.2g} > {s_tol:g} (the proof is continuous-time)"))
        elif sc.ts > sc.dt:
            out.append(Assumption("sample time", True, f"Ts = {ts}: the held reaching law's band ~{band:.2g} "
                                  f"< {s_tol:g}, no overshoot at |s(0)| = {s0:.3g}; the proof itself is continuous-time "
                                  "(ftsmc dt-study measures the rest)"))
    return out


def broken(checks: list[Assumption]) -> list[Assumption]:
    """The checks that did not hold."""
    return [a for a in checks if not a.held]
