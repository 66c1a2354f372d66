"""The guided tour through the paper, as data: one :class:`~ftsmc.app.dashboard.tour.model.TourStep`
per screen, in order.

The texts are templates: every number they quote is a ``{placeholder}`` filled by the step's
``facts`` function (:mod:`ftsmc.app.dashboard.tour.facts`), and they hold no numbers of their own
beyond equation, figure and step numbers (checked in ``tests/dashboard/test_tour.py``). What a step is, and
how it is rendered, is :mod:`ftsmc.app.dashboard.tour.model`.
"""

from __future__ import annotations

from ftsmc.app.dashboard.tour.facts import (
    ACTUATOR_FREE,
    BL_OVERRIDES,
    BL_VERSIONS,
    CRITICAL_VERSIONS,
    EFFORT_OVERRIDES,
    EQ_RUNS,
    FAR_X0,
    FIXED_TIME_FINITE,
    FIXED_TIME_OVERRIDES,
    NOISE_OVERRIDES,
    NOISE_STD,
    OBS_INIT_OVERRIDES,
    REGIONS_OVERRIDES,
    REMEDY_PRESET,
    SAMPLING_DTS,
    SIGN_OVERRIDES,
    SING_OFF,
    SING_RUNS,
    STA_OVERRIDES,
    STA_VERSIONS,
    SWEEP_PRESET,
    facts_actuator,
    facts_boundary_layer,
    facts_chattering,
    facts_critical,
    facts_effort,
    facts_equivalent_control,
    facts_fixed_time,
    facts_live,
    facts_load,
    facts_matched,
    facts_noise,
    facts_observer_arm,
    facts_observer_init,
    facts_observer_vdp,
    facts_omega,
    facts_reaching_condition,
    facts_regions,
    facts_sampling,
    facts_sign_law,
    facts_singularity,
    facts_super_twisting,
    facts_test1,
    facts_welcome,
)
from ftsmc.app.dashboard.tour.model import Challenge, Criterion, TourStep, Version

# ---------------------------------------------------------------------------------------------
# The steps


#: The classical baseline's section of the paper notes, for the chattering steps.
_NOTES_SMC = ("## The classical SMC baseline",)

STEPS: tuple[TourStep, ...] = (
    TourStep(
        key="welcome",
        title="What the paper promises",
        preset="arm-test1",
        facts=facts_welcome,
        tabs=("Metrics",),
        predict="Theorem 2 gives a *bound* on the time to reach $s = 0$. Will the simulated arm take about "
                "that long, or much less?",
        answer="About that long. The joints come within $|s| \\le$ {s_tol} at {r1} s and {r2} s, {pr1} % and {pr2} % of "
               "T_r = {Tr} s, and are on $s = 0$ itself at {z1} s and {z2} s, {pz1} % and {pz2} % of it. Bound (42) is "
               "a supremum over every initial state, and for this start it is nearly tight. T (47) is looser: "
               "joint 1 enters R at {set1} s, {pset} % of T = {T} s.",
        text="""The paper controls **second-order systems** (1): $\\dot{{x}}_1 = x_2,\\ \\dot{{x}}_2 = F(x) + B(x)u + D$,
where $D$ lumps every disturbance and model error. Its controller, **NFNTSMC-ADO**, has three parts:

1. a **sliding surface** $s$ (15) with three regions: once $s = 0$, the error falls in *fixed time* to the
   band $|x_1| \\le \\delta$ (δ = {delta} here) and only *exponentially* inside it, not in finite time;
2. a **reaching law** (37)-(38) that brings $s$ to zero in fixed time;
3. an **adaptive disturbance observer** (18)-(25) whose estimate $\\hat{{D}}$ is subtracted in $u$.

*Fixed time* means one time bound for every initial state. For the two-link arm loaded now
(Section IV.B, test 1, {n_steps} steps of dt = {dt} s), Theorem 2 gives T_r = {Tr} s to reach $s = 0$
and T = {T} s to enter the region R around the origin. The simulated NFNTSMC comes within
$|s| \\le$ {s_tol} (the Metrics tab's reaching time) at {r1} s (joint 1) and {r2} s (joint 2), and is on
$s = 0$ itself (at the integrator's resolution: where the descent of $|s|$ stops) at {z1} s and {z2} s;
joint 1 enters R at {set1} s.

**How tight is a bound?** Divide the measured time by it: {pz1} % and {pz2} % for T_r (on $s = 0$;
{pr1} % and {pr2} % at the tolerance), {pset} % for T. (42) is a supremum over every initial state and
is nearly reached from this start; (47) adds the worst case of the surface phase (45) to it and is
looser.

Each step loads a scenario (your own edits are replaced), opens with a question to answer before
you look, says where to look and may set a challenge the app checks. **Worksheet** downloads the
step as a printable page.""",
        look="The **Metrics** tab (right): every run's reaching and settling times against the bounds; the "
             "3D view shows each arm following its ghost, the desired trajectory.",
    ),
    TourStep(
        key="regions",
        title="Reaching, then sliding: the three regions of the surface (Fig. 2)",
        preset="fig2-surface",
        overrides=REGIONS_OVERRIDES,
        versions=(Version("the preset's surface gains", (), "fig2-surface"),),
        facts=facts_regions,
        notes=("Modelling choices the paper leaves open",),
        tabs=("Phase plane",),
        colours=("purple", "gold", "grey"),
        predict="Once a trajectory is on $s = 0$, does its motion still depend on the plant's dynamics $F(x)$?",
        answer="No. On $s = 0$ the surface itself fixes $x_2$ as a function of $x_1$: a first-order equation in "
               "$x_1$ alone, with no $F$ and no matched disturbance in it. Only the reaching phase (here up to "
               "{reach_list} s) depends on the plant.",
        text="""Sliding-mode control works in two phases. In the **reaching phase** the control drives $s$ to 0;
in the **sliding phase** it keeps $s = 0$. On the surface (15),
$$x_2 = \\dot{{x}}_1 = -\\left(\\alpha_1 \\operatorname{{sig}}(x_1)^{{\\kappa_1}} + \\beta_1 \\omega(x_1)\\right)$$
is a *first-order* equation in $x_1$ alone: the motion is of **reduced order** and does not depend on $F$
or on a matched disturbance. The control that holds $\\dot{{s}} = 0$ is the **equivalent control**
$u_{{eq}}$; (38) is $u_{{eq}}$ plus the reaching terms. (17) splits the surface into three laws:

- **$|x_1| > 1$** (purple): $\\dot{{x}}_1 = -(\\alpha_1 + \\beta_1) \\operatorname{{sig}}(x_1)^{{\\psi_1}}$. A power above one pulls
  hard from far away: back to $|x_1| = 1$ within $1/((\\alpha_1+\\beta_1)(\\psi_1-1))$ = {far_time} s *from any distance*.
- **$\\delta < |x_1| \\le 1$** (gold): $\\dot{{x}}_1 = -\\alpha_1 x_1 - \\beta_1 \\operatorname{{sig}}(x_1)^{{\\varphi_1}}$. The fractional power
  $\\varphi_1 < 1$ is a *terminal* law: it would reach 0 in finite time.
- **$|x_1| \\le \\delta$** = {delta} (grey): $u$ (38) contains $\\beta_1 \\dot{{\\omega}}$, and the slope of $\\operatorname{{sig}}(x_1)^{{\\varphi_1}}$
  is $\\varphi_1 |x_1|^{{\\varphi_1 - 1}}$, infinite at 0: with $x_1 \\to 0$ while $x_2 \\ne 0$, $u$ would blow up (the
  **singularity**). The patch $\\omega = \\varpi \\sin x_1 + \\sigma \\operatorname{{sig}}(x_1)^{{\\theta}}$ of (16) has a finite slope.
  Its cost: inside δ the decay is exponential (rate {rate0} per s at 0), so finite time is lost there;
  and the patch's steep slope $\\varpi$ sits in $u$, raising the gain from $x_2$ to $u$ and with it
  the sensitivity to measurement noise (the noise step below).

This preset widens δ to {delta} so the inner region is visible. The state ends in Theorem 2's region R:
$|x_1| \\le \\delta$, $|x_2| \\le \\alpha_1\\delta + \\beta_1\\delta^{{\\varphi_1}}$ = {Rx2}. The surface is continuous at
$|x_1| = 1$, but its slope jumps from $\\alpha_1 + \\beta_1\\varphi_1$ = {slope_in} to $(\\alpha_1 + \\beta_1)\\psi_1$ = {slope_out},
so $u$ jumps (finitely) when $x_1$ crosses ±1.

**The two phases, one after the other.** The step lowers the surface gains to $\\alpha_1 = \\beta_1$ = {a1}, a slow
sliding law, so the phases are seen apart: the three runs ({labels}) come within $|s| \\le$ {s_tol} at
{reach_list} s (on $s = 0$ itself at {zero_list} s; bound T_r = {Tr} s), then slide along the surface line and
enter R only at {settle_list} s, at least {slide_min} s later. With the preset's $\\alpha_1 = \\beta_1$ = {a1_p}
(the menu's version) the sliding law is so fast that the runs enter R at {settle_p_list} s, *before* $|s|$ is
within the tolerance ({reach_p_list} s): the two phases overlap, and the screen does not show reaching, then
sliding.""",
        look="The **Phase plane** tab: the shaded regions (purple, gold, grey), the thick surface line in the "
             "same colours and the trajectories landing on it; the zoom below shows the grey patched region.",
    ),
    TourStep(
        key="omega",
        title="Why ω1 beats ω0 near zero (Fig. 1)",
        preset="fig1-omega",
        facts=facts_omega,
        tabs=("Phase plane", "Metrics"),
        notes=("### 7.",),
        predict="Inside $|x_1| \\le \\delta$, does the error reach exactly zero, stop at a small steady-state error, "
                "or decay without end?",
        answer="It decays exponentially without end, to no steady-state error: at t = {t_end} s NFNTSMC's "
               "$|x_1|$ is {x1_end}. Remark 4 of the paper is badly worded here: \"the system states can not strictly "
               "converge to zero\" is true of finite time (inside δ they never reach zero), but the \"small "
               "steady-state errors\" it infers do not exist.",
        text="""Inside $|x_1| \\le \\delta$ both patches are smooth at 0, so on $s = 0$ the error decays
*exponentially*, not in finite time, at the rate $\\alpha_1 + \\beta_1 \\omega'(0)$. (Remark 4 of the paper is badly
worded: the states do not converge to zero *in finite time*, but they leave no steady-state error, as the
equation on the surface and the simulation show.) What matters is how steep the patch is.

With the paper's Fig. 1 values (δ = {delta}, $\\varphi_1$ = {phi1}, θ = {theta}) the paper's sine patch $\\omega_1$ (14)
starts with slope $\\omega_1'(0)$ = {slope1}, the quadratic patch $\\omega_0$ (13) of [37] with $\\omega_0'(0)$ = {slope0}: {ratio}
times less. $\\omega_1$ lies above $\\omega_0$ on the whole of $(0, \\delta)$.

The two runs start at x(0) = {x0}, *off* the surface ($s(0)$ = {s0}), so they first reach it (within the
tolerance: NFNTSMC at {r1} s, FNTSMC at {r0} s on the **Metrics** tab; on $s = 0$ itself at {z1} s and {z0} s)
and then slide. NFNTSMC ($\\omega_1$) gets below {frac} δ = {target}
at {t1} s, FNTSMC ($\\omega_0$) at {t0} s: these times include the reaching phase.""",
        look="The **Phase plane** tab, bottom chart: $\\omega_0$ and $\\omega_1$ on [0, δ] (left) and $x_1(t)$ (right, log "
             "scale); the **Metrics** tab for the reaching times.",
    ),
    TourStep(
        key="test1",
        title="Three controllers compared (Fig. 3)",
        preset="vdp-test1",
        facts=facts_test1,
        tabs=("Time series", "Metrics"),
        charts=("s", "u"),
        predict="Three controllers with the same gains start from the same state. Rank them by the time they take "
                "to reach $s = 0$. Does the fastest pay for its speed, and in what?",
        answer="NFNTSMC reaches first ({r_nfntsmc} s; FNTSMC {r_fntsmc} s, NTSMC {r_ntsmc} s) and pays in control "
               "effort: its largest $|u|$ is {u_nfntsmc} {u_unit} against {u_fntsmc} (FNTSMC) and {u_ntsmc} (NTSMC), "
               "all at t = 0, where $s$ is largest and the high power $\\operatorname{{sig}}(s)^{{\\psi_2}}$ dominates.",
        text="""The Van der Pol circuit (50) from x(0) = {x0}, no disturbance, three controllers with the same gains:

| controller | surface, law | reaching time | on $s = 0$ | its bound | max \\|u\\| |
| --- | --- | --- | --- | --- | --- |
| NFNTSMC | (54)-(55), Lemma 3 | {r_nfntsmc} s | {z_nfntsmc} s | {b_nfntsmc} s | {u_nfntsmc} |
| FNTSMC | (56)-(57), Lemma 2 | {r_fntsmc} s | {z_fntsmc} s | {b_fntsmc} s | {u_fntsmc} |
| NTSMC | (58)-(59), Lemma 1 | {r_ntsmc} s | {z_ntsmc} s | {b_ntsmc} s | {u_ntsmc} |

Reaching time: $|s| \\le$ {s_tol} from then on (the Metrics tab's column); on $s = 0$: where the descent of $|s|$
stops, at the integrator's resolution (the arrival T_r bounds). The ordering is the paper's
claim: Lemma 3's switched exponents $\\gamma$ make the reaching law (37) stronger than Lemma 2's and Lemma 1's
far from the surface — and that strength is paid for in $u$.""",
        look="**Time series**: the {chart_s} chart (Fig. 3c) with the T_r marker, and the {chart_u} chart; "
             "**Metrics** for the table.",
        challenge=Challenge(
            task="Trade speed for effort: move the **Gains** (surface and reaching law) until NFNTSMC settles "
                 "within the time below while its largest $|u|$ stays under the limit. Press **Check**.",
            label="NFNTSMC",
            criteria=(Criterion("settling", "<=", 1.5, "settling time (enter R)", " s"),
                      Criterion("max_u", "<=", 500.0, "max |u|", " a.u./s²"))),
    ),
    TourStep(
        key="fixed_time",
        title="Fixed time, not finite time (Fig. 7)",
        preset=SWEEP_PRESET,
        overrides=FIXED_TIME_OVERRIDES,
        versions=(Version("super-twisting (finite time)", FIXED_TIME_FINITE),),
        facts=facts_fixed_time,
        figure="sweep",
        tabs=("Metrics",),
        predict="The initial state moves {decades} decades (powers of ten) farther away. How does the "
                "reaching time change for the paper's NFNTSMC-ADO, and for a finite-time law (super-twisting)? "
                "And can the sampled controller (dt = {dt} s) start from any distance?",
        answer="NFNTSMC-ADO: from {f_small} s to {f_large} s, never above {f_max} s (T_r = {Tr} s); super-twisting: "
               "from {l_small} s to {l_large} s, {l_ratio} times longer, and still growing. Not from any distance: "
               "above $|x_1(0)|$ = {x_lim} the sampled NFNTSMC {fail_status} ({x_lim_fine} at dt = {dt_fine} s).",
        text="""*Finite-time* control reaches the target in a time that grows with the distance of the initial
state; *fixed-time* control (Definition 1) has one bound for all of them. Loaded: test 3's three
initial states plus {x0_far}, NFNTSMC-ADO under test 2's disturbance d = {d}. All {runs} runs come within
the tolerance (the Metrics tab's reaching time) by {reach_max} s and settle in R (that is, to $|x_1| \\le \\delta$ =
{delta}, not to 0) by {settle_max} s, against T_r = {Tr_test3} s and T = {T_test3} s.

On $s = 0$ itself they are by {zero_max} s, and {n_late} of them after T_r ({late_list}). No contradiction, but
Theorem 2's fine print: with the observer, T_r counts from T*, the moment $\\hat{{D}}$ has converged (here {t_star} s,
where the Lyapunov chart's envelope starts), so the bound from t = 0 is T* + T_r = {t_star_tr} s, which every
run meets. T_r alone covers only a run whose observer error $e_D$ is zero throughout.

The chart below is a sweep of {n} initial states with $|x(0)|$ from {rmin} to {rmax} (two directions, log axis):

- **NFNTSMC-ADO** ($\\psi_1$ = {psi1}, $\\psi_2$ = {psi2}): the reaching time goes from {f_small} s to {f_large} s and never
  exceeds {f_max} s (bound {Tr} s); settling at most {f_set_max} s (bound {T} s). It saturates: far from the
  surface the $\\operatorname{{sig}}(s)^{{\\psi_2}}$ term of (37) with $\\psi_2 > 1$ brings any $|s|$ down to one in a bounded time.
- **Super-twisting** (the classical surface, $-k_1 |s|^{{1/2}} \\operatorname{{sign}}(s) + w$): a finite-time law with no
  power above one, so its reaching time grows with $|s(0)|$ without bound: {l_small} s to {l_large} s. (37) cannot
  become such a law within the paper's conditions: $\\psi_2 > 1$ and $\\alpha_2 > 0$ always keep the fixed-time term.

Fixed time is a property of the continuous law. The sampled one holds $u$ over each step, and far out the
law's powers above one make $u$, and the plant's rates with it, so large that one step is too long. Bisection
on $|x_1(0)|$ (direction (1, 0)): runs up to {x_lim}, {fail_status} from {x_fail} at dt = {dt} s (the dotted
line on the chart); from there the first held step alone moves $x_2$ from 0 to {jump}. At dt = {dt_fine} s the
limit moves out to {x_lim_fine} (first step: $x_2$ to {jump_fine}). Where exactly the loop gives out is not
traced here.

Runs that stayed finite: {f_ok} and {l_ok}. Choose the other version in the tour's menu to load super-twisting
from the step's initial states.""",
        look="The **Metrics** tab (every run against T_r and T); the sweep chart below this text.",
    ),
    TourStep(
        key="singularity",
        title="The singularity of a terminal surface: the patch switched off",
        preset="vdp-test1",
        overrides=SING_OFF,
        versions=(Version("with the sine patch (the preset's δ)", SING_RUNS, "vdp-test1"),),
        facts=facts_singularity,
        tabs=("Time series", "Metrics"),
        charts=("u",),
        predict="Shrink the sine patch of (16) to nothing, so that $\\omega = \\operatorname{{sig}}(x_1)^{{\\varphi_1}}$ down to "
                "$x_1 = 0$. This start crosses $x_1 = 0$ with $x_2 \\ne 0$ before it reaches the surface. What does $u$ do "
                "at the crossing, and does a ten times finer step tame it?",
        answer="$u$ spikes: its largest $|u|$ while $|x_1| \\le$ {band} is {u_off0} {u_unit} at dt = {dt0} s and {u_off1} at "
               "dt = {dt1} s without the patch, against {u_on0} and {u_on1} with it. A finer step makes it worse, not better: "
               "the samples land nearer $x_1 = 0$, where the term has no bound.",
        text="""A terminal surface uses a power $\\varphi_1 < 1$ of $x_1$. Its rate (36) holds
$\\dot{{\\omega}} = \\omega'(x_1)\\, x_2$, and without a patch $\\omega'(x_1) = \\varphi_1 |x_1|^{{\\varphi_1 - 1}}$: a negative power of a
number going to zero. The paper says it under (12): "if $x_1 = 0$ and $x_2 \\ne 0$, the singularity may occur due to
$\\varphi_1 - 1 < 0$". The equivalent part of $u$ (38) carries $\\beta_1 \\dot{{\\omega}}$, so $u$ would be infinite there. On the surface
itself nothing happens ($x_2 \\to 0$ with $x_1$); the danger is a trajectory that crosses $x_1 = 0$ *off* the surface,
as this one from x(0) = {x0} does. The patch $\\varpi \\sin x_1 + \\sigma \\operatorname{{sig}}(x_1)^{{\\theta}}$ of (14)/(16) replaces the power
inside $|x_1| \\le \\delta$ by a function of finite slope ($\\omega'(0)$ = {slope0} at δ = {delta}).

Loaded: the patch shrunk to δ = {delta_off} ($\\delta = 0$ itself divides by zero in $\\varpi$; (16) asks $0 < \\delta < 1$). Measured
at the crossing ($|x_1| \\le$ {band}, before $s = 0$), from runs that record every step:

| | dt = {dt0} s | dt = {dt1} s |
| --- | --- | --- |
| no patch: largest $\\lvert u \\rvert$ | {u_off0} | {u_off1} |
| no patch: largest $\\lvert \\beta_1 \\omega'(x_1) x_2 \\rvert$ | {term_off0} | {term_off1} |
| patch: largest $\\lvert u \\rvert$ | {u_on0} | {u_on1} |
| patch: largest $\\lvert \\beta_1 \\omega'(x_1) x_2 \\rvert$ | {term_on0} | {term_on1} |

Without the patch the peak grows {growth} times for a ten times finer step: the sample nearest the crossing
has $|x_1|$ = {x1_off1} (with $x_2$ = {x2_off1}), where $\\beta_1 \\varphi_1 |x_1|^{{\\varphi_1 - 1}} |x_2|$ = {term_formula}, and a finer
step only lands closer. With the patch the peak stays put: it is the law's, not the sampling's. The
Metrics tab's max |u| (the whole run) is {u_cell_off} without the patch and {u_cell_on} with it (there the
peak is at t = 0: {u0_on}); the reaching times hardly differ ({r_off} s and {r_on} s). With $\\varphi_1$ = {phi1} the blow-up is
mild, $|x_1|^{{\\varphi_1 - 1}}$; the smaller $\\varphi_1$, the steeper, and an actuator meets it as a kick.""",
        look="**Time series**: the {chart_u} chart, the spike at the crossing of $x_1 = 0$ (then the menu's version, "
             "with the patch); **Metrics**: max |u|.",
    ),
    TourStep(
        key="observer_vdp",
        title="The observer and its adaptive gain (Figs. 4, 5)",
        preset="vdp-test2",
        facts=facts_observer_vdp,
        notes=("Modelling choices the paper leaves open", "Gaps and the defaults chosen"),
        tabs=("Time series", "Metrics"),
        charts=("D", "v"),
        predict="The observer's switching gain $v$ must exceed $|\\dot{{D}}|$, which nobody tells it. Will $v$ stay "
                "far above $|\\dot{{D}}|$ (safe but noisy) or hug it?",
        answer="It hugs it: from t = {from} s, $v$ stays between {vmin} and {vmax} {v_unit} while $|\\dot{{D}}|$ reaches {dmax} "
               "{v_unit}, and "
               "$v > |\\dot{{D}}|$ holds from t = {gain_t} s to the end (Metrics, column v > |Ḋ| from).",
        text="""Test 2 adds d = {d}. The observer (18) runs a copy $\\varphi$ of the velocity driven by the model
plus $\\hat{{D}}$; by (19) its sliding variable $\\Lambda$ equals $\\hat{{D}} - D$, and the sliding-mode law for $\\hat{{D}}$
drives $\\Lambda$ to 0 in finite time (Theorem 1) as long as the switching gain $v(t) > |\\dot{{D}}|$.

This is the **equivalent-control** idea used backwards: on $\\Lambda = 0$ the switching term $-v \\operatorname{{sign}}(\\Lambda)$
averages to what holds the sliding mode, here $\\dot{{D}}$ (20). A fal filter $\\chi$ extracts that average (24)-(25),
and $v$ is pushed to $|\\chi|/\\eta_0 + \\eta_1$ ($\\eta_1$ = {eta1}) (22)-(23): just above $|\\dot{{D}}|$.

Measured: after {from} s the RMS of $\\hat{{D}} - D$ is {rmse} (over the whole run: {rmse_all}, the Metrics
tab's D̂ RMSE, which includes the start). The paper leaves $v_d$ and $\\varepsilon_0$ open; $v_d$ = {vd},
$\\varepsilon_0$ = {eps0} satisfy Proposition 1's (27) (see the notes below).""",
        look="**Time series**: the {chart_D} chart (Fig. 4) and the {chart_v} chart (Fig. 5), NFNTSMC-ADO.",
    ),
    TourStep(
        key="observer_arm",
        title="The arm's observer (Figs. 11, 12)",
        preset="arm-test2",
        facts=facts_observer_arm,
        notes=("Modelling choices the paper leaves open",),
        tabs=("Time series", "Metrics"),
        charts=("D", "v"),
        menus=("Joint",),
        predict="On the arm, d is a joint torque. Is the $D$ the observer estimates that torque?",
        answer="No: by (61) it is the lumped acceleration $D = M_0^{{-1}} d$ (Figs. 11-12 label it d). The charts "
               "plot $D$ ({D_unit}); its rate $|\\dot{{D}}|$ reaches {dmax1} and {dmax2} {v_unit} (joints 1 and 2).",
        text="""On the arm (60) d = {d} is a joint torque, so by (61) the observer estimates the
lumped $D = M_0^{{-1}} d$, an acceleration, not d itself (Figs. 11-12 label it d). That is what the
charts plot.

Measured per joint: $v > |\\dot{{D}}|$ from t = {gt1} s and {gt2} s to the end (max $|\\dot{{D}}|$ = {dmax1} and {dmax2});
after {from} s the RMS of $\\hat{{D}} - D$ is {rmse1} and {rmse2}. Joint 2's estimate law has $\\alpha_4 = \\beta_4$ = {a4_2}
against joint 1's {a4_1}.""",
        look="**Time series**: choose the joint in the **Joint** menu at the top of the tab, then the {chart_D} "
             "and {chart_v} charts.",
    ),
    TourStep(
        key="matched",
        title="Matched and unmatched disturbances: what the observer can cancel",
        preset="vdp-test2",
        versions=(Version("no disturbance (test 1)", (), "vdp-test1"),),
        facts=facts_matched,
        tabs=("Time series", "Metrics"),
        charts=("x1", "D"),
        predict="The observer cancels $d$ in $\\dot{{x}}_2$ (1). Suppose a disturbance acted on $\\dot{{x}}_1 = x_2 + d_u$ instead. "
                "Could any $u$, with or without an observer, still bring $x_1$ to 0?",
        answer="No. $u$ enters only $\\dot{{x}}_2$: on $s = 0$, $\\dot{{x}}_1 = -(\\alpha_1 \\operatorname{{sig}}(x_1)^{{\\kappa_1}} + \\beta_1 \\omega(x_1)) + d_u$, "
               "so a constant $d_u$ = {du0} leaves $x_1$ at {xs0} ({du1}: {xs1}), whatever the observer does. The matched "
               "$d$ of test 2 is cancelled: after {from} s $|x_1|$ stays below {x1_ado} with the observer.",
        text="""A disturbance is **matched** when it enters where the control does: in (1), $\\dot{{x}}_2 = F + B u + D$, so
$u$ can cancel any $D$, and on $s = 0$ the motion (the surface's own equation in $x_1$) does not contain $D$ at
all (invariance). Test 2's $d$ = {d} is matched:

| run | $\\max \\lvert x_1 \\rvert$ for t ≥ {from} s | reaching time |
| --- | --- | --- |
| NFNTSMC-ADO, with $d$ | {x1_ado} | {r_ado} |
| NFNTSMC, no observer, with $d$ | {x1_no} | {r_no} |
| NFNTSMC, no $d$ (test 1, the menu's version) | {x1_free} | {r_free} |

With the observer $\\hat{{D}}$ follows $D$ (RMS error {rmse} after {obs_from} s) and the run settles as if $d$ were not there;
without it the continuous reaching law (37) only pushes back, $|s|$ stays up to {s_no} and $x_1$ wanders.

An **unmatched** disturbance enters elsewhere, e.g. $\\dot{{x}}_1 = x_2 + d_u$. No $u$ reaches that equation, and
the observer (18) estimates only what is in $\\dot{{x}}_2$. The best the loop can do is hold $s = 0$; then
(15) gives $\\dot{{x}}_1 = -(\\alpha_1 \\operatorname{{sig}}(x_1)^{{\\kappa_1}} + \\beta_1 \\omega(x_1)) + d_u$: the sliding motion itself is
disturbed. For a constant $d_u$ it rests where the surface's pull equals $d_u$ (root of (15), $\\alpha_1 = \\beta_1$ = {a1},
δ = {delta}): $x_1^*$ = {xs0} for $d_u$ = {du0}, {xs1} for $d_u$ = {du1}. A stronger surface shrinks the offset, nothing
removes it. (The plants here have no input for $d_u$, so this part is the formula, not a run.) The paper
leaves mismatched disturbances to future work (Conclusion); [29] and [32] treat them with a surface
built on the disturbance estimate.""",
        look="**Time series**: the {chart_x1} chart (both runs start alike, only the one with the observer comes to 0) "
             "and the {chart_D} chart; **Metrics**: the reaching times.",
    ),
    TourStep(
        key="chattering",
        title="Chattering with and without the observer (Figs. 6, 13, 14)",
        preset="vdp-test2",
        facts=facts_chattering,
        notes=("Modelling choices the paper leaves open",),
        tabs=("Time series", "Metrics"),
        charts=("s", "u"),
        predict="The same law runs with and without the observer under the same d. Where do the charts differ: "
                "in how much $u$ chatters, or in whether $s$ settles at 0?",
        answer="An $s$ that never settles: its largest $|s|$ for t ≥ {from} s is {sv_no} {s_unit} without the "
               "observer against {sv_ado} {s_unit} with it; the chattering of $u$ is at most {share} % of $u$ in both.",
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
        look="**Time series**: the {chart_s} and {chart_u} charts of both runs (Fig. 6); the offset of NFNTSMC's $s$ "
             "is the visible difference.",
    ),
    # chattering that does happen, and its two remedies (steps 11-13)
    TourStep(
        key="sign_law",
        title="Chattering: the sign law of classical SMC",
        preset=REMEDY_PRESET,
        overrides=SIGN_OVERRIDES,
        facts=facts_sign_law,
        notes=_NOTES_SMC,
        tabs=("Time series", "Metrics"),
        charts=("s", "u"),
        predict="The classical law $u = u_{{eq}} - K \\operatorname{{sign}}(s)$ reaches $s = 0$. Once there, does $u$ "
                "become smooth, like NFNTSMC-ADO's?",
        answer="No: $s$ keeps crossing 0, about {rate} times a second (every {every} steps of {ts} s), and each "
               "crossing makes $u$ jump by $2K$ = {jump}. The Metrics tab's chattering is {c_smc}, against {c_ado} "
               "for NFNTSMC-ADO: {ratio} times more.",
        text="""The previous step's two runs do not chatter: the paper's reaching law (38) is continuous. The classical
sliding-mode law is not: on the linear surface $s = e_2 + c e_1$ (c = {c}) it applies the equivalent control
plus $-K \\operatorname{{sign}}(s)$ with K = {K} > max $|D|$ = {d_max}, which reaches $s = 0$ (here at {r_smc}) and then
*switches*. A sampled controller cannot hold $s = 0$ exactly: $s$ crosses zero about **{rate} times a second**,
on average every {every} steps of Ts = {ts} s, and stays within {band} (about Ts (K + max $|D|$) = {band_pred}).

Each crossing flips $u$ by $2K$ = {jump}. On average the switching must equal what cancels $D$ (the
*equivalent control* again), so what is left is a square wave of $\\pm K$ around that average: its RMS,
$\\sqrt{{K^2 - \\overline{{D^2}}}}$ over the second half, is {rms_pred}. The Metrics tab measures chattering as
the RMS of $u$ above {f_cut} Hz over the second half of the run: **{c_smc}** for SMC against {c_ado} for
NFNTSMC-ADO. A real actuator would be asked to switch by {jump} at the sample rate: that is chattering.""",
        look="**Time series**: the {chart_u} chart, where SMC's $u$ fills a band of width $2K$ once $s = 0$ is reached, "
             "and the {chart_s} chart; **Metrics**: the chatter column.",
    ),
    TourStep(
        key="boundary_layer",
        title="Remedy 1: the boundary layer, smooth but not accurate",
        preset=REMEDY_PRESET,
        overrides=BL_OVERRIDES,
        versions=BL_VERSIONS,
        facts=facts_boundary_layer,
        notes=_NOTES_SMC,
        tabs=("Time series", "Metrics"),
        charts=("s", "u"),
        predict="Replace $\\operatorname{{sign}}(s)$ by the ramp $\\operatorname{{sat}}(s/\\varepsilon)$, a layer of "
                "width ε = {eps0}. The chattering goes. Does $s$ still reach the tolerance $|s| \\le$ {s_tol}?",
        answer="No: $|s|$ stays up to {s0}, about ε max $|D|$ / K = {pred0} (the Metrics tab's reaching time: {r0}); "
               "a layer must be thinner than {eps_tol} to get within {s_tol}.",
        text="""Inside the layer $|s| < \\varepsilon$ the switching term $-K \\operatorname{{sign}}(s)$ becomes the slope
$-K s/\\varepsilon$, so
$\\dot{{s}} = -(K/\\varepsilon)\\, s + D$: a first-order filter of $D$ with time constant ε/K = {tau} s, fast against $D$. So
$s$ does not go to 0, it follows $\\varepsilon D / K$: the law no longer rejects $D$, it only attenuates it by $K/\\varepsilon$.
Measured over the second half of the run (K = {K}, max $|D|$ = {d_max}; the sign law's $|s|$ there: {s_smc}):

| ε | max $\\lvert s \\rvert$ | ε max $\\lvert D \\rvert$ / K | chattering | reaching $\\lvert s \\rvert \\le$ {s_tol} |
| --- | --- | --- | --- | --- |
{table}

For every layer wider than K Ts/2 (below), $|s|$ is ε max $|D|$/K to the digits shown (ratio {ratio0} at
ε = {eps0}), and the chattering is gone ({c0} against {c_smc} for SMC). The default layer **never** gets
within {s_tol}: that takes ε < {s_tol} K / max $|D|$ = {eps_tol}. A thinner layer does, but only down to
about K Ts/2 = {eps_min}: below it one sampling step overshoots the layer (K Ts/ε = {kts} at ε = {eps3}),
the layer's own loop oscillates and chattering is back. (A thin layer is also a high gain $K/\\varepsilon$
from measurement noise to $u$.) Choose ε in the menu to load it.""",
        look="**Time series**: the {chart_s} chart (SMC-BL's $s$ follows $\\varepsilon D/K$, SMC's stays near 0) and the "
             "{chart_u} chart (the layer's $u$ runs through the middle of SMC's band); **Metrics** for each ε in "
             "the menu.",
    ),
    TourStep(
        key="super_twisting",
        title="Remedy 2: super-twisting, smooth and accurate",
        preset=REMEDY_PRESET,
        overrides=STA_OVERRIDES,
        versions=STA_VERSIONS,
        facts=facts_super_twisting,
        notes=("## Super-twisting",),
        tabs=("Time series", "Metrics"),
        charts=("s", "u"),
        predict="Super-twisting puts the sign function one integrator deeper: $u = u_{{eq}} - k_1 |s|^{{1/2}} "
                "\\operatorname{{sign}}(s) + w$, $\\dot{{w}} = -k_2 \\operatorname{{sign}}(s)$. Will it chatter like SMC, or "
                "lose accuracy like the boundary layer?",
        answer="Neither: chattering {c_sta} (SMC {c_smc}, SMC-BL {c_bl}) and $|s|$ up to {s_sta} over the second half "
               "(SMC {s_smc}, SMC-BL {s_bl}); it reaches $|s| \\le$ {s_tol} at {r_sta}.",
        text="""With $z = w + D$ the surface obeys $\\dot{{s}} = -k_1 |s|^{{1/2}} \\operatorname{{sign}}(s) + z$,
$\\dot{{z}} = -k_2 \\operatorname{{sign}}(s) + \\dot{{D}}$.
The discontinuity acts on $\\dot{{z}}$, not on $u$: $u$ is continuous, and $D$ is cancelled by the integral $w$
(which tends to $-D$ on $s = 0$), not by a switching term. The price is a condition on $\\dot{{D}}$ instead of $D$:

- $k_2 > |\\dot{{D}}|$ is **necessary**, otherwise $\\dot{{z}}$ cannot be held at 0 and $s$ leaves the surface. Here
  $|\\dot{{D}}| \\le$ L = {L} (the terms of d; the run's largest $|\\dot{{D}}|$ is {L_meas});
- Levant's standard choice $k_1$ = {lev1} √L = **{k1}**, $k_2$ = {lev2} L = **{k2}** (loaded). It is not a proof: Levant's
  sufficient condition $k_1 \\ge 2 \\sqrt{{L (k_2 + L)/(k_2 - L)}}$ would ask $k_1 \\ge$ {k1_suff} at this $k_2$; convergence
  is checked here by measurement.

| law | chattering | max $\\lvert s \\rvert$, second half | reaching $\\lvert s \\rvert \\le$ {s_tol} | max $\\lvert u \\rvert$ |
| --- | --- | --- | --- | --- |
| STA | {c_sta} | {s_sta} | {r_sta} | {u_sta} |
| SMC-BL (ε = {eps}) | {c_bl} | {s_bl} | {r_bl} | {u_bl} |
| SMC (K = {K}) | {c_smc} | {s_smc} | {r_smc} | {u_smc} |

STA chatters as little as the boundary layer and holds $|s|$ below even the sign law's sampled band. Choose
$k_2$ = {k2_low} < L in the menu: $|s|$ rises to {s_low} and the Metrics tab's reaching time reads {r_low} (chattering {c_low}).
Theorem 2 does not cover STA (its reaching time grows with |s(0)|: no fixed-time bound), so the Metrics
tab gives it no bound to pass or fail.""",
        look="**Time series**: the {chart_s} chart (tick *log |s|* to compare the three levels) and the {chart_u} "
             "chart (STA's $u$ is smooth); **Metrics**: the chatter and reach columns.",
    ),
    TourStep(
        key="reaching_condition",
        title="The reaching condition: why s gets to zero",
        preset=REMEDY_PRESET,
        overrides=SIGN_OVERRIDES,
        facts=facts_reaching_condition,
        notes=_NOTES_SMC,
        tabs=("Time series", "Metrics"),
        charts=("s",),
        predict="The classical reaching condition $s \\dot{{s}} \\le -\\eta |s|$ ($\\eta > 0$) makes $|s|$ fall at least at the "
                "rate $\\eta$. The sign law SMC meets it. Does the paper's law (37) meet it too, with some $\\eta > 0$?",
        answer="No. Near the surface (37)'s $|s|$ falls ever more slowly: at $|s|$ = {s_near} only at {slowest_ado} per s, and "
               "the rate goes to 0 with $|s|$. It reaches $s = 0$ all the same (at {z_ado} s), because it meets a stronger "
               "condition: $|s|$ falls at least at $\\beta_2 |s|^{{\\varphi_2}}$ (measured: at least {ratio_min} $|s|^{{\\varphi_2}}$, "
               "$\\beta_2$ = {beta2}). SMC's $|s|$ falls at {slowest_smc} per s or faster, above $\\eta$ = {eta}.",
        text="""For $V = s^2/2$, $\\dot{{V}} = s \\dot{{s}}$. The **reaching condition** $s \\dot{{s}} < 0$ says that $|s|$ falls
wherever $s \\ne 0$. It is not enough: $\\dot{{s}} = -s$ meets it and never arrives. The **η-reaching condition**
$s \\dot{{s}} \\le -\\eta |s|$, i.e. $\\frac{{d}}{{dt}}|s| \\le -\\eta$, makes $|s|$ fall at a rate of at least η, so $s = 0$ is reached within
$|s(0)|/\\eta$.

Measured on the two runs loaded (vdp-test2, the sign law's step), between consecutive samples with
$|s|$ above the tolerance {s_tol}, before each is on $s = 0$:

- **SMC**, $\\dot{{s}} = -K \\operatorname{{sign}}(s) + D$: $s \\dot{{s}} < 0$ at {share_smc} % of them, and $|s|$ falls at {slowest_smc} to
  {fastest_smc} per s. K = {K} > max $|D|$ = {d_max} gives $\\eta = K - \\max|D|$ = {eta}, so from $|s(0)|$ = {s0_smc} the
  condition promises $s = 0$ within {t_eta} s; it is there at {z_smc} s.
- **NFNTSMC-ADO**, (39): $\\dot{{s}} = -\\alpha_2 \\operatorname{{sig}}(s)^{{\\kappa_2}} - \\beta_2 \\operatorname{{sig}}(s)^{{\\gamma_2}}$ once $\\hat{{D}} = D$:
  $s \\dot{{s}} < 0$ at {share_ado} %, but the rate goes from {fastest_ado} per s far out (from $|s(0)|$ = {s0_ado}) down
  to {slowest_ado} near the surface. No η > 0 holds down to $s = 0$. What holds instead, for $|s| < 1$ and after the
  observer has converged (t ≥ {t_star} s), is $\\frac{{d}}{{dt}}|s| \\le -\\beta_2 |s|^{{\\varphi_2}}$ with $\\varphi_2$ = {phi2} < 1: measured,
  $-\\frac{{d}}{{dt}}|s| / |s|^{{\\varphi_2}}$ is at least {ratio_min} ($\\beta_2$ = {beta2}). A power below one is enough for finite
  time, and the power $\\psi_2 > 1$ far out makes the time fixed (Lemma 3): $s \\dot{{s}} \\le -\\alpha_2|s|^{{\\kappa_2+1}} - \\beta_2|s|^{{\\gamma_2+1}}$.

The η-condition is sufficient, not necessary: the paper's law breaks it near $s = 0$ and still arrives, here
earlier (the Metrics tab's reaching times: {r_ado} s against SMC's {r_smc} s, from other values of $s(0)$).""",
        look="**Time series**: the {chart_s} chart (tick *log |s|*: SMC's $|s|$ falls along a straight line in time, "
             "NFNTSMC-ADO's slows down as it nears 0); **Metrics**: the reaching times.",
    ),
    TourStep(
        key="equivalent_control",
        title="The equivalent control: what the switching averages to",
        preset=REMEDY_PRESET,
        overrides=EQ_RUNS,
        facts=facts_equivalent_control,
        notes=_NOTES_SMC,
        tabs=("Time series", "Metrics"),
        charts=("u",),
        predict="On $s = 0$ the sign law's $u$ jumps between two levels thousands of times a second. Which continuous "
                "$u$ would hold $s = 0$ just as well, and how close is the switching $u$, averaged, to it?",
        answer="The equivalent control $u_{{eq}}$, the $u$ that makes $\\dot{{s}} = 0$. Averaged over {win} ms ({steps} steps), "
               "SMC's $u$ differs from super-twisting's continuous $u$ on the same surface by {rms_avg} {u_unit} RMS "
               "({share} % of K = {K}); unaveraged by {rms_raw}.",
        text="""On the surface $s = e_2 + c\\, e_1$ (c = {c}), $\\dot{{s}} = F(x) + B u + D + c\\, x_2$. The **equivalent control** is
the $u$ that keeps $\\dot{{s}} = 0$: $u_{{eq}} = -B^{{-1}} (F(x) + c\\, x_2 + D)$. It needs $D$, which nobody measures. The sign
law uses the known part and replaces $-B^{{-1}} D$ by $-B^{{-1}} K \\operatorname{{sign}}(s)$: on $s = 0$ the switching cannot
stay at either level, and in the mean it does exactly what $u_{{eq}}$ would (Filippov's solution, Utkin's
equivalent-control method). So $u = u_{{eq}}$ + a square wave of zero mean.

Loaded: SMC beside super-twisting (STA), same surface, same start. Once on $s = 0$, STA's $u$ is continuous
and holds $s$ there, so it *is* $u_{{eq}}$ up to its tiny $|s|$. Measured over the second half, at every step:

- SMC's $u$ minus STA's: {rms_raw} RMS (the square wave; SMC's chattering {c_smc} against STA's {c_sta}, Metrics);
- SMC's $u$ averaged over {win} ms ({steps} steps) minus STA's: **{rms_avg}** RMS, {share} % of K.

The same idea runs the paper's observer backwards: the switching term $v \\operatorname{{sign}}(\\Lambda)$ of (18), filtered
by the fal filter (24)-(25), *is* the equivalent value $\\dot{{D}}$ (20), which the adaptive law (22) reads (the
observer step). And (38) is $u_{{eq}}$ of (35) with $\\hat{{D}}$ for $D$, plus the reaching law.""",
        look="**Time series**: the {chart_u} chart, SMC's band of width $2K$ and STA's smooth line through its middle; "
             "**Metrics**: the chatter column.",
    ),
    TourStep(
        key="load",
        title="A sudden load (Figs. 15, 16)",
        preset="arm-load",
        facts=facts_load,
        tabs=("Time series", "Live"),
        charts=("e1", "s"),
        predict="The second link's mass jumps and the controller is not told. Which run's tracking error jumps "
                "more, with or without the observer?",
        answer="Without: the load adds {de1_no} / {de2_no} rad to the error without the observer, {de1_ado} / {de2_ado} "
               "rad with it.",
        text="""At t = {t_load} s (the marker *load change* on the charts) the second link's mass jumps from {m2} kg
to {m2_new} kg; the controller's model keeps {m2} kg, so $D$ gains a state- and input-dependent part that
the observer has to pick up.

What the load adds to the tracking error $\\xi_1$ in the {win} s after the jump (the same run without the
load subtracted), joint 1 / joint 2: **{de1_ado} / {de2_ado} rad** with the observer, {de1_no} / {de2_no}
rad without. Largest $|s|$ in that window: {s1_ado} / {s2_ado} with the observer, {s1_no} / {s2_no} without.

With the observer, {recovery}: the "nominal performance recovery" of the paper.

This is behaviour outside the theorems, not a case of them: the jump makes $D$ jump, so $\\dot{{D}}$ is
impulsive at t = {t_load} s and Assumption 1 ($|\\dot{{D}}| < D_1$) fails there. The Metrics tab says
*no verdict* for both runs and why: the bounds cover the run before the jump; after it a new fixed-time
transient starts from the state at the jump, if the gains' conditions hold for the new plant.""",
        look="**Time series** around the *load change* marker at t = {t_load} s: the {chart_e1} (Fig. 15) and "
             "{chart_s} (Fig. 16) charts. To do it yourself, open the **Live** tab, switch live mode on and press "
             "**Load**.",
    ),
    TourStep(
        key="critical",
        title="Reading the paper critically",
        preset="vdp-test1",
        versions=CRITICAL_VERSIONS,
        facts=facts_critical,
        notes=("### 1.", "### 2.", "### 3.", "### 4.", "### 5.", "### 6.", "### 7."),
        tabs=("Metrics",),
        predict="A printed bound says 'at most this long'. If the paper printed it wrong, how would you find out "
                "without redoing the proof?",
        answer="Simulate a case where the printed and derived forms differ and compare with the measured time: "
               "with $\\alpha_2$ = {a2}, $\\beta_2$ = {b2} NFNTSMC comes within the tolerance at {log_reach} s (on $s = 0$ at {log_zero} s), above the printed "
               "T_r = {Tr_p} s, below the derived {Tr_d} s.",
        text="""Every formula here was checked independently (quadrature, units, energy, the paper's own numbers);
the notes below list how. Pick a version in the menu to load it; the **Metrics** tab recomputes its bounds.

| printed | what is wrong | what it changes |
| --- | --- | --- |
| log term of (6), (8), (42), (45), (47) | $\\ln(1 + \\alpha/\\beta)/(\\beta(1-\\varphi))$; the integral (10) gives $\\alpha$ in the denominator | nothing when $\\alpha = \\beta$ (all the paper's examples). With $\\alpha_2$ = {a2}, $\\beta_2$ = {b2} the log term is {log_d} s derived against {log_p} s printed (the factor $\\beta/\\alpha$ = {ratio} applies to it alone); the whole T_r is {Tr_d} s against {Tr_p} s ({Tr_ratio} times). NFNTSMC is within the tolerance at {log_reach} s, on $s = 0$ at {log_zero} s: the printed "bound" is broken |
| $\\dot{{\\omega}}$ in (35), (36) | $x_2$ twice; $\\beta_1 \\dot{{\\omega}} x_2$ has the units of $x_2^2$ | NFNTSMC comes within the tolerance at {od_p} s instead of {od_d} s (on $s = 0$ at {od_zp} s instead of {od_zd} s; bound {Tr1} s); largest $\\lvert u \\rvert$ {od_u} |
| reaching term of (53), (55) | $\\operatorname{{sig}}(s)^{{\\varphi_2}}$ for the $\\operatorname{{sig}}(s)^{{\\gamma_2}}$ of (37) | as printed the law is Lemma 2's: the Metrics tab recomputes T_r = {Tr_l2} s and the runs ({rx_list} s) pass it ({pass_l2} of {n3}); but the paper reports Lemma 3's T_r = {Tr3} s for test 3, and {above} of {n3} runs are above that: its own number implies $\\gamma_2$ |
| feed-forward of (63) | $\\dot{{q}}_d$ where $\\ddot{{q}}_d$ belongs | NFNTSMC's reaching times as printed: {ff1} / {ff2} (T_r = {Tr_arm} s; "never": $\\lvert s \\rvert$ does not stay within the tolerance) |
| C and G of (60) | velocity indices swapped; $\\cos q_2$ for $\\cos q_1$ | a free swing ({swing} s) keeps its energy to {drift_ok} with the consistent model, drifts {drift_c} % (C) and {drift_g} % (G) as printed; closed loop: $\\xi_1$ differs by at most {cg_de} rad, because the model cancels the same terms |

Two more: Remark 4's "steady-state error" does not exist, the remark is badly worded (the step on ω1 and ω0), and Theorem 2 counts T_r from the moment
the observer has converged ($e_D = 0$ in (41)), a moment the paper does not bound (the reality check on
the observer's initial error below).""",
        look="The **Metrics** tab: T_r and the measured times for the version chosen in the menu above.",
    ),
    TourStep(
        key="effort",
        title="Reality check: the control effort",
        preset="vdp-test1",
        versions=(Version(f"from x0 = ({FAR_X0[0]:g}, {FAR_X0[1]:g})", EFFORT_OVERRIDES),),
        facts=facts_effort,
        tabs=("Time series", "Metrics"),
        charts=("u",),
        predict="Fixed time means the time hardly grows with the distance. What must grow instead when the start "
                "is six times farther away?",
        answer="The control: from x0 = {x0_far} NFNTSMC's largest $|u|$ is {u_far} {u_unit} (against {u_nfntsmc} from {x0}), "
               "still within $|s| \\le$ {s_tol} at {r_far} s (on $s = 0$ at {z_far} s).",
        text="""Nothing is free: the reaching law's high power $\\alpha_2 \\operatorname{{sig}}(s)^{{\\psi_2}}$ makes the time independent of the
distance by making the *control* grow with it. From x(0) = {x0} the largest $|u|$ is {u_nfntsmc} for NFNTSMC
against {u_fntsmc} (FNTSMC) and {u_ntsmc} (NTSMC). Choose the far version in the menu: from x0 = {x0_far}
NFNTSMC's largest $|u|$ is **{u_far}**; it comes within the tolerance at {r_far} s and is on $s = 0$ at {z_far} s
(T_r = {Tr} s). The peak sits at the start:
after {ms} ms it is {u_far_1ms}, after {later} s {u_far_01}.

No real actuator delivers that; a real design saturates $u$, and then the fixed-time bound no longer holds.""",
        look="**Time series**: the {chart_u} chart; **Metrics**: the max |u| column.",
        challenge=Challenge(
            task="Load the far version in the menu. From that start the largest $|u|$ is set by the far-field powers: "
                 "trade them (the reaching law's $\\psi_2$, the surface's $\\psi_1$, in **Gains**) until NFNTSMC far "
                 "stays under the effort limit below and still settles within the time below. Press **Check**.",
            label="NFNTSMC far",
            criteria=(Criterion("max_u", "<=", 5e4, "max |u|", " a.u./s²"),
                      Criterion("settling", "<=", 1.5, "settling time (enter R)", " s"))),
    ),
    TourStep(
        key="actuator",
        title="Reality check: a real actuator and the fixed-time bound",
        preset="arm-torque-limit",
        versions=(Version("no torque limit (the paper)", ACTUATOR_FREE),),
        facts=facts_actuator,
        notes=("## The real loop",),
        tabs=("Time series", "Metrics"),
        charts=("u",),
        predict="The motors of this arm deliver at most a few tens of N m. Does the fixed-time bound T_r still "
                "hold when the law asks for more, and do the three controllers still finish in the same order?",
        answer="No promise is left: NFNTSMC's joint 2 saturates for {t_sat2} s and comes within the tolerance at "
               "{r_lim} s, later than T_r = {Tr} s (without the limit: {r_free} s). And the ranking flips: with the "
               "limit {first_lim} finishes first ({r_nt1} / {r_nt2} s against NFNTSMC's {r_nf1} / {r_nf2} s); "
               "without it {first_free} does ({rf_nf1} / {rf_nf2} s against {rf_nt1} / {rf_nt2} s).",
        text="""Theorem 2 substitutes (38) into (35) to get $\\dot s = -\\alpha_2 \\operatorname{{sig}}(s)^{{\\kappa_2}} - \\beta_2 \\operatorname{{sig}}(s)^{{\\gamma_2}}$ (39): that
step needs the actuator to deliver whatever $u$ the law computes, at once. This arm's motors stop at
{umax1} N m (joint 1) and {umax2} N m (joint 2), while NFNTSMC asks joint 2 for up to {u_free2} N m. While $u$ is clipped,
$s$ does not obey the reaching law, and Lemma 3's bound has nothing to say about that stretch.

NFNTSMC's joint 2 saturates for **{t_sat2} s** (joint 1 for {t_sat1} s) and comes within the tolerance at {r_lim} s
(on $s = 0$ at {z_lim2} s) against T_r = {Tr} s; without the limit at {r_free} s (on $s = 0$ at {z_free2} s). The **Metrics**
tab therefore gives no pass or fail against the bound: it says that Theorem 2's assumptions did not hold and for
how long $u$ saturated.

The limit also **reorders the controllers**. NFNTSMC's strong reaching law asks for the most torque, so it spends
the longest time clipped; NTSMC's joint 2 is clipped for only {t_sat2_nt} s and keeps more of its own law:

| reaching time, joint 1 / joint 2 | NFNTSMC | FNTSMC | NTSMC |
| --- | --- | --- | --- |
| torque limit | {r_nf1} / {r_nf2} s | {r_fn1} / {r_fn2} s | {r_nt1} / {r_nt2} s |
| no limit (the paper) | {rf_nf1} / {rf_nf2} s | {rf_fn1} / {rf_fn2} s | {rf_nt1} / {rf_nt2} s |

With the limit {first_lim} is first, without it {first_free}: a ranking by the bounds (T_r = {Tr} s for NFNTSMC,
{Tr_nt} s for NTSMC) says nothing about a saturated loop. These runs have no observer; in a run with one, the
observer is fed the applied torque, not the commanded one, the standard remedy against windup (see the notes).
The **Real loop** folder of the Scenario tab also has a rate limit, a lag, an input delay, the controller's
sample time and the sensors.""",
        look="**Time series**: choose joint 2 in the **Joint** menu at the top of the tab, then the {chart_u} chart, "
             "applied against commanded; **Metrics**: the reaching times and the lines under the table.",
        joint=1,
        menus=("Joint",),
    ),
    TourStep(
        key="sampling",
        title="Reality check: the sampling time",
        preset="vdp-test1",
        versions=tuple(Version(f"dt = {dt:g} s", (f"dt={dt:g}",)) for dt in SAMPLING_DTS),
        facts=facts_sampling,
        notes=("## Sampled data",),
        tabs=("Metrics", "Time series"),
        charts=("V",),
        predict="A digital controller computes $u$ once per sample and holds it. Does a ten times longer sample "
                "change the reaching time a little or a lot, and does it keep the controllers' order?",
        answer="At dt = {dt1} s NFNTSMC comes within the tolerance at {r1} s (against {r_base} s at {dt0} s); at dt = {dt2} s "
               "at {r2} s, and it is no longer first: {first2} is ({nt2} s).",
        text="""The theory is continuous-time; the simulation, like any digital controller, evaluates $u$, the
observer and the adaptive law once per step of dt and holds them (zero-order hold), while the plant
moves on (RK4). The paper gives no step size; the presets use dt = {dt0} s.

| dt | NFNTSMC: reaching time | on $s = 0$ | settling time | NTSMC: reaching time |
| --- | --- | --- | --- | --- |
| {dt0} s | {r_base} s | {z_base} s | {s_base} s | {nt_base} s |
| {dt1} s | {r1} s | {z1} s | {s1} s | {nt1} s |
| {dt2} s | {r2} s | {z2} s | {s2} s | {nt2} s |

A held, steep control does three things here, all measured:

- **Near $s = 0$ it cannot hold $s$ at 0.** Each held step overshoots what the law would do within it: at
  dt = {dt2} s, once on the surface ({z2} s), $s$ changes sign at {flip2} % of the steps. $|s|$ stays in a
  *quasi-sliding band* that widens with dt: late in the run V levels at {V2} at dt = {dt2} s ($|s|$ up to
  {band2}) against {V0} at dt = {dt0} s ($|s|$ up to {band0}); on the {chart_V} chart the curves level off
  there. The approach to the band is slower too: $|s|$ is within the tolerance only from {r2} s.
- **It settles earlier.** The peak $|u|$ = {u0} at t = 0 is held for a whole step: after it ({t_first} s) $x_2$ is
  {x2_held} against {x2_fast} in the fast loop, so the state runs ahead ($x_1$ = {x1_held} against {x1_fast} at
  t = {t_mid} s) and enters R at {s2} s, before $|s|$ is within the tolerance.
- **It reorders the controllers.** At dt = {dt2} s {first2} comes within the tolerance first ({nt2} s against
  NFNTSMC's {r2} s): the order of step 4 belongs to the continuous law.

T_r = {Tr} s in every case: the bound knows nothing about sampling.""",
        look="The **Metrics** tab for each dt chosen in the menu, and the {chart_V} chart of the **Time series** tab.",
    ),
    TourStep(
        key="noise",
        title="Reality check: measurement noise and the realizable observer",
        preset="vdp-test2",
        overrides=NOISE_OVERRIDES,
        versions=(Version("no noise, ideal Λ", ("options.noise_std=0", "options.lambda_form=ideal")),
                  Version("noise, ideal Λ (not realizable)", ("options.lambda_form=ideal",))),
        facts=facts_noise,
        notes=("Modelling choices the paper leaves open",),
        tabs=("Time series", "Metrics"),
        charts=("D", "u", "v"),
        predict="The observer needs $\\dot{{e}}$, which contains the unmeasured acceleration. A real implementation "
                "differentiates the measured velocity. What does velocity noise with a tiny std do to $\\hat{{D}}$?",
        answer="It ruins it: with noise std {std} {x2_unit} the estimate's RMS error is {rmse_noisy} {D_unit} (the Metrics "
               "tab's D̂ RMSE), against {rmse_clean} {D_unit} without noise.",
        text="""$\\Lambda$ of (18) needs $\\dot{{e}}$, i.e. the acceleration, which is not measured. The paper's simulations
use the exact one (then $\\Lambda = \\hat{{D}} - D$, (19)); a realizable observer takes a backward difference of the
measured $e$, which divides the velocity noise by dt = {dt} s: a std of {std} becomes about {amplified}.

Loaded: test 2 with white noise of std {std} on the measured $x_2$ and the backward difference. The RMS
error of $\\hat{{D}}$ is **{rmse_noisy}** (no noise: {rmse_clean}; the same noise with the exact, unrealizable
$\\dot{{e}}$: {rmse_ideal}). The observer now adds chattering to $u$: the Metrics tab's chattering (the RMS of $u$ above
{f_cut} Hz) is {cu_noisy} against {cu_clean} without noise, and $|s|$ stays up to {s_noisy} (clean: {s_clean}), above the tolerance (the Metrics tab's
reaching time: {reach_noisy}). The steep slope $\\varpi$ of the patch (the step on the three regions) amplifies the same noise once more.

**The adaptive law collapses.** The {chart_v} chart shows it: after {obs_from} s the gain $v$ stays between {v_lo} and
{v_hi}, at its floor $\\eta_1$ = {eta1}, while $|\\dot{{D}}|$ reaches {ddot}; $v > |\\dot{{D}}|$ holds in only {share_v} % of the
samples, and the Metrics tab's v > |Ḋ| reads {gain_noisy}. Theorem 1's premise never holds. The law (22)-(23) lifts $v$
by $|\\chi|/\\eta_0$, where $\\chi$ filters the switching term $v \\operatorname{{sign}}(\\Lambda)$; with the noise $|\\Lambda|$ is about
{lam_noisy} and its sign flips at random, so $\\chi$ averages out (median $|\\chi|$ {chi_noisy}, against {chi_clean} without
noise) and $v$ falls to $\\eta_1$.""",
        look="**Time series**: the {chart_D} chart (D̂ is a band around D), the {chart_u} chart and the {chart_v} chart; "
             "**Metrics**: D̂ RMSE and v > |Ḋ|.",
        challenge=Challenge(
            task="Keep the noise and the realizable observer, and lower the estimate's RMS error below the limit by "
                 "tuning the observer gains $\\alpha_4, \\beta_4$ (or the filter) in **Gains**. Press **Check**.",
            label="NFNTSMC-ADO",
            criteria=(Criterion("observer_rmse", "<=", 0.3, "D̂ RMSE", " a.u./s²"),),
            keep=(("noise_std", NOISE_STD), ("lambda_form", "difference"))),
    ),
    TourStep(
        key="observer_init",
        title="Reality check: a large initial observer error",
        preset="vdp-test2",
        overrides=OBS_INIT_OVERRIDES,
        versions=(Version("D̂(0) = 0, the paper's α4 = β4", (), "vdp-test2"),),
        facts=facts_observer_init,
        notes=("Modelling choices the paper leaves open",),
        tabs=("Time series", "Metrics"),
        charts=("D", "s"),
        predict="Theorem 2's T_r does not depend on the observer. If $\\hat{{D}}$ starts far from $D$, can the "
                "reaching time exceed T_r? And can you still bound it from the gains, from t = 0?",
        answer="Yes: with $\\hat{{D}}(0)$ = {D0} and $\\alpha_4 = \\beta_4$ = {a4} NFNTSMC-ADO reaches the tolerance at {reach} s, above "
               "T_r = {Tr} s (the Metrics tab says fail). A bound remains: $t_0$ + {T_lam} s + T_r = {T_all} s, where "
               "$t_0$ = {gain_t} s is when $v > |\\dot{{D}}|$ begins (measured) and {T_lam} s is Lemma 1's bound for $\\Lambda$; "
               "only $t_0$ has no bound of its own.",
        text="""Theorem 2's proof sets the observer error $e_D = \\hat{{D}} - D$ to zero in (41): T_r counts from the moment
the observer has converged. Theorem 1 gives no bound for that moment, but its proof holds most of one. Once
$v > |\\dot{{D}}|$ (from a time $t_0$), (20)-(21) make $|\\Lambda|$ fall at least as fast as Lemma 1's system (3) with $\\alpha_4, \\beta_4, \\psi_4, \\varphi_4$, so
$\\Lambda = \\hat{{D}} - D$ reaches 0 within (4): $T_\\Lambda = \\frac{{1}}{{\\alpha_4(\\psi_4 - 1)}} + \\frac{{1}}{{\\beta_4(1 - \\varphi_4)}}$. Then $s$ reaches 0 within
T_r from wherever it is (a fixed-time bound holds from any state). Only $t_0$, the time the adaptive law (22)
takes to lift $v$ above $|\\dot{{D}}|$, is unbounded.

Loaded: test 2 with $\\hat{{D}}(0)$ = {D0} and slow estimate gains $\\alpha_4 = \\beta_4$ = {a4} (the paper: {a4_paper}).
NFNTSMC-ADO comes within the tolerance at **{reach} s** (on $s = 0$ at {z_reach} s), above T_r = {Tr} s;
$v > |\\dot{{D}}|$ holds from $t_0$ = {gain_t} s.

**Exercise: bound the reaching time here.** With $\\psi_4$ = {psi4}, $\\varphi_4$ = {phi4}: $T_\\Lambda$ = {T_lam} s, so the
reaching time is at most $t_0 + T_\\Lambda$ + T_r = {T_all} s. The measured {reach} s is {share_all} % of it: the sum of
two worst cases is far from tight. With $\\hat{{D}}(0) = 0$ and the paper's gains (the menu's other version) it
reaches at {reach_paper} s.""",
        look="**Time series**: the {chart_D} chart ($\\hat{{D}}$ starting far off) and the {chart_s} chart; **Metrics**: "
             "reaching time against T_r.",
        challenge=Challenge(
            task="Keep $\\hat{{D}}(0)$ and make NFNTSMC-ADO reach $s = 0$ within its bound again, with the observer "
                 "gains in **Gains**. Press **Check**.",
            label="NFNTSMC-ADO",
            criteria=(Criterion("reaching", "<=", "T_r", "reaching time", " s"),),
            keep=(("D_hat", 100.0),)),
    ),
    TourStep(
        key="live",
        title="Now push it yourself: live mode",
        preset="arm-test2",
        facts=facts_live,
        tabs=("Live",),
        predict="A kick knocks $s$ off the surface. How long until it is back?",
        answer="At most T_r = {Tr} s after the kick, once the observer has caught up: try it.",
        text="""The **Live** tab runs the arm (or the circuit) at wall-clock speed. Switch it on and, while it
runs, move a gain in **Gains**, **kick** a joint, change the **load** (m2 = {m2} kg now) or add
measurement **noise**, and watch $\\hat{{D}}$ follow $D$ and $s$ return to zero, within T_r = {Tr} s of a kick
that knocks $s$ off the surface.""",
        look="The **Live** tab (left) and the live charts (right).",
    ),
)


def step_index(key: str) -> int:
    for i, s in enumerate(STEPS):
        if s.key == key:
            return i
    raise KeyError(key)
