"""The scenario model: what one simulation compares, as frozen dataclasses, and the gains' specs.

A :class:`Scenario` is one :class:`Plant`, one set of gains, a disturbance and a desired
trajectory (:data:`Signal`), the real loop (:class:`RealLoop`) and the runs to compare
(:class:`Run`: controller, observer on or off, initial state). :data:`GAIN_SPECS` gives every
gain's open range, symbol, equation and meaning.

The annotations are the schema: ``NonNeg``, ``Literal[...]`` and ``Annotated[int, Meta(ge=..,
le=..)]`` carry the constraints that :mod:`ftsmc.core.scenario` (the preset file, its validation
and I/O) checks and publishes as a JSON Schema. This module reads no file and validates nothing
itself: a Scenario built by hand is trusted, one from a file went through
:func:`ftsmc.core.scenario.scenario_from_dict`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from msgspec import Meta

from .laws import LAW_NAMES
from .laws import label as law_label

#: Largest number of steps one run may take (t_final / dt); caps the work any request can ask for.
MAX_STEPS = 5_000_000
#: Most runs one scenario compares.
MAX_RUNS = 16
#: Largest ``options.max_samples`` (samples one run's trace keeps), and the most samples all runs
#: of a scenario keep together: 400 000 arm samples are about 260 MB as trace JSON (650 B each).
MAX_SAMPLES = 200_000
MAX_TOTAL_SAMPLES = 400_000

#: Largest input delay, in controller samples (the delay line lives in the kernel's state).
MAX_DELAY = 1000

#: The built-in laws' names, from the registry (core/laws.py: the last three, the classical baseline and
#: the super-twisting algorithm, are not in the paper, and Theorem 2 does not cover them); with the
#: plug-in laws registered now: ``laws.law_names()``.
CONTROLLERS = LAW_NAMES
LAMBDA_FORMS = ("ideal", "difference")
DISTURBANCE_INPUTS = ("torque", "acceleration")
TERM_KINDS = ("sin", "cos", "exp", "const")

#: Constrained numbers of the schema (msgspec checks them; the names read in the messages).
NonNeg = Annotated[float, Meta(ge=0)]
Positive = Annotated[float, Meta(gt=0)]


@dataclass(frozen=True)
class GainSpec:
    """Valid range and meaning of one gain; ``lo`` and ``hi`` are open bounds."""

    name: str
    symbol: str
    lo: float
    hi: float
    equation: str
    meaning: str
    #: Value used when a preset file does not give the gain (None: the file must give it).
    default: float | None = None

    def allowed(self) -> str:
        if math.isinf(self.hi):
            return f"{self.name} > {self.lo:g}"
        return f"{self.lo:g} < {self.name} < {self.hi:g}"

    def contains(self, x: float) -> bool:
        return self.lo < x < self.hi


_INF = math.inf


def _four(prefix: str, symbol: str, lo: float, hi: float, where: tuple[str, str, str, str], meaning: str) -> list[GainSpec]:
    return [GainSpec(f"{prefix}{i}", f"{symbol}{i}", lo, hi, where[i - 1], meaning) for i in range(1, 5)]


_WHERE = ("(15) surface", "(37) reaching law", "(18) observer e-loop", "(18) observer estimate")

#: Every gain, in the order the dashboard groups them.
GAIN_SPECS: tuple[GainSpec, ...] = tuple(
    _four("alpha", "α", 0.0, _INF, _WHERE, "weight of the high-order (kappa) term")
    + _four("beta", "β", 0.0, _INF, _WHERE, "weight of the low-order (gamma / phi) term")
    + _four("psi", "ψ", 1.0, _INF, _WHERE, "exponent far from the origin (> 1)")
    + _four("phi", "φ", 0.0, 1.0, _WHERE, "exponent near the origin (0, 1)")
    + [
        GainSpec("theta", "θ", 1.0, 2.0, "(16)", "exponent of the sine patch inside |x1| <= delta"),
        GainSpec("delta", "δ", 0.0, 1.0, "(16)", "half-width of the patched region around x1 = 0"),
        GainSpec("delta0", "δ0", 0.0, 1.0, "(25)", "linear zone of the fal filter"),
        GainSpec("v0", "v0", 0.0, _INF, "(22)", "constant rate of the adaptive gain"),
        GainSpec("vd", "v_d", 0.0, _INF, "(22)", "growth rate of the second adaptation layer"),
        GainSpec("eps0", "ε0", 0.0, _INF, "(22)", "dead zone of the second adaptation layer"),
        GainSpec("eta0", "η0", 0.0, 1.0, "(23)", "scaling of the filtered |chi| in epsilon"),
        GainSpec("eta1", "η1", 0.0, 1.0, "(23)", "margin of v over |chi|/eta0"),
        GainSpec("lam", "λ", 0.0, _INF, "(24)", "bandwidth of the fal filter"),
        GainSpec("mu", "μ", 0.0, 1.0, "(25)", "exponent of the fal filter"),
        # The classical SMC baseline (not in the paper); older preset files do not name these gains.
        GainSpec("smc_c", "c", 0.0, _INF, "s = e2 + c e1 (classical SMC)",
                 "on s = 0 the error decays as exp(-c t) whatever the matched disturbance; a larger c slides "
                 "faster but asks for a larger u and passes more velocity noise into u", default=2.0),
        GainSpec("smc_k", "K", 0.0, _INF, "-K sign(s) (classical SMC)",
                 "must exceed the largest |D| (|D - D̂| with the observer) to reach s = 0, within "
                 "|s(0)|/(K - |D|); a larger K reaches sooner but chatters harder (the commanded acceleration jumps by 2K)",
                 default=5.0),
        GainSpec("smc_eps", "ε", 0.0, _INF, "-K sat(s/ε) (boundary layer)",
                 "width of the layer where sign(s) becomes the slope s/ε: a wider layer removes the "
                 "chattering but only keeps |s| within about ε|D|/K, so the error is bounded, not zero",
                 default=0.05),
        # The super-twisting algorithm (Levant; not in the paper) on the classical surface. The
        # defaults meet Levant's k1 >= 1.5 sqrt(L), k2 >= 1.1 L for |D'| <= L = 7.85 (vdp-test2's
        # disturbance; docs/paper-notes.md, "Super-twisting").
        GainSpec("sta_k1", "k1", 0.0, _INF, "u = −k1 |s|^½ sign(s) + w (super-twisting)",
                 "weight of the continuous |s|^½ term: with k2 it must dominate D's derivative (Levant: "
                 "k1 >= 1.5 sqrt(L) for |D'| <= L); a larger k1 reaches sooner but passes more noise into u",
                 default=4.5),
        GainSpec("sta_k2", "k2", 0.0, _INF, "w' = −k2 sign(s) (super-twisting)",
                 "rate of the integral term w, which learns -D: it must exceed the largest |D'| (Levant: "
                 "k2 >= 1.1 L) or s leaves 0; a larger k2 tracks a faster D but makes w, and u, rougher",
                 default=9.0),
    ]
)
GAIN_NAMES: tuple[str, ...] = tuple(g.name for g in GAIN_SPECS)
#: Each gain's spec by name (the slider ranges, the tuner's search intervals).
GAIN_SPEC_BY_NAME: dict[str, GainSpec] = {g.name: g for g in GAIN_SPECS}
#: Gains every preset file must give (the others have a default).
REQUIRED_GAINS: tuple[str, ...] = tuple(g.name for g in GAIN_SPECS if g.default is None)

# The gains plug-in laws add (core/plugins.py's register_law), after the built-ins' rows. A name
# keeps its row for the life of the process, even unregistered: a plug-in law's compiled kernel
# reads its gains at fixed rows of G (core/plugin_laws.py).
_EXTRA_GAINS: dict[str, GainSpec] = {}
_EXTRA_ROWS: dict[str, int] = {}


def gain_specs() -> tuple[GainSpec, ...]:
    """Every gain registered now: the built-ins (:data:`GAIN_SPECS`), then the plug-in laws' own."""
    return GAIN_SPECS + tuple(_EXTRA_GAINS.values())


def gain_names() -> tuple[str, ...]:
    """The names of :func:`gain_specs`, in order."""
    return GAIN_NAMES + tuple(_EXTRA_GAINS)


def gain_spec(name: str) -> GainSpec | None:
    """The spec of the gain called ``name`` (a built-in or a registered plug-in gain), or None."""
    return GAIN_SPEC_BY_NAME.get(name) or _EXTRA_GAINS.get(name)


def gain_row(name: str) -> int:
    """The row of G (core/simulate.py's pack_gains) that holds gain ``name``."""
    if name in GAIN_SPEC_BY_NAME:
        return GAIN_NAMES.index(name)
    return len(GAIN_NAMES) + _EXTRA_ROWS[name]


def gain_rows() -> int:
    """How many rows G has: the built-ins and every plug-in gain this process registered."""
    return len(GAIN_NAMES) + len(_EXTRA_ROWS)


def register_gains(specs: Sequence[GainSpec]) -> None:
    """Add plug-in gains (each with a default: presets written before the plug-in do not name them)."""
    for g in specs:
        _EXTRA_GAINS[g.name] = g
        _EXTRA_ROWS.setdefault(g.name, len(_EXTRA_ROWS))


def unregister_gains(names: Sequence[str]) -> None:
    """Remove plug-in gains from the registry (their rows stay reserved)."""
    for n in names:
        _EXTRA_GAINS.pop(n, None)


@dataclass(frozen=True)
class Term:
    """One term of a signal: ``amp sin(2 pi f t + phase)``, ``amp cos(...)``, ``amp exp(-rate t)`` or ``amp``."""

    kind: Literal[TERM_KINDS]  # type: ignore[valid-type]
    amp: float
    freq_hz: NonNeg = 0.0
    phase: float = 0.0
    rate: float = 0.0


Signal = tuple[tuple[Term, ...], ...]  # one tuple of terms per channel


@dataclass(frozen=True)
class VdpParams:
    """Van der Pol circuit (50): ``x2' = -a x1 + b x2 (1 - x1^2) + u + d``."""

    a: Positive = 2.0
    b: Positive = 3.0


@dataclass(frozen=True)
class ArmParams:
    """Two-link manipulator (60), Section IV.B values. Masses kg, lengths m, inertias kg m^2, g m/s^2."""

    m1: Positive = 0.5
    m2: Positive = 1.5
    l1: Positive = 1.0
    l2: Positive = 0.8
    J1: Positive = 5.0
    J2: Positive = 5.0
    g: Positive = 9.8


@dataclass(frozen=True)
class LoadChange:
    """The paper's load change: the true m2 becomes ``m2`` for t >= ``t`` (the controller is not told)."""

    t: NonNeg = 2.0
    m2: Positive = 2.5


@dataclass(frozen=True)
class Plant:
    kind: str
    params: VdpParams | ArmParams
    nominal: VdpParams | ArmParams  # the model the controller and observer use
    load_change: LoadChange | None = None

    @property
    def channels(self) -> int:
        from .plant_types import plant_type  # noqa: PLC0415 - the registry is built on this model

        return plant_type(self.kind).channels


@dataclass(frozen=True)
class Run:
    label: str
    controller: str
    observer: bool
    x0: tuple[float, ...]  # (x1..., x2...): (x1, x2) for the circuit, (q1, q2, dq1, dq2) for the arm


@dataclass(frozen=True)
class Options:
    """Switches between the theory-consistent default and the printed paper, and simulation knobs."""

    lambda_form: Literal[LAMBDA_FORMS] = "ideal"  # type: ignore[valid-type]  # (18): exact e_dot, or a backward difference of the measured e
    reaching_as_printed: bool = False  # (53)/(55): beta2 sig(s)^phi2 instead of sig(s)^gamma2
    omega_dot_as_printed: bool = False  # (35)/(36): omega_dot already holds x2, multiplied by x2 again
    feedforward_as_printed: bool = False  # (63): F = f - dq_d instead of f - ddq_d
    coriolis_as_printed: bool = False  # (60): C(q, dq) as printed (not energy-consistent)
    gravity_as_printed: bool = False  # (60): G1 with cos(q2) as printed instead of cos(q1)
    bounds_as_printed: bool = False  # (6), (8), (42), (45), (47): the printed log term
    disturbance_input: Literal[DISTURBANCE_INPUTS] = "torque"  # type: ignore[valid-type]  # arm: d enters as a torque (60) or as an acceleration (1)
    noise_std: Annotated[float, Meta(ge=0, description="std of white noise on the measured velocity x2")] = 0.0
    seed: Annotated[int, Meta(ge=0, le=2**32 - 1)] = 0
    max_samples: Annotated[
        int, Meta(ge=2, le=MAX_SAMPLES, description="the trace keeps at most this many samples per run")] = 20_000


#: What the observer (18) and the adaptive law (22) are fed: the applied u or the command.
OBSERVER_INPUTS = ("applied", "commanded")


@dataclass(frozen=True)
class RealLoop:
    """What hardware adds to the paper's loop; every default is the paper (ideal actuator, exact
    sensors, the controller evaluated at every plant step dt).

    Per-channel limits are one number per channel (``None``: no limit). The actuator acts in the
    order input delay, first-order lag, rate limit, saturation, so the applied u never exceeds
    ``u_max`` and never moves faster than ``rate_max``.
    """

    ts: float | None = None  # controller sample time Ts in s, a multiple of dt; None: Ts = dt
    u_max: tuple[float, ...] | None = None  # |u_i| <= u_max_i (N m for the arm)
    rate_max: tuple[float, ...] | None = None  # |du_i/dt| <= rate_max_i (per s)
    tau_a: float = 0.0  # first-order actuator lag, s (0: none)
    delay: int = 0  # input delay in controller samples
    pos_noise_std: float = 0.0  # std of white noise on the measured positions (x1 / q)
    quantum: float = 0.0  # encoder resolution of the measured positions (0: none)
    vel_from_diff: bool = False  # velocities from finite differences of the measured positions
    observer_input: str = "applied"  # the observer and adaptive law see the applied u, or the command

    @property
    def actuator(self) -> bool:
        return self.u_max is not None or self.rate_max is not None or self.tau_a > 0.0

    @property
    def sensor(self) -> bool:
        return self.pos_noise_std > 0.0 or self.quantum > 0.0 or self.vel_from_diff

    def steps_per_sample(self, dt: float) -> int:
        """Ts / dt, the plant steps per controller sample."""
        return 1 if self.ts is None else int(round(self.ts / dt))


@dataclass(frozen=True)
class ObserverInit:
    """Initial states of the observer (18) and adaptive law (22)-(24); ``v`` None means eta1."""

    D_hat: float = 0.0
    v: NonNeg | None = None
    v1: NonNeg = 0.0
    chi: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """One validated scenario: a plant, the gains, the runs to compare, the signals and the timing.

    Made by the one validator (:func:`~ftsmc.core.scenario.scenario_from_dict`, behind every preset
    file, upload and ``--set``); change it with :func:`ftsmc.override`, not by hand.

    Attributes
    ----------
    name, title : str
        The preset's name and its one-line title.
    plant : Plant
        ``kind`` ("vdp", "arm" or a plug-in's: core/plant_types.py), the true ``params`` and the
        ``nominal`` ones the controller uses.
    gains : mapping of str to tuple of float
        The controller's gains (alpha1-4, beta1-2, psi1-2, ... of eqs. (11)-(19)), one value per channel.
    runs : tuple of Run
        What is compared: each a controller, the observer on or off, x0 and a label.
    dt, t_final : float
        The sampling step and the horizon (s).
    disturbance, desired : Signal
        D(t) and the desired trajectory x_d(t).

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1")
    >>> sc.plant.kind, sc.channels, sc.dt, sc.n_steps, [r.label for r in sc.runs]
    ('vdp', 1, 0.0001, 50000, ['NFNTSMC', 'FNTSMC', 'NTSMC'])
    >>> sc.gain("alpha1"), sc.gains["alpha4"]
    (2.0, (6.0,))
    """

    name: str
    title: str
    plant: Plant
    gains: Mapping[str, tuple[float, ...]]
    runs: tuple[Run, ...]
    dt: float
    t_final: float
    disturbance: Signal
    desired: Signal
    options: Options = field(default_factory=Options)
    init: ObserverInit = field(default_factory=ObserverInit)
    loop: RealLoop = field(default_factory=RealLoop)
    figures: tuple[int, ...] = ()
    description: str = ""
    notes: Mapping[str, str] = field(default_factory=dict)

    @property
    def channels(self) -> int:
        return self.plant.channels

    @property
    def n_steps(self) -> int:
        return int(round(self.t_final / self.dt))

    @property
    def ts(self) -> float:
        """The controller's sample time Ts (dt unless ``loop.ts`` says otherwise)."""
        return self.dt * self.loop.steps_per_sample(self.dt)

    def gain(self, name: str, channel: int = 0) -> float:
        return self.gains[name][channel]

    def to_dict(self) -> dict[str, Any]:
        """The preset file's mapping (:func:`ftsmc.core.scenario.scenario_to_dict`)."""
        from .scenario import scenario_to_dict  # noqa: PLC0415 - the file format is built on this model

        return scenario_to_dict(self)


def derived_label(controller: str, observer: bool) -> str:
    """The label of a run that names none: its law's (:func:`ftsmc.core.laws.label`), "-ADO" with
    the observer (18) ("NFNTSMC-ADO")."""
    return law_label(controller, observer)


def label_is_derived(run: Run) -> bool:
    """Whether ``run.label`` is the one its law gives (:func:`derived_label`, or that with the
    ``" (n)"`` of :func:`unique_labels`). Such a label follows the law when an override changes the
    controller or the observer; any other label was set by a person and stays. A preset file that
    writes the derived label (the paper presets' "NFNTSMC") reads the same as one that omits it."""
    base = derived_label(run.controller, run.observer)
    if run.label == base:
        return True
    head, sep, tail = run.label.rpartition(" (")
    return bool(sep) and head == base and tail.endswith(")") and tail[:-1].isascii() and tail[:-1].isdigit()


def unique_labels(labels: Sequence[str]) -> list[str]:
    """The labels with every repeat renamed ``"A (2)"``, ``"A (3)"``, ... to a name no other run
    has (so "A", "A", "A (2)" become "A", "A (3)", "A (2)"): a file keyed by label loses no run."""
    taken = set(labels)
    seen: set[str] = set()
    out = []
    for label in labels:
        if label in seen:
            n = 2
            while f"{label} ({n})" in taken:
                n += 1
            label = f"{label} ({n})"
            taken.add(label)
        seen.add(label)
        out.append(label)
    return out

