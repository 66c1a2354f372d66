"""The Learn tab and the captions under the plots: short explanations with the current numbers.

Every text here is a function of the current scenario (and, where it quotes a measurement, of
the metrics), so what a student reads matches what the plots show. Equation and figure
numbers are the paper's.
"""

from __future__ import annotations

import math

from ftsmc.core.functions import omega0_coeffs, omega_coeffs
from ftsmc.core.scenario import Scenario

from ftsmc.app.dashboard.model.ranges import EFFECTS, GAIN_GROUPS, SPECS
from ftsmc.app.dashboard.views.bounds import channel_bounds
from ftsmc.app.dashboard.views.mathml import NOTATION, tex

#: Where each of the paper's figures lives in the dashboard.
FIGURE_PLACES: dict[int, str] = {
    1: "Phase plane tab, bottom chart (ω0 against ω1)",
    2: "Phase plane tab, top chart (the three-region surface)",
    3: "Time series: x1, x2 and s of the three controllers",
    4: "Time series: D against D̂",
    5: "Time series: v against |Ḋ|",
    6: "Time series: x1, x2 and s with and without the observer",
    7: "Time series: x1, x2 and s from three initial states; Metrics: times against the bounds",
    8: "Time series: q against q_d; 3D: the arm against its ghost",
    9: "Time series: ξ1",
    10: "Time series: s",
    11: "Time series: D against D̂",
    12: "Time series: v against |Ḋ|",
    13: "Time series: ξ1 with and without the observer",
    14: "Time series: s with and without the observer",
    15: "Time series: ξ1 around the load change",
    16: "Time series: s around the load change",
    17: "Time series: q from three initial states; 3D: three arms",
    18: "Time series: ξ1 from three initial states",
    19: "Time series: s from three initial states; Metrics: times against the bounds",
}


def _f(x: float, d: int = 3) -> str:
    return "∞" if not math.isfinite(x) else f"{x:.{d}g}"


def figure_section(sc: Scenario) -> str:
    text = f"#### What this scenario shows\n**{sc.title or sc.name}**\n\n{sc.description}"
    if sc.figures:
        places = "\n".join(f"- **Fig. {n}**: {FIGURE_PLACES.get(n, 'see the plots')}" for n in sc.figures)
        text += "\n\nPaper figures reproduced here:\n" + places
    return text


def real_loop_section(sc: Scenario) -> str:
    """What the scenario's real loop (actuator, sample time, sensors) does to Theorem 2; empty for the paper's loop."""
    lp = sc.loop
    parts = []
    if lp.u_max is not None:
        parts.append(f"- **saturation** |u| ≤ {' / '.join(f'{x:g}' for x in lp.u_max)}: while u is clipped, s does not "
                     "follow the reaching law (37), so Lemma 3's bound T_r (42) does not apply to that stretch.")
    if lp.rate_max is not None:
        parts.append(f"- **rate limit** |du/dt| ≤ {' / '.join(f'{x:g}' for x in lp.rate_max)} per s: the "
                     "discontinuous-looking parts of (38) cannot be followed.")
    if lp.tau_a > 0:
        parts.append(f"- **actuator lag** τa = {lp.tau_a:g} s: u arrives filtered, the proof assumes it at once.")
    if lp.delay > 0:
        parts.append(f"- **input delay** of {lp.delay} sample(s): the loop acts on old information.")
    if sc.ts > sc.dt:
        parts.append(f"- **digital controller**, Ts = {sc.ts:g} s (the plant is integrated at h = {sc.dt:g} s): "
                     "control, observer and adaptive law are held between samples; the proof is continuous-time.")
    if lp.sensor:
        parts.append("- **sensors**: " + ", ".join(
            x for x in ((f"position noise σ = {lp.pos_noise_std:g}" if lp.pos_noise_std else ""),
                        (f"quantization step {lp.quantum:g}" if lp.quantum else ""),
                        ("velocities from finite differences" if lp.vel_from_diff else "")) if x)
                     + ": the law sees a measurement, not the state.")
    if not parts:
        return ""
    note = sc.notes.get("real_loop", "")
    return ("#### The real loop: what hardware does to the guarantee\n" + "\n".join(parts)
            + ("\n\n" + note if note else "")
            + "\n\nThe Metrics tab says which of Theorem 2's assumptions did not hold instead of a pass/fail "
              "against the bound; `ftsmc dt-study` measures the effect of Ts.")


def surface_section(sc: Scenario, channel: int = 0) -> str:
    g = {k: sc.gain(k, channel) for k in ("alpha1", "beta1", "psi1", "phi1", "delta", "theta")}
    varpi, sigma = omega_coeffs(g["phi1"], g["delta"], g["theta"])
    varpi0, sigma0 = omega0_coeffs(g["phi1"], g["delta"])
    r = g["alpha1"] * g["delta"] + g["beta1"] * g["delta"] ** g["phi1"]
    far = 1 / ((g["alpha1"] + g["beta1"]) * (g["psi1"] - 1))
    # LaTeX in an f-string: the formula's braces are doubled; tex() in learn_markdown makes MathML.
    return f"""#### The sliding surface (15)-(17): three regions
The controller first drives the state onto **$s = 0$** and then keeps it there; on the surface the
error obeys a first-order law $x_2 = \\dot{{x}}_1 = -(\\alpha_1 \\operatorname{{sig}}(x_1)^{{\\kappa_1}} + \\beta_1 \\omega(x_1))$.
Each region has its own law:

- **$|x_1| > 1$**: $\\dot{{x}}_1 = -(\\alpha_1 + \\beta_1) \\operatorname{{sig}}(x_1)^{{\\psi_1}}$ with $\\psi_1$ = {_f(g['psi1'])} > 1. The pull
  grows faster than linearly with distance, so getting back to $|x_1| = 1$ takes at most
  $1/((\\alpha_1+\\beta_1)(\\psi_1-1))$ = {_f(far)} s *from any distance*: this is what makes the time fixed.
- **$\\delta < |x_1| \\le 1$**: $\\dot{{x}}_1 = -\\alpha_1 x_1 - \\beta_1 \\operatorname{{sig}}(x_1)^{{\\varphi_1}}$ with $\\varphi_1$ = {_f(g['phi1'])} < 1. Near 0
  the fractional power is much stronger than a linear term, so $x_1$ would reach 0 in finite time (a
  *terminal* sliding mode).
- **$|x_1| \\le \\delta$** = {_f(g['delta'])}: the control (38) needs $d\\omega/dx_1$ (36), and the slope of
  $\\operatorname{{sig}}(x_1)^{{\\varphi_1}}$ is $\\varphi_1 |x_1|^{{\\varphi_1 - 1}}$, infinite at 0: with $x_1 \\to 0$ while $x_2 \\ne 0$, $u$ would
  blow up (the **singularity** of (12)). Inside δ the paper swaps in the patch
  $\\omega = \\varpi \\sin x_1 + \\sigma \\operatorname{{sig}}(x_1)^{{\\theta}}$, with ϖ = {_f(varpi, 4)}, σ = {_f(sigma, 4)}, chosen so that
  value and slope match at $|x_1| = \\delta$ and the slope at 0 is finite.

The price of the patch: inside δ the law is almost linear, so $x_1$ decays exponentially, not in finite
time; and its steep slope ϖ enters $u$, raising the gain from $x_2$ to $u$ and the sensitivity to noise.
Theorem 2 therefore promises the region **R**: $|x_1| \\le \\delta$, $|x_2| \\le \\alpha_1\\delta + \\beta_1\\delta^{{\\varphi_1}}$ = {_f(r)} in
fixed time, not the origin; inside R the error keeps decaying exponentially to 0 (Remark 4's
"steady-state error" does not exist: see the notes). A small δ makes R small, but the patch steeper.
Fig. 1 compares the paper's patch $\\omega_1$ (14) with the older $\\omega_0$ (13) of [37] (ϖ0 = {_f(varpi0, 4)},
σ0 = {_f(sigma0, 4)}): $\\omega_1$ is larger on $(0, \\delta)$, so $x_1$ slides to 0 faster.
"""


def bound_section(sc: Scenario, channel: int = 0) -> str:
    b = channel_bounds(sc, channel, "nfntsmc")
    g = {k: sc.gain(k, channel) for k in ("alpha1", "beta1", "alpha2", "beta2")}
    equal = math.isclose(g["alpha1"], g["beta1"]) and math.isclose(g["alpha2"], g["beta2"])
    printed = sc.options.bounds_as_printed
    which = "the printed form" if printed else "the derived form (the default)"
    log_note = (
        "Here α = β, so the printed and derived log terms agree."
        if equal else
        f"Here α ≠ β, so the two differ; the numbers use {which} (switch in Scenario → As printed)."
    )
    joint = f" for joint {channel + 1}" if sc.channels > 1 else ""
    example = "5, 0.5; 10, 0" if sc.plant.kind == "arm" else "5, -2; 8, -1"
    return f"""#### Fixed time and what the bound says
*Finite time* means the state reaches its target in a time that depends on where it starts, and that
time can grow without limit. *Fixed time* (Definition 1) means there is one bound **T_max** for every
initial state. Lemma 3 gives it for ẏ = −α sig(y)^κ − β sig(y)^γ: at most 1/((α+β)(ψ−1)) to fall from
any |y| to 1, plus the time of ẏ = −αy − β sig(y)^φ from 1 to 0.

That second term is ln(1+α/β)/(α(1−φ)) when the integral in (10) is carried out; the paper prints
β(1−φ) in the denominator. {log_note}

With the current gains{joint}, NFNTSMC gives:
- **T_r (42)** = {_f(b.reaching)} s to reach s = 0 (Lemma 3 on s with α2, β2, ψ2, φ2),
- **T_s (45)** = {_f(b.sliding)} s on the surface until |x1| ≤ δ (Lemma 3 with α1, β1, ψ1, φ1),
- **T (47)** = T_r + T_s = {_f(b.total)} s in all.

The time-series charts mark T_r and T as dashed vertical lines and the Metrics tab checks every run
against them. Try far initial states (Scenario → more initial states, e.g. `{example}`): the
measured times barely move, which is the fixed-time property. The bound is a guarantee, not a
prediction: real runs usually finish well before it. Its proof assumes the observer error is already
zero (e_D = 0 in (41)): T_r counts from the observer's convergence, which has no bound of its own.
"""


def observer_section(sc: Scenario) -> str:
    lam = "the exact ė (Λ form: ideal)" if sc.options.lambda_form == "ideal" else \
        "a backward difference of the measured e (Λ form: difference), which amplifies measurement noise"
    return f"""#### The adaptive disturbance observer (18)-(25)
**What it estimates:** the lumped disturbance D of (1): the external d(t) plus everything the model
gets wrong (for the arm, e.g. the load change that the nominal model M0, C0, G0 does not know).

**How:** φ̇ copies the model with D̂ in place of D, so e = φ − x2 is driven by D̂ − D. By (19),
Λ = ė + α3 sig(e)^ψ3 + β3 sig(e)^φ3 equals D̂ − D exactly; the law for D̂ is a sliding mode on Λ that
pushes D̂ until Λ = 0, i.e. D̂ = D, in finite time (Theorem 1). This dashboard computes Λ from
{lam}.

**What it needs:** the nominal model F, B; the measured velocity x2; a continuous D with bounded Ḋ and
D̈ (Assumption 1, the bounds need not be known); and a switching gain **v(t) > |Ḋ|**. Because |Ḋ| is
unknown, v adapts (22)-(23): χ is a fal-filtered copy of −v sign(Λ) (24)-(25) (Remark 2), whose mean
on the sliding mode Λ = 0 is Ḋ by (20); v is driven towards |χ|/η0 + η1, i.e. just above |Ḋ|. The chart "v against |Ḋ|" shows the condition
being met (Figs. 5, 12).

**Why it helps:** u (38) subtracts D̂, so the reaching law only has to fight the estimation error, not
D itself: compare NFNTSMC-ADO with NFNTSMC on s and u (Figs. 6, 13, 14). Without the observer s does
not converge under d; neither u chatters here (the Metrics tab's chattering column, the RMS of u above 20 Hz,
is near 0 for both; the tour's chattering step measures it).
"""


def printed_section() -> str:
    return """#### The "as printed" switches
The defaults follow the theory; each switch restores a formula as the paper prints it:
- **reaching as printed**: (53)/(55) use β2 sig(s)^φ2 instead of sig(s)^γ2 of (37); T_r then follows Lemma 2.
- **omega dot as printed**: (36) already contains x2 and (35) multiplies by x2 again.
- **feedforward as printed**: (63) prints F = f − q̇d; the derivative of ξ2 needs f − q̈d.
- **coriolis / gravity as printed**: the printed C and G of (60) do not conserve energy with the printed M.
- **bounds as printed**: the log term of (6), (8), (42), (45), (47) with β in the denominator.
"""


def phases_section() -> str:
    return r"""#### Reaching, then sliding
A sliding-mode controller works in two phases. In the **reaching phase** $u$ drives $s$ to 0 (bounded
by $T_r$ (42)); in the **sliding phase** it keeps $s = 0$. On the surface,
$\dot{x}_1 = -\left(\alpha_1 \operatorname{sig}(x_1)^{\kappa_1} + \beta_1 \omega(x_1)\right)$ is a first-order equation in
$x_1$ alone: the motion is of **reduced order** and independent of the plant's $F$ and of a matched
disturbance. The $u$ that holds $\dot{s} = 0$ is the **equivalent control** $u_{eq}$; (38) is $u_{eq}$ (with
$\hat{D}$ for the unknown $D$) plus the reaching law (37).
"""


def gains_section() -> str:
    rows = ["| gain | eq. | raising it: effect and cost |", "| --- | --- | --- |"]
    for _, _, names in GAIN_GROUPS:
        for n in names:
            effect = EFFECTS.get(n, SPECS[n].meaning).replace("|", "\\|")  # a bare | would split the cell
            rows.append(f"| {SPECS[n].symbol} | {SPECS[n].equation} | {effect} |")
    return "#### What each gain does\n" + "\n".join(rows)


def learn_markdown(sc: Scenario, channel: int = 0) -> str:
    return tex("\n\n".join([NOTATION, figure_section(sc), *filter(None, [real_loop_section(sc)]), phases_section(),
                              surface_section(sc, channel),
                             bound_section(sc, channel), observer_section(sc), printed_section(), gains_section()]))


def phase_caption(sc: Scenario, channel: int = 0) -> str:
    d = sc.gain("delta", channel)
    return (
        "Each run first travels to the surface s = 0 (the reaching phase, bounded by T_r), then slides "
        "along it to the origin. Shading and the thick surface line mark the three regions of (17): far "
        f"(|x1| > 1, purple), middle (gold) and the patched |x1| ≤ δ = {d:g} (grey, see the zoom). Dashed "
        "grey curves are the FNTSMC and NTSMC surfaces, the dash-dot line the classical SMC's linear "
        "s = x2 + c x1, when those controllers run; a cross marks where each run arrives on s = 0."
    )


def timeseries_caption(sc: Scenario) -> str:
    return (
        "Compared runs are overlaid in their colours. A dotted line in a run's colour marks where it arrives "
        "on s = 0 (the end of its reaching phase; sliding follows); dashed lines mark Theorem 2's bounds: each "
        "controller's T_r (42) on s and V, T (47) on the errors. The V chart is the Lyapunov view of the proof. "
        "Drag horizontally to zoom, double-click to reset. "
        "A fast-switching signal (chattering) shows as a band: each point pair is the min and max of "
        "the samples it covers."
    )
