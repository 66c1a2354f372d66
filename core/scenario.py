"""The scenario schema: what a preset file holds, validated into frozen dataclasses.

A scenario is one plant, one set of gains, a disturbance, a desired trajectory and the runs to
compare (controller, observer on or off, initial state). ``scenario_from_dict`` validates a plain
mapping (a parsed preset file) and raises :class:`ScenarioError` with one message naming the key,
the value and the allowed range; ``Scenario.to_dict`` writes the same mapping back, so a saved
scenario loads to an equal one.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

#: Largest number of steps one run may take (t_final / dt); caps the work any request can ask for.
MAX_STEPS = 5_000_000
#: Largest preset file the loader reads, in bytes.
MAX_FILE_BYTES = 1_000_000
#: Most runs one scenario compares.
MAX_RUNS = 16

CONTROLLERS = ("nfntsmc", "fntsmc", "ntsmc", "smc", "smc_bl")
#: The classical baseline (not in the paper): linear surface s = e2 + c e1, equivalent control and
#: -K sign(s) ("smc") or its boundary layer -K sat(s/eps) ("smc_bl"). Theorem 2 does not cover them.
CLASSICAL_CONTROLLERS = ("smc", "smc_bl")
PLANTS = ("vdp", "arm")
LAMBDA_FORMS = ("ideal", "difference")
DISTURBANCE_INPUTS = ("torque", "acceleration")
TERM_KINDS = ("sin", "cos", "exp", "const")


class ScenarioError(ValueError):
    """A scenario that does not validate; the message names the key, the value and what is allowed."""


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
    ]
)
GAIN_NAMES: tuple[str, ...] = tuple(g.name for g in GAIN_SPECS)
_GAIN_SPEC = {g.name: g for g in GAIN_SPECS}
#: Gains every preset file must give (the others have a default).
REQUIRED_GAINS: tuple[str, ...] = tuple(g.name for g in GAIN_SPECS if g.default is None)


@dataclass(frozen=True)
class Term:
    """One term of a signal: ``amp sin(2 pi f t + phase)``, ``amp cos(...)``, ``amp exp(-rate t)`` or ``amp``."""

    kind: str
    amp: float
    freq_hz: float = 0.0
    phase: float = 0.0
    rate: float = 0.0


Signal = tuple[tuple[Term, ...], ...]  # one tuple of terms per channel


@dataclass(frozen=True)
class VdpParams:
    """Van der Pol circuit (50): ``x2' = -a x1 + b x2 (1 - x1^2) + u + d``."""

    a: float = 2.0
    b: float = 3.0


@dataclass(frozen=True)
class ArmParams:
    """Two-link manipulator (60), Section IV.B values. Masses kg, lengths m, inertias kg m^2, g m/s^2."""

    m1: float = 0.5
    m2: float = 1.5
    l1: float = 1.0
    l2: float = 0.8
    J1: float = 5.0
    J2: float = 5.0
    g: float = 9.8


@dataclass(frozen=True)
class LoadChange:
    """The paper's load change: the true m2 becomes ``m2`` for t >= ``t`` (the controller is not told)."""

    t: float = 2.0
    m2: float = 2.5


@dataclass(frozen=True)
class Plant:
    kind: str
    params: VdpParams | ArmParams
    nominal: VdpParams | ArmParams  # the model the controller and observer use
    load_change: LoadChange | None = None

    @property
    def channels(self) -> int:
        return 1 if self.kind == "vdp" else 2


@dataclass(frozen=True)
class Run:
    label: str
    controller: str
    observer: bool
    x0: tuple[float, ...]  # (x1..., x2...): (x1, x2) for the circuit, (q1, q2, dq1, dq2) for the arm


@dataclass(frozen=True)
class Options:
    """Switches between the theory-consistent default and the printed paper, and simulation knobs."""

    lambda_form: str = "ideal"  # (18): exact e_dot, or a backward difference of the measured e
    reaching_as_printed: bool = False  # (53)/(55): beta2 sig(s)^phi2 instead of sig(s)^gamma2
    omega_dot_as_printed: bool = False  # (35)/(36): omega_dot already holds x2, multiplied by x2 again
    feedforward_as_printed: bool = False  # (63): F = f - dq_d instead of f - ddq_d
    coriolis_as_printed: bool = False  # (60): C(q, dq) as printed (not energy-consistent)
    gravity_as_printed: bool = False  # (60): G1 with cos(q2) as printed instead of cos(q1)
    bounds_as_printed: bool = False  # (6), (8), (42), (45), (47): the printed log term
    disturbance_input: str = "torque"  # arm: d enters as a torque (60) or as an acceleration (1)
    noise_std: float = 0.0  # std of white noise on the measured velocity x2
    seed: int = 0
    max_samples: int = 20_000  # the trace keeps at most this many samples per run


#: Largest input delay, in controller samples (the delay line lives in the kernel's state).
MAX_DELAY = 1000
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
    v: float | None = None
    v1: float = 0.0
    chi: float = 0.0


@dataclass(frozen=True)
class Scenario:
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
        return scenario_to_dict(self)


# ---------------------------------------------------------------------------------------------
# Validation


def _fail(key: str, value: Any, allowed: str) -> ScenarioError:
    shown = _preview(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return ScenarioError(f"{key}: {shown} is not allowed; expected {allowed}")


def _preview(v: Any, budget: int = 64, depth: int = 4) -> str:
    """JSON-like text of ``v``, cut after about ``budget`` characters without ever serializing all of it
    (a list of a million items must cost what a short one does: the message shows 60 characters)."""
    if isinstance(v, (list, tuple)):
        if depth == 0:
            return "[...]"
        parts, used = [], 2
        for item in v[:8]:
            if used > budget:
                break
            parts.append(_preview(item, budget - used, depth - 1))
            used += len(parts[-1]) + 2
        more = ", ..." if len(parts) < len(v) else ""
        return "[" + ", ".join(parts) + more + "]"
    if isinstance(v, Mapping):
        if depth == 0:
            return "{...}"
        parts, used = [], 2
        for k, item in itertools.islice(v.items(), 8):
            if used > budget:
                break
            parts.append(f"{_preview(str(k), budget - used, 0)}: {_preview(item, budget - used, depth - 1)}")
            used += len(parts[-1]) + 2
        more = ", ..." if len(parts) < len(v) else ""
        return "{" + ", ".join(parts) + more + "}"
    if isinstance(v, str):
        return json.dumps(v[:budget + 1])
    try:
        return json.dumps(v)
    except (TypeError, ValueError):
        return repr(v)[:budget + 1]


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _fail(key, v, "a number")
    try:
        x = float(v)
    except OverflowError:
        raise _fail(key, v, "a finite number") from None
    if not math.isfinite(x):
        raise _fail(key, v, "a finite number")
    return x


def _positive(key: str, v: Any) -> float:
    x = _number(key, v)
    if x <= 0:
        raise _fail(key, v, f"{key.rsplit('.', 1)[-1]} > 0")
    return x


def _nonneg(key: str, v: Any) -> float:
    x = _number(key, v)
    if x < 0:
        raise _fail(key, v, f"{key.rsplit('.', 1)[-1]} >= 0")
    return x


def _string(key: str, v: Any, choices: tuple[str, ...] | None = None, max_len: int = 10_000) -> str:
    if not isinstance(v, str) or len(v) > max_len:
        raise _fail(key, v, f"a string of at most {max_len} characters")
    if choices is not None and v not in choices:
        raise _fail(key, v, "one of " + ", ".join(choices))
    return v


def _bool(key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise _fail(key, v, "true or false")
    return v


def _mapping(key: str, v: Any, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> Mapping[str, Any]:
    if not isinstance(v, Mapping):
        raise _fail(key, v, "an object")
    for k in v:
        if k not in allowed:
            shown = json.dumps(str(k))[1:-1][:40]  # escaped, so a key cannot break the one-line message
            raise ScenarioError(f"{key}.{shown}: unknown key; allowed keys: {', '.join(allowed)}")
    for k in required:
        if k not in v:
            raise ScenarioError(f"{key}.{k}: missing")
    return v


def _list(key: str, v: Any, max_len: int = 1000) -> list:
    if not isinstance(v, list) or len(v) > max_len:
        raise _fail(key, v, f"a list of at most {max_len} items")
    return v


def _dataclass_from(cls: type, key: str, v: Any, check: Any) -> Any:
    names = tuple(f.name for f in fields(cls))
    m = _mapping(key, v, names)
    return cls(**{k: check(f"{key}.{k}", m[k]) for k in m})


def _plant_params(kind: str, key: str, v: Any) -> VdpParams | ArmParams:
    cls = VdpParams if kind == "vdp" else ArmParams
    return _dataclass_from(cls, key, v, _positive)


def _plant(v: Any) -> Plant:
    m = _mapping("plant", v, ("kind", "params", "nominal", "load_change"), ("kind",))
    kind = _string("plant.kind", m["kind"], PLANTS)
    params = _plant_params(kind, "plant.params", m.get("params", {}))
    nominal = _plant_params(kind, "plant.nominal", m["nominal"]) if "nominal" in m else params
    load = None
    if m.get("load_change") is not None:
        if kind != "arm":
            raise _fail("plant.load_change", m["load_change"], "null: the load change applies to the arm only")
        lm = _mapping("plant.load_change", m["load_change"], ("t", "m2"))
        load = LoadChange(
            t=_nonneg("plant.load_change.t", lm.get("t", 2.0)),
            m2=_positive("plant.load_change.m2", lm.get("m2", 2.5)),
        )
    return Plant(kind=kind, params=params, nominal=nominal, load_change=load)


def _gains(v: Any, nc: int) -> dict[str, tuple[float, ...]]:
    m = _mapping("gains", v, GAIN_NAMES, REQUIRED_GAINS)
    out: dict[str, tuple[float, ...]] = {}
    for name in GAIN_NAMES:
        spec = _GAIN_SPEC[name]
        raw = m.get(name, spec.default)
        key = f"gains.{name}"
        if isinstance(raw, list):
            if len(raw) != nc:
                raise _fail(key, raw, f"one number or a list of {nc} (one per channel)")
            values = tuple(_number(f"{key}[{i}]", x) for i, x in enumerate(raw))
        else:
            values = (_number(key, raw),) * nc
        for i, x in enumerate(values):
            if not spec.contains(x):
                where = key if nc == 1 or not isinstance(raw, list) else f"{key}[{i}]"
                raise _fail(where, x, spec.allowed())
        out[name] = values
    return out


def _term(key: str, v: Any) -> Term:
    m = _mapping(key, v, ("kind", "amp", "freq_hz", "phase", "rate"), ("kind", "amp"))
    kind = _string(f"{key}.kind", m["kind"], TERM_KINDS)
    return Term(
        kind=kind,
        amp=_number(f"{key}.amp", m["amp"]),
        freq_hz=_nonneg(f"{key}.freq_hz", m.get("freq_hz", 0.0)),
        phase=_number(f"{key}.phase", m.get("phase", 0.0)),
        rate=_number(f"{key}.rate", m.get("rate", 0.0)),
    )


def _signal(key: str, v: Any, nc: int) -> Signal:
    if v is None:
        return tuple(() for _ in range(nc))
    chans = _list(key, v)
    if len(chans) != nc:
        raise _fail(key, v, f"a list of {nc} channel(s), each a list of terms")
    return tuple(
        tuple(_term(f"{key}[{c}][{k}]", t) for k, t in enumerate(_list(f"{key}[{c}]", ch, 32)))
        for c, ch in enumerate(chans)
    )


def _figure(key: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 99:
        raise _fail(key, v, "a figure number from 1 to 99")
    return v


def _run(key: str, v: Any, nc: int) -> Run:
    m = _mapping(key, v, ("label", "controller", "observer", "x0"), ("controller", "x0"))
    controller = _string(f"{key}.controller", m["controller"], CONTROLLERS)
    observer = _bool(f"{key}.observer", m.get("observer", False))
    x0 = _list(f"{key}.x0", m["x0"], 4)
    if len(x0) == nc and nc == 2:
        x0 = list(x0) + [0.0, 0.0]  # joint positions only: start at rest
    if len(x0) != 2 * nc:
        raise _fail(f"{key}.x0", m["x0"], f"{2 * nc} numbers (positions then velocities)")
    x0t = tuple(_number(f"{key}.x0[{i}]", x) for i, x in enumerate(x0))
    default_label = controller.upper().replace("_", "-") + ("-ADO" if observer else "")
    label = _string(f"{key}.label", m.get("label", default_label), max_len=80)
    return Run(label=label, controller=controller, observer=observer, x0=x0t)


def _options(v: Any) -> Options:
    names = tuple(f.name for f in fields(Options))
    m = _mapping("options", v, names)
    kw: dict[str, Any] = {}
    for k, raw in m.items():
        key = f"options.{k}"
        if k == "lambda_form":
            kw[k] = _string(key, raw, LAMBDA_FORMS)
        elif k == "disturbance_input":
            kw[k] = _string(key, raw, DISTURBANCE_INPUTS)
        elif k == "noise_std":
            kw[k] = _nonneg(key, raw)
        elif k in ("seed", "max_samples"):
            if isinstance(raw, bool) or not isinstance(raw, int):
                raise _fail(key, raw, "an integer")
            lo, hi = (0, 2**32 - 1) if k == "seed" else (2, 1_000_000)
            if not lo <= raw <= hi:
                raise _fail(key, raw, f"{lo} <= {k} <= {hi}")
            kw[k] = raw
        else:
            kw[k] = _bool(key, raw)
    return Options(**kw)


def _init(v: Any) -> ObserverInit:
    m = _mapping("init", v, ("D_hat", "v", "v1", "chi"))
    return ObserverInit(
        D_hat=_number("init.D_hat", m.get("D_hat", 0.0)),
        v=None if m.get("v") is None else _nonneg("init.v", m["v"]),
        v1=_nonneg("init.v1", m.get("v1", 0.0)),
        chi=_number("init.chi", m.get("chi", 0.0)),
    )


def _per_channel(key: str, v: Any, nc: int) -> tuple[float, ...] | None:
    if v is None:
        return None
    if isinstance(v, list):
        if len(v) != nc:
            raise _fail(key, v, f"one number or a list of {nc} (one per channel)")
        return tuple(_positive(f"{key}[{i}]", x) for i, x in enumerate(v))
    return (_positive(key, v),) * nc


def _real_loop(v: Any, nc: int, dt: float, t_final: float) -> RealLoop:
    names = tuple(f.name for f in fields(RealLoop))
    m = _mapping("loop", v, names)
    ts = None
    if m.get("ts") is not None:
        ts = _positive("loop.ts", m["ts"])
        n = ts / dt
        if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-6 * n:
            raise _fail("loop.ts", m["ts"], f"an integer multiple of dt ({dt:g} s)")
        if ts > t_final:
            raise _fail("loop.ts", m["ts"], f"ts <= t_final ({t_final:g})")
    n_ts = 1 if ts is None else int(round(ts / dt))
    delay = m.get("delay", 0)
    if isinstance(delay, bool) or not isinstance(delay, int):
        raise _fail("loop.delay", delay, "an integer number of controller samples")
    budget = min(MAX_DELAY, int(round(t_final / dt)) // n_ts)
    if not 0 <= delay <= budget:
        raise _fail("loop.delay", delay, f"0 <= delay <= {budget} samples (delay Ts <= t_final, at most {MAX_DELAY})")
    return RealLoop(
        ts=ts,
        u_max=_per_channel("loop.u_max", m.get("u_max"), nc),
        rate_max=_per_channel("loop.rate_max", m.get("rate_max"), nc),
        tau_a=_nonneg("loop.tau_a", m.get("tau_a", 0.0)),
        delay=delay,
        pos_noise_std=_nonneg("loop.pos_noise_std", m.get("pos_noise_std", 0.0)),
        quantum=_nonneg("loop.quantum", m.get("quantum", 0.0)),
        vel_from_diff=_bool("loop.vel_from_diff", m.get("vel_from_diff", False)),
        observer_input=_string("loop.observer_input", m.get("observer_input", "applied"), OBSERVER_INPUTS),
    )


#: Keys a preset file may hold at its top level.
TOP_KEYS = (
    "name", "title", "figures", "description", "plant", "gains", "disturbance", "desired",
    "runs", "dt", "t_final", "options", "init", "loop", "notes",
)


def scenario_from_dict(d: Any, *, max_steps: int = MAX_STEPS) -> Scenario:
    """Validate a parsed preset and build a :class:`Scenario`; raise :class:`ScenarioError` on the first problem."""
    m = _mapping("scenario", d, TOP_KEYS, ("plant", "gains", "runs", "dt", "t_final"))
    plant = _plant(m["plant"])
    nc = plant.channels
    dt = _positive("dt", m["dt"])
    t_final = _positive("t_final", m["t_final"])
    if dt > t_final:
        raise _fail("dt", m["dt"], f"dt <= t_final ({t_final:g})")
    steps = t_final / dt
    if steps > max_steps:
        raise ScenarioError(
            f"t_final/dt: {t_final:g}/{dt:g} = {steps:.0f} steps is over the budget; "
            f"expected at most {max_steps} steps per run"
        )
    runs = _list("runs", m["runs"], MAX_RUNS)
    if not runs:
        raise _fail("runs", m["runs"], "at least one run")
    figures = tuple(_figure(f"figures[{i}]", f) for i, f in enumerate(_list("figures", m.get("figures", []), 32)))
    notes_raw = m.get("notes", {})
    if not isinstance(notes_raw, Mapping):
        raise _fail("notes", notes_raw, "an object of strings")
    notes = {str(k): _string(f"notes.{json.dumps(str(k))[1:-1][:40]}", v) for k, v in notes_raw.items()}
    return Scenario(
        name=_string("name", m.get("name", "custom"), max_len=80),
        title=_string("title", m.get("title", ""), max_len=200),
        figures=figures,
        description=_string("description", m.get("description", "")),
        plant=plant,
        gains=_gains(m["gains"], nc),
        disturbance=_signal("disturbance", m.get("disturbance"), nc),
        desired=_signal("desired", m.get("desired"), nc),
        runs=tuple(_run(f"runs[{i}]", r, nc) for i, r in enumerate(runs)),
        dt=dt,
        t_final=t_final,
        options=_options(m.get("options", {})),
        init=_init(m.get("init", {})),
        loop=_real_loop(m.get("loop", {}), nc, dt, t_final),
        notes=notes,
    )


def _signal_to_list(sig: Signal) -> list:
    return [[{k: v for k, v in asdict(t).items() if v != 0.0 or k in ("kind", "amp")} for t in ch] for ch in sig]


def _gain_value(values: tuple[float, ...]) -> float | list[float]:
    return values[0] if len(set(values)) == 1 else list(values)


def _loop_to_dict(lp: RealLoop) -> dict[str, Any]:
    d = asdict(lp)
    for k in ("u_max", "rate_max"):
        if d[k] is not None:
            d[k] = _gain_value(d[k])
    return d


def scenario_to_dict(sc: Scenario) -> dict[str, Any]:
    """The JSON-ready mapping that :func:`scenario_from_dict` turns back into an equal scenario."""
    plant: dict[str, Any] = {"kind": sc.plant.kind, "params": asdict(sc.plant.params)}
    if sc.plant.nominal != sc.plant.params:
        plant["nominal"] = asdict(sc.plant.nominal)
    if sc.plant.load_change is not None:
        plant["load_change"] = asdict(sc.plant.load_change)
    init = asdict(sc.init)
    if init["v"] is None:
        del init["v"]
    return {
        "name": sc.name,
        "title": sc.title,
        "figures": list(sc.figures),
        "description": sc.description,
        "plant": plant,
        "gains": {k: _gain_value(sc.gains[k]) for k in GAIN_NAMES},
        "disturbance": _signal_to_list(sc.disturbance),
        "desired": _signal_to_list(sc.desired),
        "runs": [
            {"label": r.label, "controller": r.controller, "observer": r.observer, "x0": list(r.x0)}
            for r in sc.runs
        ],
        "dt": sc.dt,
        "t_final": sc.t_final,
        "options": asdict(sc.options),
        "init": init,
        "loop": _loop_to_dict(sc.loop),
        "notes": dict(sc.notes),
    }


def parse_scenario_json(text: str | bytes, *, max_steps: int = MAX_STEPS) -> Scenario:
    """Parse and validate preset JSON text; every failure is a :class:`ScenarioError`."""
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"file: {len(text)} bytes is too large; expected at most {MAX_FILE_BYTES} bytes")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"file: not UTF-8 text ({exc.reason} at byte {exc.start})") from None

    try:
        # NaN and Infinity parse to floats so that validation names the key they sit at.
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"file: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except RecursionError:
        raise ScenarioError("file: JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal with more digits than Python converts
        raise ScenarioError(f"file: not a usable JSON value ({exc})".split("\n")[0]) from None
    return scenario_from_dict(data, max_steps=max_steps)


def load_scenario(path: str | Path, *, max_steps: int = MAX_STEPS) -> Scenario:
    """Read and validate a preset file."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"{p}: {size} bytes is too large; expected at most {MAX_FILE_BYTES} bytes")
        raw = p.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        return parse_scenario_json(raw, max_steps=max_steps)
    except ScenarioError as exc:
        raise ScenarioError(f"{p.name}: {exc}") from None
