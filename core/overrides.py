"""``NAME=VALUE`` overrides of a scenario, validated by the same rules as a preset file.

An override edits the scenario's preset mapping (:func:`ftsmc.core.scenario.scenario_to_dict`) and the
result goes through :func:`ftsmc.core.scenario.scenario_from_dict`, so a bad value fails with the same
one-line :class:`~ftsmc.core.scenario.ScenarioError` a bad preset file gives. Names (see
:data:`OVERRIDE_HELP`):

* a gain by the paper's symbol in ASCII: ``alpha1`` .. ``alpha4``, ``beta1`` .. ``beta4``,
  ``psi1`` .. ``psi4``, ``phi1`` .. ``phi4``, ``theta``, ``delta``, ``delta0``, ``v0``, ``vd``,
  ``eps0``, ``eta0``, ``eta1``, ``lam``, ``mu``, and the classical baseline's ``smc_c``,
  ``smc_k``, ``smc_eps``, the super-twisting law's ``sta_k1``, ``sta_k2``; a comma list gives one value per joint, and
  ``alpha4[1]`` sets one joint's value (0-based, like ``runs[0]``) and keeps the other's;
* ``x0``, ``controller``, ``observer``: the same value for every run; a run's label that was
  derived from its law (:func:`~ftsmc.core.model.label_is_derived`: "NFNTSMC", "NFNTSMC-ADO
  (2)") is derived again from the new law (``controller=smc`` gives "SMC"), a label a person set
  (in the file, or ``runs[0].label=...``) stays;
* ``disturbance.amp`` / ``.freq_hz`` / ``.phase`` / ``.rate`` set that field of every term,
  ``disturbance.scale`` multiplies every amplitude (a comma list: one per joint), and
  ``disturbance=none`` removes the disturbance; the same for ``desired``;
* any dotted path into the preset mapping: ``dt``, ``t_final``, ``options.noise_std``,
  ``plant.params.m2``, ``plant.load_change.t``, ``init.v``, ``runs[1].x0``,
  ``disturbance[0][1].amp``, ...

``plant.params.*`` changes the simulated plant only: the controller and the observer keep their
model ``plant.nominal``, so the change acts as the model uncertainty the observer (18) estimates.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Sequence
from typing import Any

from . import laws
from .model import GAIN_NAMES, Scenario, gain_names, label_is_derived
from .names import split_joint
from .names import tokens as name_tokens
from .scenario import TOP_KEYS, ScenarioError, scenario_from_dict, scenario_to_dict
from .schema import SchemaError, loads_strict

#: Names that set one field of every run.
RUN_FIELDS = ("x0", "controller", "observer")
#: Fields of a signal term that ``disturbance.FIELD`` / ``desired.FIELD`` set on every term.
TERM_FIELDS = ("amp", "freq_hz", "phase", "rate")
SIGNALS = ("disturbance", "desired")

_HELP = """\
NAME=VALUE overrides (repeatable; applied in order, then validated like a preset file):
  gains        alpha1..alpha4 beta1..beta4 psi1..psi4 phi1..phi4 theta delta delta0
               v0 vd eps0 eta0 eta1 lam mu   (a comma list gives one value per joint:
               alpha4=7,1; one joint, 0-based: alpha4[1]=2)
               classical SMC baseline: smc_c smc_k smc_eps   super-twisting: sta_k1 sta_k2
  every run    x0=2,-1 (positions then velocities; the arm also takes q only: x0=2,1)
               controller=<LAWS>   observer=true|false
  one run      runs[0].x0=5,-2   runs[1].label=slow   runs[2].observer=true
  timing       dt=1e-4   t_final=5   (same as --dt / --t-final)
  options      options.noise_std=0.01 options.seed=3 options.max_samples=5000
               options.reaching_as_printed=true options.lambda_form=difference
               options.bounds_as_printed=true options.disturbance_input=acceleration
               (also omega_dot_as_printed, feedforward_as_printed, coriolis_as_printed,
               gravity_as_printed)
  plant        plant.params.m2=2 (the simulated plant only; the controller keeps its
               model: add plant.nominal.m2=2 to change both)   plant.params.b=2.5
               plant.load_change.t=3 plant.load_change.m2=3 plant.load_change=none
  disturbance  disturbance.amp=5,2 (every term's amplitude, per joint)
               disturbance.scale=0.5   disturbance.freq_hz=1   disturbance=none
               disturbance[0][1].amp=1 (one term)   desired.* works the same way
               disturbance='[[{"kind": "sin", "amp": 1, "freq_hz": 0.5}]]' (JSON)
  observer     init.D_hat=0 init.v=1 init.v1=0 init.chi=0
  real loop    loop.u_max=60,30 (|u| limit per joint)  loop.rate_max=5000  loop.tau_a=0.005
               loop.ts=0.001 (controller sample time, a multiple of dt)  loop.delay=2 (samples)
               loop.pos_noise_std=1e-4  loop.quantum=0.0015 (encoder step)
               loop.vel_from_diff=true  loop.observer_input=commanded (shows the windup)
VALUE is a number, true/false, none, a comma list of numbers, text, or JSON ([...] / {...})."""


def override_help() -> str:
    """The ``NAME=VALUE`` help text; its list of controllers is the registry's (core/laws.py)."""
    return _HELP.replace("<LAWS>", "|".join(laws.law_names()))


#: The help text the CLI prints (:func:`override_help` at import).
OVERRIDE_HELP = override_help()

def parse_assignment(text: str) -> tuple[str, str]:
    """Split ``NAME=VALUE``; raise :class:`ScenarioError` if there is no name or no value."""
    name, sep, raw = text.partition("=")
    name, raw = name.strip(), raw.strip()
    if not sep or not name or not raw:
        raise ScenarioError(f"--set {text!r}: expected NAME=VALUE, e.g. alpha1=2 or x0=2,-1")
    return name, raw


def parse_value(raw: str, name: str = "value") -> Any:
    """Turn the text of a VALUE into JSON-like data: number, bool, None, list, str or parsed JSON.

    ``name`` is only used in the error message of malformed JSON.
    """
    text = raw.strip()
    if text[:1] in "[{":
        try:
            return loads_strict(text, key=name)
        except SchemaError as exc:  # a key given twice
            raise ScenarioError(str(exc)) from None
        except json.JSONDecodeError as exc:
            raise ScenarioError(f"{name}: {raw!r} is not valid JSON ({exc.msg} at column {exc.colno})") from None
        except RecursionError:
            raise ScenarioError(f"{name}: JSON nested too deeply") from None
        except ValueError as exc:  # e.g. an integer literal with more digits than Python converts
            raise ScenarioError(f"{name}: not a usable JSON value ({exc})".split("\n")[0]) from None
    if "," in text:
        return [_scalar(part) for part in text.split(",")]
    return _scalar(text)


def _scalar(text: str) -> Any:
    t = text.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if low in ("none", "null"):
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def _unknown(name: str) -> ScenarioError:
    return ScenarioError(
        f"{name}: unknown name; expected a gain ({GAIN_NAMES[0]} ... {GAIN_NAMES[-1]}), "
        f"{', '.join(RUN_FIELDS)}, disturbance.amp / .scale, or a field such as dt, t_final, "
        "options.noise_std, plant.params.m2, init.v, runs[0].x0 (see ftsmc run --help)"
    )


def _where(tokens: Sequence[str | int]) -> str:
    s = ""
    for tok in tokens:
        s += f"[{tok}]" if isinstance(tok, int) else (f".{tok}" if s else tok)
    return s


def _child(node: Any, tok: str | int, tokens: Sequence[str | int], i: int) -> Any:
    here = _where(tokens[: i + 1])
    if isinstance(tok, int):
        if not isinstance(node, list):
            raise ScenarioError(f"{here}: {_where(tokens[:i]) or 'scenario'} is not a list")
        if tok >= len(node):
            raise ScenarioError(f"{here}: no such item; {_where(tokens[:i])} has {len(node)} item(s)")
        return node[tok]
    if not isinstance(node, dict):
        raise ScenarioError(f"{here}: {_where(tokens[:i]) or 'scenario'} is not an object")
    if node.get(tok) is None:
        # A missing section (plant.load_change, init.v, ...) is created so the validator can judge it.
        node[tok] = {} if isinstance(tokens[i + 1], str) else []
    return node[tok]


def _set_path(d: dict, name: str, raw: str) -> None:
    tokens = name_tokens(name)
    if tokens[0] not in TOP_KEYS:
        raise _unknown(name)
    node: Any = d
    for i, tok in enumerate(tokens[:-1]):
        node = _child(node, tok, tokens, i)
    last = tokens[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            _child(node, last, tokens, len(tokens) - 1)  # raises the precise message
        existing = node[last]
    else:
        if not isinstance(node, dict):
            raise ScenarioError(f"{name}: {_where(tokens[:-1])} is not an object")
        existing = node.get(last)
    # A text field keeps the text as typed, commas and all (labels, option choices).
    value = raw if isinstance(existing, str) and raw[:1] not in "[{" else parse_value(raw, name)
    node[last] = value


def _per_channel(name: str, value: Any, nc: int) -> list[Any]:
    if isinstance(value, list):
        if len(value) != nc:
            raise ScenarioError(
                f"{name}: {json.dumps(value)} is not allowed; expected one value or a list of {nc} (one per joint)"
            )
        return value
    return [value] * nc


def _set_terms(d: dict, which: str, field: str, raw: str, nc: int) -> None:
    name = f"{which}.{field}"
    values = _per_channel(name, parse_value(raw, name), nc)
    chans = d.get(which) or [[] for _ in range(nc)]
    if not isinstance(chans, list) or not all(isinstance(ch, list) and all(isinstance(t, dict) for t in ch)
                                              for ch in chans):
        raise ScenarioError(f"{name}: cannot be set because {which} is {json.dumps(chans)}, not a list of "
                            f"term lists per channel (an earlier assignment replaced it)")
    for c, (ch, value) in enumerate(zip(chans, values)):
        if not ch:
            raise ScenarioError(
                f"{name}: channel {c + 1} has no {which} terms to change; give the terms as JSON, "
                f"e.g. {which}='[[{{\"kind\": \"sin\", \"amp\": 1, \"freq_hz\": 0.5}}]]'"
            )
        for term in ch:
            if field == "scale":
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ScenarioError(f"{name}: {raw!r} is not allowed; expected a finite number")
                term["amp"] = term["amp"] * value
            else:
                term[field] = value
    d[which] = chans


def _container(d: dict, key: str, kind: type[dict] | type[list], name: str) -> Any:
    """``d[key]``, which an earlier assignment may have replaced by something that holds no ``name``."""
    value = d.get(key)
    if not isinstance(value, kind) or (kind is list and not all(isinstance(x, dict) for x in value)):
        what = "an object" if kind is dict else "a list of objects"
        raise ScenarioError(f"{name}: cannot be set because {key} is {json.dumps(value)}, not {what} "
                            f"(an earlier assignment replaced it)")
    return value


def _set_joint_gain(d: dict, name: str, gain: str, joint: int, raw: str, nc: int) -> None:
    if joint >= nc:
        raise ScenarioError(f"{name}: no such joint; the plant has {nc} channel(s), numbered from 0")
    gains = _container(d, "gains", dict, name)
    value = parse_value(raw, name)
    if isinstance(value, list):
        raise ScenarioError(f"{name}: {raw!r} is not allowed; expected one number for one joint")
    values = _per_channel(gain, gains.get(gain), nc)
    values = list(values)
    values[joint] = value
    gains[gain] = values


def _apply_one(d: dict, name: str, raw: str, nc: int) -> None:
    gain, joint = split_joint(name)
    names = gain_names()  # the built-ins' and the plug-in laws'
    if name in names:
        _container(d, "gains", dict, name)[name] = parse_value(raw, name)
    elif joint is not None and gain in names:
        _set_joint_gain(d, name, gain, joint, raw, nc)
    elif name in RUN_FIELDS:
        for run in _container(d, "runs", list, name):
            run[name] = raw if name == "controller" else parse_value(raw, name)
    elif "." in name and name.split(".", 1)[0] in SIGNALS and name.split(".", 1)[1] in TERM_FIELDS + ("scale",):
        which, field = name.split(".", 1)
        _set_terms(d, which, field, raw, nc)
    else:
        _set_path(d, name, raw)


def apply_overrides(sc: Scenario, assignments: Sequence[str]) -> Scenario:
    """Apply ``NAME=VALUE`` assignments in order and validate the result.

    Parameters
    ----------
    sc : Scenario
        The scenario to start from (it is not modified).
    assignments : sequence of str
        ``NAME=VALUE`` strings; see the module docstring and :data:`OVERRIDE_HELP`.

    Returns
    -------
    Scenario
        A new, validated scenario.

    Raises
    ------
    ScenarioError
        One line naming the key, the value and what is allowed.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.apply_overrides(ftsmc.load("arm-test1"), ["alpha4[1]=9", "runs[0].x0=0.5,0,-0.5,0"])
    >>> sc.gains["alpha4"], sc.runs[0].x0
    ((7.0, 9.0), (0.5, 0.0, -0.5, 0.0))
    >>> ftsmc.apply_overrides(sc, ["dt=-1"])
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: dt: ...
    """
    if not assignments:
        return sc
    d = copy.deepcopy(scenario_to_dict(sc))
    # Pin the controller's model first so that plant.params.* models an uncertainty (see docstring).
    d["plant"].setdefault("nominal", copy.deepcopy(d["plant"]["params"]))
    relabel = {i for i, r in enumerate(sc.runs) if label_is_derived(r)}
    for text in assignments:
        name, raw = parse_assignment(text)
        _apply_one(d, name, raw, sc.channels)
        relabel -= _labels_set_by(name, len(sc.runs))
    _drop_derived_labels(d, relabel)
    return scenario_from_dict(d)


def _labels_set_by(name: str, n_runs: int) -> set[int]:
    """The runs whose label the assignment ``name`` gives: ``runs`` (all), ``runs[i]``, ``runs[i].label``."""
    if not name.startswith("runs"):
        return set()
    tokens = name_tokens(name)
    if tokens == ["runs"]:
        return set(range(n_runs))
    if len(tokens) >= 2 and isinstance(tokens[1], int) and (len(tokens) == 2 or tokens[2] == "label"):
        return {tokens[1]}
    return set()


def _drop_derived_labels(d: dict, relabel: set[int]) -> None:
    """Forget the labels that were derived from the law (and not set since), so the validator
    derives them again from the law as it is now: ``controller=smc`` turns "NFNTSMC" into "SMC"."""
    runs = d.get("runs")
    if not isinstance(runs, list):
        return
    for i in relabel:
        if i < len(runs) and isinstance(runs[i], dict):
            runs[i].pop("label", None)
