"""The Learn tab and the captions under the plots: short explanations with the current numbers.

Every text here is a function of the current scenario (and, where it quotes a measurement, of
the metrics), so what a student reads matches what the plots show. Equation and figure
numbers are the paper's.
"""

from __future__ import annotations

import math
import re

from ftsmc.app.dashboard.model.ranges import EFFECTS, GAIN_GROUPS, SPECS
from ftsmc.app.text import escape_text
from ftsmc.app.views.bounds import channel_bounds
from ftsmc.app.views.mathml import NOTATION, tex
from ftsmc.core.functions import omega0_coeffs, omega_coeffs
from ftsmc.core.model import Scenario

#: Where each of the paper's figures lives in the dashboard.
FIGURE_PLACES: dict[int, str] = {
    1: r"Phase plane tab, bottom chart ($\omega_0$ against $\omega_1$)",
    2: "Phase plane tab, top chart (the three-region surface)",
    3: "Time series: $x_1$, $x_2$ and $s$ of the three controllers",
    4: r"Time series: $D$ against $\hat{D}$",
    5: r"Time series: $v$ against $|\dot{D}|$",
    6: "Time series: $x_1$, $x_2$ and $s$ with and without the observer",
    7: "Time series: $x_1$, $x_2$ and $s$ from three initial states; Metrics: times against the bounds",
    8: "Time series: $q$ against $q_d$; 3D: the arm against its ghost",
    9: r"Time series: $\xi_1$",
    10: "Time series: $s$",
    11: r"Time series: $D$ against $\hat{D}$",
    12: r"Time series: $v$ against $|\dot{D}|$",
    13: r"Time series: $\xi_1$ with and without the observer",
    14: "Time series: $s$ with and without the observer",
    15: r"Time series: $\xi_1$ around the load change",
    16: "Time series: $s$ around the load change",
    17: "Time series: $q$ from three initial states; 3D: three arms",
    18: r"Time series: $\xi_1$ from three initial states",
    19: "Time series: $s$ from three initial states; Metrics: times against the bounds",
}


def _user(text: object, *, newlines: bool = False) -> str:
    """Scenario text, escaped, with ``$`` hidden from :func:`tex` so no formula is built from it."""
    return escape_text(text, newlines=newlines).replace("$", "&#36;")


def _f(x: float, d: int = 3) -> str:
    return "∞" if not math.isfinite(x) else f"{x:.{d}g}"


def figure_section(sc: Scenario) -> str:
    text = (f"#### What this scenario shows\n**{_user(sc.title or sc.name)}**\n\n"
            f"{_user(sc.description, newlines=True)}")
    if sc.figures:
        places = "\n".join(f"- **Fig. {n}**: {FIGURE_PLACES.get(n, 'see the plots')}" for n in sc.figures)
        text += "\n\nPaper figures reproduced here:\n" + places
    return text


def real_loop_section(sc: Scenario) -> str:
    """What the scenario's real loop (actuator, sample time, sensors) does to Theorem 2; empty for the paper's loop."""
    lp = sc.loop
    parts = []
    if lp.u_max is not None:
        parts.append(f"- **saturation** $|u| \\le$ {' / '.join(f'{x:g}' for x in lp.u_max)}: while u is clipped, s does not "
                     "follow the reaching law (37), so Lemma 3's bound $T_r$ (42) does not apply to that stretch.")
    if lp.rate_max is not None:
        parts.append(f"- **rate limit** $|du/dt| \\le$ {' / '.join(f'{x:g}' for x in lp.rate_max)} per s: the "
                     "discontinuous-looking parts of (38) cannot be followed.")
    if lp.tau_a > 0:
        parts.append(f"- **actuator lag** $\\tau_a$ = {lp.tau_a:g} s: $u$ arrives filtered, the proof assumes it at once.")
    if lp.delay > 0:
        parts.append(f"- **input delay** of {lp.delay} sample(s): the loop acts on old information.")
    if sc.ts > sc.dt:
        parts.append(f"- **digital controller**, $T_s$ = {sc.ts:g} s (the plant is integrated at $h$ = {sc.dt:g} s): "
                     "control, observer and adaptive law are held between samples; the proof is continuous-time.")
    if lp.sensor:
        parts.append("- **sensors**: " + ", ".join(
            x for x in ((f"position noise $\\sigma$ = {lp.pos_noise_std:g}" if lp.pos_noise_std else ""),
                        (f"quantization step {lp.quantum:g}" if lp.quantum else ""),
                        ("velocities from finite differences" if lp.vel_from_diff else "")) if x)
                     + ": the law sees a measurement, not the state.")
    if not parts:
        return ""
    note = _user(sc.notes.get("real_loop", ""), newlines=True)  # scenario text: never markup, never math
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
- **$|x_1| \\le \\delta$**, $\\delta$ = {_f(g['delta'])}: the control (38) needs $d\\omega/dx_1$ (36), and the slope of
  $\\operatorname{{sig}}(x_1)^{{\\varphi_1}}$ is $\\varphi_1 |x_1|^{{\\varphi_1 - 1}}$, infinite at 0: with $x_1 \\to 0$ while $x_2 \\ne 0$, $u$ would
  blow up (the **singularity** of (12)). Inside $\\delta$ the paper swaps in the patch
  $\\omega = \\varpi \\sin x_1 + \\sigma \\operatorname{{sig}}(x_1)^{{\\theta}}$, with $\\varpi$ = {_f(varpi, 4)}, $\\sigma$ = {_f(sigma, 4)}, chosen so that
  value and slope match at $|x_1| = \\delta$ and the slope at 0 is finite.

The price of the patch: inside $\\delta$ the law is almost linear, so $x_1$ decays exponentially, not in finite
time; and its steep slope $\\varpi$ enters $u$, raising the gain from $x_2$ to $u$ and the sensitivity to noise.
Theorem 2 therefore promises the region **R**: $|x_1| \\le \\delta$, $|x_2| \\le \\alpha_1\\delta + \\beta_1\\delta^{{\\varphi_1}}$ = {_f(r)} in
fixed time, not the origin; inside R the error keeps decaying exponentially to 0 (Remark 4 is
badly worded: no finite time there, but no "steady-state error" either; see the notes). A small $\\delta$ makes R small, but the patch steeper.
Fig. 1 compares the paper's patch $\\omega_1$ (14) with the older $\\omega_0$ (13) of [37] ($\\varpi_0$ = {_f(varpi0, 4)},
$\\sigma_0$ = {_f(sigma0, 4)}): $\\omega_1$ is larger on $(0, \\delta)$, so $x_1$ slides to 0 faster.
"""


def bound_section(sc: Scenario, channel: int = 0) -> str:
    b = channel_bounds(sc, channel, "nfntsmc")
    g = {k: sc.gain(k, channel) for k in ("alpha1", "beta1", "alpha2", "beta2")}
    equal = math.isclose(g["alpha1"], g["beta1"]) and math.isclose(g["alpha2"], g["beta2"])
    printed = sc.options.bounds_as_printed
    which = "the printed form" if printed else "the derived form (the default)"
    log_note = (
        r"Here $\alpha = \beta$, so the printed and derived log terms agree."
        if equal else
        f"Here $\\alpha \\ne \\beta$, so the two differ; the numbers use {which} (switch in Scenario → As printed)."
    )
    joint = f" for joint {channel + 1}" if sc.channels > 1 else ""
    example = "5, 0.5; 10, 0" if sc.plant.kind == "arm" else "5, -2; 8, -1"
    return rf"""#### Fixed time and what the bound says
*Finite time* means the state reaches its target in a time that depends on where it starts, and that
time can grow without limit. *Fixed time* (Definition 1) means there is one bound **$T_{{\max}}$** for every
initial state. Lemma 3 (7)-(8) gives it for $\dot{{y}} = -\alpha \operatorname{{sig}}(y)^{{\kappa}} - \beta \operatorname{{sig}}(y)^{{\gamma}}$: at most
$\frac{{1}}{{(\alpha+\beta)(\psi-1)}}$ to fall from any $|y|$ to 1, plus the time of
$\dot{{y}} = -\alpha y - \beta \operatorname{{sig}}(y)^{{\varphi}}$ from 1 to 0.

That second term is $\frac{{\ln(1+\alpha/\beta)}}{{\alpha(1-\varphi)}}$ when the integral in (10) is carried out; the paper prints
$\beta(1-\varphi)$ in the denominator. {log_note}

With the current gains{joint}, NFNTSMC gives:
- **$T_r$ (42)** = {_f(b.reaching)} s to reach $s = 0$ (Lemma 3 on $s$ with $\alpha_2, \beta_2, \psi_2, \varphi_2$),
- **$T_s$ (45)** = {_f(b.sliding)} s on the surface until $|x_1| \le \delta$ (Lemma 3 with $\alpha_1, \beta_1, \psi_1, \varphi_1$),
- **$T$ (47)** = $T_r + T_s$ = {_f(b.total)} s in all.

The time-series charts mark $T_r$ and $T$ as dashed vertical lines and the Metrics tab checks every run
against them. Try far initial states (Scenario → more initial states, e.g. `{example}`): the
measured times barely move, which is the fixed-time property. The bound is a guarantee, not a
prediction, and how tight it is shows in measured/bound on the Metrics tab: $T_r$ is a supremum
over every initial state and from a far start it is nearly reached (the tour's first step measures
it), while $T$ adds two worst cases and is looser. Its proof assumes the observer error is already
zero ($e_D = 0$ in (41)): $T_r$ counts from the observer's convergence, which has no bound of its own.
"""


def observer_section(sc: Scenario) -> str:
    lam = r"the exact $\dot{e}$ ($\Lambda$ form: ideal)" if sc.options.lambda_form == "ideal" else \
        r"a backward difference of the measured $e$ ($\Lambda$ form: difference), which amplifies measurement noise"
    return f"""#### The adaptive disturbance observer (18)-(25)
**What it estimates:** the lumped disturbance $D$ of (1): the external $d(t)$ plus everything the model
gets wrong (for the arm, e.g. the load change that the nominal model $M_0, C_0, G_0$ does not know).

**How:** $\\dot{{\\phi}}$ copies the model (18) with $\\hat{{D}}$ in place of $D$, so $e = \\phi - x_2$ is driven by $\\hat{{D}} - D$. By (19),
$\\Lambda = \\dot{{e}} + \\alpha_3 \\operatorname{{sig}}(e)^{{\\psi_3}} + \\beta_3 \\operatorname{{sig}}(e)^{{\\varphi_3}}$ equals $\\hat{{D}} - D$ exactly; the law for $\\hat{{D}}$ is a sliding mode on $\\Lambda$ that
pushes $\\hat{{D}}$ until $\\Lambda = 0$, i.e. $\\hat{{D}} = D$, in finite time (Theorem 1). This dashboard computes $\\Lambda$ from
{lam}.

**What it needs:** the nominal model $F, B$; the measured velocity $x_2$; a continuous $D$ with bounded $\\dot{{D}}$ and
$\\ddot{{D}}$ (Assumption 1, the bounds need not be known); and a switching gain **$v(t) > |\\dot{{D}}|$**. Because $|\\dot{{D}}|$ is
unknown, $v$ adapts (22)-(23): $\\chi$ is a fal-filtered copy of $-v \\operatorname{{sign}}(\\Lambda)$ (24)-(25) (Remark 2), whose mean
on the sliding mode $\\Lambda = 0$ is $\\dot{{D}}$ by (20); $v$ is driven towards $|\\chi|/\\eta_0 + \\eta_1$, i.e. just above $|\\dot{{D}}|$. The chart of $v$ against $|\\dot{{D}}|$ shows the condition
being met (Figs. 5, 12).

**Why it helps:** $u$ (38) subtracts $\\hat{{D}}$, so the reaching law only has to fight the estimation error, not
$D$ itself: compare NFNTSMC-ADO with NFNTSMC on $s$ and $u$ (Figs. 6, 13, 14). Without the observer $s$ does
not converge under $d$; neither $u$ chatters here (the Metrics tab's chattering column, the RMS of $u$ above 20 Hz,
is near 0 for both; the tour's chattering step measures it).
"""


def printed_section() -> str:
    return r"""#### The "as printed" switches
The defaults follow the theory; each switch restores a formula as the paper prints it:
- **reaching as printed**: (53)/(55) use $\beta_2 \operatorname{sig}(s)^{\varphi_2}$ instead of $\beta_2 \operatorname{sig}(s)^{\gamma_2}$ of (37); $T_r$ then follows Lemma 2.
- **omega dot as printed**: (36) already contains $x_2$ and (35) multiplies by $x_2$ again.
- **feedforward as printed**: (63) prints $F = f - \dot{q}_d$; the derivative of $\xi_2$ needs $f - \ddot{q}_d$.
- **coriolis / gravity as printed**: the printed $C$ and $G$ of (60) do not conserve energy with the printed $M$.
- **bounds as printed**: the log term of (6), (8), (42), (45), (47) with $\beta$ in the denominator.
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


#: LaTeX of the Greek letters the gains' symbols use (the sliders show the Unicode symbol).
_GREEK_TEX = {"α": r"\alpha", "β": r"\beta", "ψ": r"\psi", "φ": r"\varphi", "θ": r"\theta", "δ": r"\delta",
              "ε": r"\varepsilon", "η": r"\eta", "λ": r"\lambda", "μ": r"\mu"}


def _symbol_tex(symbol: str) -> str:
    """A slider symbol (``α1``, ``v_d``, ``K``) as LaTeX (``\\alpha_{1}``, ``v_{d}``, ``K``)."""
    m = re.fullmatch(r"(.)_?(\w*)", symbol)
    base, sub = (m.group(1), m.group(2)) if m else (symbol, "")
    base = _GREEK_TEX.get(base, base)
    return f"{base}_{{{sub}}}" if sub else base


def gains_section() -> str:
    rows = ["| gain | eq. | raising it: effect and cost |", "| --- | --- | --- |"]
    for _, _, names in GAIN_GROUPS:
        for n in names:
            effect = EFFECTS.get(n, SPECS[n].meaning).replace("|", "\\|")  # a bare | would split the cell
            rows.append(f"| ${_symbol_tex(SPECS[n].symbol)}$ | {SPECS[n].equation} | {effect} |")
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
        f"(|x1| > 1, purple), middle (gold) and the patched |x1| ≤ δ = {d:g} (grey, see the zoom). Thin "
        "dashed curves with open markers (each its own colour, dash and marker, named in the legend) are the "
        "FNTSMC and NTSMC surfaces and the classical SMC's linear s = x2 + c x1, when those controllers "
        "run; a cross marks where each run arrives on s = 0."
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
