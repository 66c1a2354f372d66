"""The preset file: its format, its validation into the model, and reading and writing it.

A scenario (:class:`ftsmc.core.model.Scenario`) is one plant, one set of gains, a disturbance, a
desired trajectory and the runs to compare (controller, observer on or off, initial state).
``scenario_from_dict`` validates a plain mapping (a parsed preset file) and raises
:class:`ScenarioError` with one message naming the key, the value and the allowed range;
``Scenario.to_dict`` writes the same mapping back, so a saved scenario loads to an equal one.

The schema is declared once, as typed fields: the annotations of the model's dataclasses carry the
constraints (``NonNeg``, ``Literal[...]``, ``Annotated[int, Meta(ge=.., le=..)]``), and
:class:`ScenarioFile` declares the file shapes that differ from the dataclasses (the plant by its
``kind``, gains as one number or one per joint, runs with a default label). msgspec validates
against that declaration (:mod:`ftsmc.core.schema` turns its first error into our one-line
message) and publishes it as a JSON Schema (:func:`scenario_json_schema`, ``ftsmc schema``).

How to add a field
------------------
- An option, an observer initial state, a plant parameter or a signal term: add the field, with
  its type, constraint and default, to the dataclass in :mod:`ftsmc.core.model` (``Options``,
  ``ObserverInit``, ``VdpParams``/``ArmParams``, ``Term``), e.g.
  ``actuator_limit: Annotated[float, Meta(ge=0, description="|u| limit in N m; 0 is none")] = 0.0``.
  Validation, the error message, the JSON Schema and ``scenario_to_dict`` (``asdict``) follow.
  Give it a default that reproduces today's behaviour, so every preset stays valid and equal.
- A choice among names (a lambda form, ...): add it to the model's tuple (a controller: a :class:`~ftsmc.core.laws.Law`
  in core/laws.py, which ``CONTROLLERS`` lists);
  the ``Literal[...]`` annotation reads the tuple.
- A new top-level key or a new nested object: add it to :class:`ScenarioFile` (file shape) and to
  :class:`~ftsmc.core.model.Scenario` (the dataclass), build it in :func:`scenario_from_dict` and write it back in
  :func:`scenario_to_dict`. A check across fields (e.g. per-channel lengths) goes in
  :func:`scenario_from_dict` and raises with :func:`_fail`.
- ``tests/core/test_scenario.py`` round-trips every preset and ``tests/core/test_schema.py`` checks the
  JSON Schema against the files.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, replace
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import msgspec
from msgspec import Meta

from .files import read_limited
from .laws import find as find_law
from .laws import law_names
from .model import (
    CONTROLLERS,
    GAIN_NAMES,
    GAIN_SPECS,
    MAX_DELAY,
    MAX_RUNS,
    MAX_STEPS,
    MAX_TOTAL_SAMPLES,
    OBSERVER_INPUTS,
    GainSpec,
    LoadChange,
    ObserverInit,
    Options,
    Plant,
    Positive,
    RealLoop,
    Run,
    Scenario,
    Signal,
    Term,
    derived_label,
    gain_names,
    gain_specs,
    unique_labels,
)
from .plant_types import PLANTS, PlantType
from .schema import (
    SchemaError,
    convert,
    fail,
    first_non_finite,
    invalid_text_error,
    json_schema,
    loads_strict,
    struct_of,
    to_dataclass,
)

#: Largest preset file the loader reads, in bytes.
MAX_FILE_BYTES = 1_000_000


def exact_count(x: float) -> str:
    """A count for a budget message, never rounded: integers in full with thousands separators
    (2,000,000,001), other floats as their shortest exact repr (5,000,000.4), so that the excess
    over a limit is always visible; from 1e15 on, six significant digits (1e+304)."""
    if abs(x) >= 1e15:
        # Far beyond every budget (at most 2e9): the excess shows at any precision, and 300 digits of
        # round(1e300 / dt) would only bury it.
        return f"{float(x):.6g}"
    if isinstance(x, float) and x.is_integer():
        x = int(x)
    return f"{x:,}"


def over_budget(asked: float, limit: float) -> str:
    """``"2,000,000,001 > 2,000,000,000 (1 over the budget)"``: what was asked, the limit and the
    excess, none of them rounded to where the difference disappears."""
    excess = asked - limit
    if isinstance(excess, float) and not excess.is_integer():
        excess = float(f"{excess:.6g}")  # 0.1, not the float subtraction's 0.09999999962747097
    return f"{exact_count(asked)} > {exact_count(limit)} ({exact_count(excess)} over the budget)"


class ScenarioError(ValueError):
    """A scenario that does not validate; the message names the key, the value and what is allowed.

    One line, meant for people: the CLI prints it as ``ftsmc: error: ...`` (exit 2) and the
    dashboard shows it; a ``ValueError``, so code that catches those catches it too.

    Examples
    --------
    >>> import ftsmc
    >>> try:
    ...     ftsmc.load("vdp-test1", psi1=0.5)
    ... except ftsmc.ScenarioError as exc:
    ...     print(exc)
    gains.psi1: 0.5 is not allowed; expected psi1 > 1
    """


# ---------------------------------------------------------------------------------------------
# The preset file: the leaf dataclasses of the model are read as they are (their annotations carry
# the constraints); plant, gains and runs have a file shape of their own, declared here.

_TermFile = struct_of(Term)
_OptionsFile = struct_of(Options)
_InitFile = struct_of(ObserverInit)
_LoadChangeFile = struct_of(LoadChange)
_PLANT_FILES: dict[tuple[str, int], type] = {}


def plant_file(t: PlantType) -> type:
    """The file shape of one registered plant (core/plant_types.py): ``{"kind": ..., "params": ...,
    "nominal": ..., "load_change": ...}``, tagged by its kind; ``nominal`` (the controller's model)
    defaults to ``params``."""
    key = (t.kind, id(t))
    got = _PLANT_FILES.get(key)
    if got is not None:
        return got
    params = struct_of(t.params_class)
    if t.load_param is not None:
        load: Any = (_LoadChangeFile | None, None)
    else:
        load = (Annotated[None, Meta(extra={"expected": f"null: the load change applies to the arm only, not the {t.kind}"
                                            if t.kind != "vdp" else "null: the load change applies to the arm only"})],
                None)
    name = "".join(part.capitalize() for part in t.kind.split("_")) + "PlantFile"
    st = msgspec.defstruct(
        name,
        [("params", params, msgspec.field(default_factory=params)), ("nominal", params | None, None),
         ("load_change", *load)],  # type: ignore[list-item]
        tag=t.kind, tag_field="kind", forbid_unknown_fields=True, frozen=True, kw_only=True, module=__name__,
    )
    st.__doc__ = f"{t.label} {t.equation}; ``nominal`` (the controller's model) defaults to ``params``."
    _PLANT_FILES[key] = st
    return st


def _gain_type(g: GainSpec) -> Any:
    bounds = {"gt": g.lo} | ({} if math.isinf(g.hi) else {"lt": g.hi})
    one = Annotated[float, Meta(**bounds, description=f"{g.symbol} {g.equation}: {g.meaning}")]
    # the list's length (one per channel) depends on the plant: checked in scenario_from_dict
    return Annotated[one | list[one], Meta(description=f"{g.symbol} {g.equation}: one value, or one per joint")]


def _gains_struct(specs: tuple[GainSpec, ...]) -> type:
    return msgspec.defstruct(
        "Gains",
        [(g.name, _gain_type(g)) if g.default is None else (g.name, _gain_type(g), g.default) for g in specs],
        forbid_unknown_fields=True, frozen=True, kw_only=True, module=__name__,
    )


_GainsFile = _gains_struct(GAIN_SPECS)


class RunFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """One run: a controller, the observer on or off, an initial state (positions then velocities)."""

    label: Annotated[str, Meta(max_length=80)] | None = None
    controller: Literal[CONTROLLERS]  # type: ignore[valid-type]
    observer: bool = False
    x0: Annotated[list[float], Meta(max_length=4, description="positions then velocities; the arm also takes q only")]


_SignalFile = (
    Annotated[
        list[Annotated[list[_TermFile], Meta(max_length=32)]],  # type: ignore[valid-type]
        Meta(max_length=1000, description="one list of terms per channel"),
    ]
    | None
)


_Limit = Annotated[
    Positive | Annotated[list[Positive], Meta(max_length=2)],
    Meta(description="one limit for every channel, or one per joint; null: none"),
] | None


class RealLoopFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """The real loop (:class:`RealLoop`): actuator, controller sample time, sensors. Defaults: the paper."""

    ts: Annotated[float, Meta(gt=0, description="controller sample time Ts in s, a multiple of dt")] | None = None
    u_max: _Limit = None
    rate_max: _Limit = None
    tau_a: Annotated[float, Meta(ge=0, description="first-order actuator lag in s; 0: none")] = 0.0
    delay: Annotated[int, Meta(ge=0, le=MAX_DELAY, description="input delay in controller samples")] = 0
    pos_noise_std: Annotated[float, Meta(ge=0, description="std of white noise on the measured positions")] = 0.0
    quantum: Annotated[float, Meta(ge=0, description="encoder resolution of the measured positions; 0: none")] = 0.0
    vel_from_diff: bool = False
    observer_input: Literal[OBSERVER_INPUTS] = "applied"  # type: ignore[valid-type]


class ScenarioFile(msgspec.Struct, forbid_unknown_fields=True, frozen=True, kw_only=True):
    """A preset file: one plant, one set of gains, the signals and the runs to compare."""

    schema: Annotated[str, Meta(max_length=1000, description="the JSON Schema an editor checks this file with")] = (
        msgspec.field(default="", name="$schema"))
    name: Annotated[str, Meta(max_length=80)] = "custom"
    title: Annotated[str, Meta(max_length=200)] = ""
    figures: Annotated[
        list[Annotated[int, Meta(ge=1, le=99, extra={"expected": "a figure number from 1 to 99"})]],
        Meta(max_length=32, description="the paper's figures this preset reproduces"),
    ] = []
    description: Annotated[str, Meta(max_length=10_000)] = ""
    plant: plant_file(PLANTS["vdp"]) | plant_file(PLANTS["arm"])  # type: ignore[valid-type]
    gains: _GainsFile  # type: ignore[valid-type]
    disturbance: _SignalFile = None
    desired: _SignalFile = None
    runs: Annotated[list[RunFile], Meta(min_length=1, max_length=MAX_RUNS)]
    dt: Annotated[float, Meta(gt=0, description="integration step h in s (also the controller's step unless loop.ts)")]
    t_final: Annotated[float, Meta(gt=0, description="simulated time in s")]
    options: _OptionsFile = msgspec.field(default_factory=_OptionsFile)  # type: ignore[valid-type]
    init: _InitFile = msgspec.field(default_factory=_InitFile)  # type: ignore[valid-type]
    loop: RealLoopFile = msgspec.field(default_factory=RealLoopFile)
    notes: dict[str, Annotated[str, Meta(max_length=10_000)]] = {}


#: Keys a preset file may hold at its top level.
TOP_KEYS: tuple[str, ...] = ScenarioFile.__struct_encode_fields__[1:]  # not "$schema": nothing to override


_SCENARIO_FILES: dict[tuple[tuple[int, ...], tuple[str, ...], tuple[int, ...]], type] = {}


def scenario_file() -> type:
    """:class:`ScenarioFile` with ``plant`` one of every plant registered now (the built-ins and the
    plug-ins: core/plugins.py), ``runs[].controller`` one of every law and ``gains`` every gain
    registered now, so an unregistered kind or law is refused with the registered ones named."""
    names = law_names()
    key = (tuple(id(t) for t in PLANTS.values()), names, tuple(id(g) for g in gain_specs()))
    got = _SCENARIO_FILES.get(key)
    if got is None:
        if tuple(PLANTS) == ("vdp", "arm") and names == CONTROLLERS and gain_specs() == GAIN_SPECS:
            got = ScenarioFile
        else:
            union = Union[tuple(plant_file(t) for t in PLANTS.values())]  # type: ignore[valid-type]  # noqa: UP007 - built at run time
            run = msgspec.defstruct("RunFile", [("controller", Literal[names])], bases=(RunFile,),
                                    forbid_unknown_fields=True, frozen=True, kw_only=True, module=__name__)
            run.__doc__ = RunFile.__doc__
            runs = Annotated[list[run], Meta(min_length=1, max_length=MAX_RUNS)]  # type: ignore[valid-type]
            got = msgspec.defstruct("ScenarioFile", [("plant", union), ("gains", _gains_struct(gain_specs())),
                                                     ("runs", runs)], bases=(ScenarioFile,),
                                    forbid_unknown_fields=True, frozen=True, kw_only=True, module=__name__)
            got.__doc__ = ScenarioFile.__doc__
        _SCENARIO_FILES[key] = got
    return got


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a preset file (what ``ftsmc schema`` prints), from the same declaration,
    with every plant registered now."""
    return json_schema(scenario_file(), title="ftsmc preset")


def _fail(key: str, value: Any, allowed: str) -> ScenarioError:
    return ScenarioError(str(fail(key, value, allowed)))


def _plant(f: Any) -> Plant:
    params = to_dataclass(f.params)
    nominal = params if f.nominal is None else to_dataclass(f.nominal)
    load = None if f.load_change is None else to_dataclass(f.load_change)
    return Plant(kind=type(f).__struct_config__.tag, params=params, nominal=nominal, load_change=load)



def _gains(f: Any, nc: int, given: Mapping[str, Any]) -> dict[str, tuple[float, ...]]:
    out: dict[str, tuple[float, ...]] = {}
    for name in gain_names():
        raw = getattr(f, name)
        if isinstance(raw, list):
            if len(raw) != nc:
                raise _fail(f"gains.{name}", given.get(name, raw), f"one number or a list of {nc} (one per channel)")
            out[name] = tuple(float(x) for x in raw)
        else:
            out[name] = (float(raw),) * nc
    return out


def _signal(key: str, f: Any, nc: int) -> Signal:
    if f is None:
        return tuple(() for _ in range(nc))
    if len(f) != nc:
        raise _fail(key, msgspec.to_builtins(f), f"a list of {nc} channel(s), each a list of terms")
    return tuple(tuple(to_dataclass(t) for t in ch) for ch in f)


def _run(key: str, f: Any, nc: int) -> Run:
    x0 = list(f.x0)
    if len(x0) == nc and nc == 2:
        x0 += [0.0, 0.0]  # joint positions only: start at rest
    if len(x0) != 2 * nc:
        raise _fail(f"{key}.x0", f.x0, f"{2 * nc} numbers (positions then velocities)")
    label = f.label if f.label is not None else derived_label(f.controller, f.observer)
    return Run(label=label, controller=f.controller, observer=f.observer, x0=tuple(float(x) for x in x0))


def _check_bounds_computable(gains: Mapping[str, tuple[float, ...]], nc: int) -> None:
    """Every gain in its open range can still be too small or too large for the bounds (42)-(47):
    alpha2 = 5e-324 makes alpha2 (psi2 - 1) zero. Refuse gains for which any Lemma's bound (every
    controller, printed and derived log term) is not a finite number."""
    from .bounds import lemma1_bound, lemma2_bound, lemma3_bound

    for c in range(nc):
        for i in ("1", "2"):
            a, b, psi, phi = (gains[f"{k}{i}"][c] for k in ("alpha", "beta", "psi", "phi"))
            values = []
            try:
                values.append(lemma1_bound(a, b, psi, phi))
                for fn in (lemma2_bound, lemma3_bound):
                    values += [fn(a, b, psi, phi, as_printed=False), fn(a, b, psi, phi, as_printed=True)]
            except (ZeroDivisionError, OverflowError, ValueError):
                values.append(math.inf)
            if not all(math.isfinite(v) for v in values):
                where = "" if nc == 1 else f" (joint {c + 1})"
                raise ScenarioError(
                    f"gains{where}: alpha{i}={a:g}, beta{i}={b:g}, psi{i}={psi:g}, phi{i}={phi:g} give a Theorem 2 "
                    f"bound that is not a finite number (a product such as alpha{i} (psi{i} - 1) under- or "
                    "overflows); expected gains nearer 1"
                )


def _per_channel(key: str, raw: Any, nc: int) -> tuple[float, ...] | None:
    if raw is None:
        return None
    if isinstance(raw, list):
        if len(raw) != nc:
            raise _fail(key, raw, f"one number or a list of {nc} (one per channel)")
        return tuple(float(x) for x in raw)
    return (float(raw),) * nc


def _real_loop(f: Any, nc: int, dt: float, t_final: float) -> RealLoop:
    """The checks across fields: Ts a multiple of dt, the delay within the run, one limit per channel."""
    n_ts = 1
    if f.ts is not None:
        if f.ts > t_final:  # first: a huge ts would overflow the multiple's check
            raise _fail("loop.ts", f.ts, f"ts <= t_final ({t_final:g})")
        n = f.ts / dt
        if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-6 * n:
            raise _fail("loop.ts", f.ts, f"an integer multiple of dt ({dt:g} s)")
        n_ts = int(round(n))
    budget = min(MAX_DELAY, int(round(t_final / dt)) // n_ts)
    if f.delay > budget:
        raise _fail("loop.delay", f.delay, f"0 <= delay <= {budget} samples (delay Ts <= t_final, at most {MAX_DELAY})")
    return RealLoop(
        ts=None if f.ts is None else float(f.ts),
        u_max=_per_channel("loop.u_max", f.u_max, nc),
        rate_max=_per_channel("loop.rate_max", f.rate_max, nc),
        tau_a=float(f.tau_a), delay=f.delay, pos_noise_std=float(f.pos_noise_std), quantum=float(f.quantum),
        vel_from_diff=f.vel_from_diff, observer_input=f.observer_input,
    )


def scenario_from_dict(d: Any, *, max_steps: int = MAX_STEPS) -> Scenario:
    """Validate a parsed preset and build a :class:`Scenario`; raise :class:`ScenarioError` on the first problem.

    Parameters
    ----------
    d : object
        A preset file's JSON as Python data (``Scenario.to_dict()`` gives one back).
    max_steps : int, optional
        The most integration steps a run may take (t_final / dt).

    Returns
    -------
    Scenario
        Validated: every gain inside its constraint, every field of the right type and finite.

    Raises
    ------
    ScenarioError
        The first problem, naming the key, the value and what is allowed.

    Examples
    --------
    >>> import ftsmc
    >>> d = ftsmc.load("vdp-test1").to_dict()
    >>> ftsmc.scenario_from_dict(d) == ftsmc.load("vdp-test1")
    True
    >>> d["gains"]["psi1"] = 0.5
    >>> ftsmc.scenario_from_dict(d)
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: gains.psi1: 0.5 is not allowed; expected psi1 > 1
    """
    try:
        # First: msgspec raises UnicodeEncodeError, not a validation error, on a lone surrogate.
        bad_text = invalid_text_error(d)
        if bad_text is not None:
            raise bad_text
        f = convert(d, scenario_file())
        bad = first_non_finite(d)  # msgspec takes NaN and infinity as floats
        if bad is not None:
            raise fail(bad[0], bad[1], "a finite number")
    except SchemaError as exc:
        text = str(exc)
        if text.startswith("plant.kind:"):  # a plug-in's kind is known once its file is loaded
            text += " (a plug-in plant registers first: --plugin FILE, docs/plugins.md)"
        elif text.startswith("runs[") and ".controller:" in text.split(" ")[0]:
            text += " (a plug-in law registers first: --plugin FILE, docs/plugins.md)"
        elif text.startswith("gains.") and "unknown" in text:
            text += " (a plug-in law's gain is known once its file is loaded: --plugin FILE)"
        raise ScenarioError(text) from None
    plant = _plant(f.plant)
    nc = plant.channels
    if f.dt > f.t_final:
        raise _fail("dt", f.dt, f"dt <= t_final ({f.t_final:g})")
    steps = f.t_final / f.dt
    # the steps a run takes (Scenario.n_steps): 2.43/4.86e-07 is 5,000,000.000000001 in floats, not one too many
    n_steps = round(steps) if math.isfinite(steps) else math.inf
    if n_steps > max_steps:
        raise ScenarioError(
            f"t_final/dt: too many steps for one run: {f.t_final!r}/{f.dt!r} = {over_budget(n_steps, max_steps)}; "
            "a larger dt or a shorter t_final"
        )
    gains = _gains(f.gains, nc, d["gains"])
    _check_bounds_computable(gains, nc)
    runs = [_run(f"runs[{i}]", r, nc) for i, r in enumerate(f.runs)]
    labels = unique_labels([r.label for r in runs])
    runs = [r if r.label == lab else replace(r, label=lab) for r, lab in zip(runs, labels)]
    options = to_dataclass(f.options)
    samples = min(options.max_samples, int(round(steps)) + 1) * len(runs)
    if samples > MAX_TOTAL_SAMPLES:
        raise ScenarioError(
            f"options.max_samples: too many samples kept over all runs: {exact_count(options.max_samples)} "
            f"samples x {len(runs)} runs = {over_budget(samples, MAX_TOTAL_SAMPLES)}; fewer samples or runs"
        )
    return Scenario(
        name=f.name,
        title=f.title,
        figures=tuple(f.figures),
        description=f.description,
        plant=plant,
        gains=gains,
        disturbance=_signal("disturbance", f.disturbance, nc),
        desired=_signal("desired", f.desired, nc),
        runs=tuple(runs),
        dt=float(f.dt),
        t_final=float(f.t_final),
        options=options,
        init=to_dataclass(f.init),
        loop=_real_loop(f.loop, nc, float(f.dt), float(f.t_final)),
        notes=dict(f.notes),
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


def _gains_to_dict(sc: Scenario) -> dict[str, Any]:
    """The built-in gains, and a plug-in law's own where a run uses the law or the value is not its
    default (so that a preset written with a plug-in loaded and not using it loads without it)."""
    used = {g for r in sc.runs if (x := find_law(r.controller)) is not None and not x.builtin for g in x.gains}
    out = {k: _gain_value(sc.gains[k]) for k in GAIN_NAMES}
    for spec in gain_specs()[len(GAIN_NAMES):]:
        v = sc.gains.get(spec.name)
        if v is not None and (spec.name in used or any(x != spec.default for x in v)):
            out[spec.name] = _gain_value(v)
    return out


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
        "gains": _gains_to_dict(sc),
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
    """Parse and validate preset JSON text; every failure is a :class:`ScenarioError`.

    Parameters
    ----------
    text : str or bytes
        A preset file's contents (bytes must be UTF-8), at most :data:`MAX_FILE_BYTES`.
    max_steps : int, optional
        As for :func:`scenario_from_dict`.

    Returns
    -------
    Scenario
        As :func:`scenario_from_dict` builds it.

    Raises
    ------
    ScenarioError
        Too large, not UTF-8, not JSON, or not a valid scenario.

    Examples
    --------
    >>> import json, ftsmc
    >>> text = json.dumps(ftsmc.load("arm-test1").to_dict())
    >>> ftsmc.parse_scenario_json(text).channels
    2
    >>> ftsmc.parse_scenario_json("[]")
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: scenario: [] is not allowed; expected an object
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(f"file: {len(text)} bytes is too large; expected at most {MAX_FILE_BYTES} bytes")
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"file: not UTF-8 text ({exc.reason} at byte {exc.start})") from None

    try:
        # NaN and Infinity parse to floats so that validation names the key they sit at.
        data = loads_strict(text)
    except SchemaError as exc:  # a key given twice
        raise ScenarioError(str(exc)) from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"file: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except RecursionError:
        raise ScenarioError("file: JSON nested too deeply") from None
    except ValueError as exc:  # e.g. an integer literal with more digits than Python converts
        raise ScenarioError(f"file: not a usable JSON value ({exc})".split("\n")[0]) from None
    return scenario_from_dict(data, max_steps=max_steps)


def load_scenario(path: str | Path, *, max_steps: int = MAX_STEPS) -> Scenario:
    """Read and validate a preset file.

    A notebook loads with :func:`ftsmc.load` (a name, a file or a scenario, with overrides); this
    is the exact loader for code that takes a path and nothing else.

    Parameters
    ----------
    path : str or Path
        A regular file of at most :data:`MAX_FILE_BYTES` (a FIFO or a device is refused at once).
    max_steps : int, optional
        As for :func:`scenario_from_dict`.

    Returns
    -------
    Scenario
        As :func:`parse_scenario_json` builds it.

    Raises
    ------
    ScenarioError
        Unreadable, not a regular file, too large, or not a valid scenario.

    Examples
    --------
    >>> from ftsmc.core import load_scenario
    >>> load_scenario("/no/such/preset.json")
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: /no/such/preset.json: cannot read (No such file or directory)
    """
    p = Path(path)
    try:
        raw = read_limited(p, MAX_FILE_BYTES)
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot read ({exc.strerror})") from None
    except ValueError:  # a NUL in the name (the API can pass one): no file has such a name
        raise ScenarioError(f"{str(p)!r}: a file name with a NUL character; expected a preset file") from None
    if raw is None:
        raise ScenarioError(f"{p}: not a regular file (a FIFO, device or directory); expected a preset file")
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{p}: more than {MAX_FILE_BYTES} bytes is too large; expected at most {MAX_FILE_BYTES} bytes")
    try:
        return parse_scenario_json(raw, max_steps=max_steps)
    except ScenarioError as exc:
        raise ScenarioError(f"{p.name}: {exc}") from None
