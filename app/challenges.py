"""Assessed challenges: a goal a student reaches by moving gains, checked on a real run; one variant
per student; a signed hand-in file; the teacher's re-check.

A :class:`ChallengeSpec` names a preset, the overrides that set the task, the run whose metrics count,
the gains the student may move (every other setting is the task's: moving x0 or switching the noise
off would dodge it) and its criteria, each ``metric <= limit``.

**Variants.** The student id (stripped, case-folded) and the challenge key give a seed:
``seed = int(sha256("ftsmc-challenge/1/" + key + "/" + id).hexdigest()[:16], 16)`` (64 bits). A
numpy ``Generator(PCG64(seed))`` draws, in this order, the variant's scale ``u1`` in
``[1 - spread, 1 + spread]`` (what it multiplies is the challenge's ``vary``: the initial state, the
disturbance, the noise ...) and one slack per criterion in ``[SLACK_LO, SLACK_HI]``. Each limit is
the value that the challenge's reference gains (the answer key, :attr:`ChallengeSpec.reference`)
measure on that variant, times ``1 + slack``, rounded up to three significant digits: so every
variant has a solution, and the numbers differ between students. The same id always gives the
same variant; the derivation needs nothing but the id and the key.

**Hand-in.** :func:`hand_in` runs the student's gains on their variant and returns a record (student
id, challenge, variant seed and numbers, the gains, every measured value, pass/fail), signed with
HMAC-SHA256 over its canonical JSON (sorted keys, no spaces) with the *student's key*
``HMAC-SHA256(course secret, "ftsmc-student/1/" + id)`` (:func:`student_key`), which the teacher
hands each student. :func:`write_hand_in` writes it as JSON or CSV (one ``field,value`` row per
value, the signature last); both carry the same record and signature.

**What the signature proves.** That the record was written by someone holding the key issued for
that student id, and that no value was changed since. It does *not* prove who ran the simulation
or whether the values are true: a student holding their key can sign anything. That is why
:func:`check_hand_in` (the teacher's side, ``ftsmc challenge check FILE --key SECRET``) re-derives
the student's key from the secret, verifies the signature, rebuilds the variant from the id,
re-runs the gains and compares every measured value and the verdict with the file. A file that
passes is one whose numbers the teacher's own run reproduces, made with that student's key.
"""

from __future__ import annotations

import csv
import hashlib
import hmac
import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ftsmc.core.metrics import chattering, max_abs_u, observer_rmse, reaching_time, settling_time, zero_time
from ftsmc.core.model import GAIN_NAMES, Scenario
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.presets import load_preset
from ftsmc.core.simulate import simulate_all
from ftsmc.core.trace import Trace

__all__ = ["CHALLENGES", "ChallengeError", "ChallengeSpec", "Variant", "check_hand_in", "hand_in",
           "measure", "read_hand_in", "student_key", "variant", "write_hand_in"]

FORMAT = "ftsmc-hand-in"
VERSION = 1
SEED_PREFIX = "ftsmc-challenge/1/"
KEY_PREFIX = "ftsmc-student/1/"
#: The slack of a limit over the reference's measured value, drawn per criterion and student.
SLACK_LO, SLACK_HI = 0.05, 0.15
#: Relative tolerance of the re-check: the same kernel on the same gains repeats its numbers to the
#: last bits on one machine; another CPU or compiler may differ in the last digits.
RTOL = 1e-6


class ChallengeError(ValueError):
    """A bad challenge key, gain, file, key or signature: one line, for the command line."""


#: metric -> (how the text names it, unit, function of a trace: one value per channel).
METRICS: dict[str, tuple[str, str]] = {
    "reaching": ("reaching time (|s| <= 1e-3 kept)", "s"),
    "zero": ("on s = 0 at", "s"),
    "settling": ("settling time (enter R)", "s"),
    "max_u": ("max |u|", ""),
    "chattering": ("chattering (RMS of u above 20 Hz)", ""),
    "observer_rmse": ("D̂ RMSE", ""),
}


def _metric(tr: Trace, name: str) -> float:
    """The worst channel's value (largest; a metric that never arrives is inf)."""
    if not tr.ok:
        return math.inf
    if name == "reaching":
        v = reaching_time(tr)
    elif name == "zero":
        v = zero_time(tr)
    elif name == "settling":
        v = settling_time(tr)
    elif name == "max_u":
        v = max_abs_u(tr)
    elif name == "chattering":
        v = chattering(tr)
    elif name == "observer_rmse":
        r = observer_rmse(tr)
        if r is None:
            return math.inf
        v = r
    else:
        raise ChallengeError(f"unknown metric {name!r}")
    a = np.asarray(v, dtype=float)
    return math.inf if not np.all(np.isfinite(a)) else float(a.max())


@dataclass(frozen=True)
class ChallengeSpec:
    """One assessed challenge (see the module docstring)."""

    key: str
    title: str
    goal: str  # what the student is asked, in words (the numbers are the variant's limits)
    preset: str
    overrides: tuple[str, ...]
    run: str  # the label of the run whose metrics count
    gains: tuple[str, ...]  # the gains a student may move
    criteria: tuple[str, ...]  # metric names, each checked as metric <= limit
    vary: tuple[str, tuple[float, ...]]  # (override name, base values): the variant sets scale x base
    reference: tuple[str, ...]  # the answer key: gain overrides that pass every variant
    spread: float = 0.2

    def scenario(self, var: Variant, gains: Mapping[str, Sequence[float]] | None = None) -> Scenario:
        name, base = self.vary
        value = ",".join(repr(round(var.scale * b, 12)) for b in base)
        sc = apply_overrides(load_preset(self.preset), [*self.overrides, f"{name}={value}"])
        if gains:
            sc = apply_overrides(sc, [f"{n}={','.join(repr(float(x)) for x in v)}" for n, v in sorted(gains.items())])
        keep = [r for r in sc.runs if r.label == self.run]
        if not keep:
            raise ChallengeError(f"challenge {self.key}: no run {self.run!r}")
        return apply_overrides(sc, ["runs=" + json.dumps([{"label": r.label, "controller": r.controller,
                                                           "observer": r.observer, "x0": list(r.x0)} for r in keep])])


def _runs(*runs: tuple[str, str, bool, Sequence[float]]) -> str:
    return "runs=" + json.dumps([{"label": lab, "controller": c, "observer": o, "x0": list(x)} for lab, c, o, x in runs])


ARM_X0 = tuple(float(x) for x in load_preset("arm-torque-limit").runs[0].x0)

CHALLENGES: tuple[ChallengeSpec, ...] = (
    ChallengeSpec(
        key="effort", title="Speed for effort (vdp-test1)",
        goal="NFNTSMC from a scaled x(0): settle in R in time with a smaller peak control.",
        preset="vdp-test1", overrides=(), run="NFNTSMC",
        gains=("alpha1", "beta1", "alpha2", "beta2", "psi1", "psi2", "phi1", "phi2"),
        criteria=("settling", "max_u"), vary=("x0", (2.0, -1.0)), reference=("psi2=1.3",)),
    ChallengeSpec(
        key="far", title="Fixed time from far away (vdp-test1, x(0) near (12, 0))",
        goal="NFNTSMC from a far start: on s = 0 in time with a bounded peak control.",
        preset="vdp-test1", overrides=("x0=12,0",), run="NFNTSMC",
        gains=("alpha1", "beta1", "alpha2", "beta2", "psi1", "psi2", "phi1", "phi2"),
        criteria=("zero", "max_u"), vary=("x0", (12.0, 0.0)), reference=("psi2=1.3", "psi1=1.5")),
    ChallengeSpec(
        key="observer_init", title="A large initial observer error (vdp-test2)",
        goal="NFNTSMC-ADO with D̂(0) far off: reach the tolerance in time, with the observer gains.",
        preset="vdp-test2", overrides=("alpha4=0.5", "beta4=0.5"), run="NFNTSMC-ADO",
        gains=("alpha4", "beta4", "psi4", "phi4"),
        criteria=("reaching", "observer_rmse"), vary=("init.D_hat", (100.0,)), reference=("alpha4=2", "beta4=2")),
    ChallengeSpec(
        key="noise", title="Velocity noise and the realizable observer (vdp-test2)",
        goal="NFNTSMC-ADO with noisy x2 and the backward difference: a smaller D̂ error.",
        preset="vdp-test2", overrides=("options.lambda_form=difference",), run="NFNTSMC-ADO",
        gains=("alpha4", "beta4", "psi4", "phi4", "lam", "mu", "delta0"),
        criteria=("observer_rmse",), vary=("options.noise_std", (0.001,)), reference=("alpha4=1", "beta4=1")),
    ChallengeSpec(
        key="boundary_layer", title="A boundary layer that still reaches (vdp-test2, SMC-BL)",
        goal="SMC-BL: get within |s| <= 1e-3 in time without chattering more than the limit.",
        preset="vdp-test2", overrides=(_runs(("SMC-BL", "smc_bl", False, (2.0, -1.0))),), run="SMC-BL",
        gains=("smc_c", "smc_k", "smc_eps"), criteria=("reaching", "chattering"),
        vary=("disturbance.scale", (1.0,)), reference=("smc_eps=0.001",)),
    ChallengeSpec(
        key="super_twisting", title="Super-twisting gains (vdp-test2, STA)",
        goal="STA: reach in time and chatter little, against a scaled disturbance.",
        preset="vdp-test2", overrides=(_runs(("STA", "sta", False, (2.0, -1.0))), "sta_k1=2", "sta_k2=3.9"), run="STA",
        gains=("smc_c", "sta_k1", "sta_k2"), criteria=("reaching", "chattering"),
        vary=("disturbance.scale", (1.0,)), reference=("sta_k1=4.2", "sta_k2=8.6")),
    ChallengeSpec(
        key="torque_limit", title="Under a torque limit (arm-torque-limit)",
        goal="NFNTSMC on the arm with 15 N m motors: both joints on s = 0 in time.",
        preset="arm-torque-limit", overrides=(), run="NFNTSMC",
        gains=("alpha1", "beta1", "alpha2", "beta2", "psi1", "psi2", "phi1", "phi2"),
        criteria=("zero", "settling"), vary=("x0", ARM_X0), reference=("alpha1=1.2", "beta1=1.2")),
    ChallengeSpec(
        key="sampling", title="A slow sample (vdp-test1 at dt = 0.01 s)",
        goal="NFNTSMC held over 10 ms steps: within the tolerance in time and a smaller peak.",
        preset="vdp-test1", overrides=("dt=0.01",), run="NFNTSMC",
        gains=("alpha1", "beta1", "alpha2", "beta2", "psi1", "psi2", "phi1", "phi2"),
        criteria=("reaching", "max_u"), vary=("x0", (2.0, -1.0)), reference=("psi2=1.3",)),
)


def challenge(key: str) -> ChallengeSpec:
    for c in CHALLENGES:
        if c.key == key:
            return c
    raise ChallengeError(f"unknown challenge {key!r}; known: {', '.join(c.key for c in CHALLENGES)}")


def _student(student_id: str) -> str:
    sid = str(student_id).strip().casefold()
    if not sid or len(sid) > 200 or any(ch in sid for ch in "\r\n\t,") or not sid.isprintable():
        raise ChallengeError("a student id is one printable line without commas (1-200 characters)")
    return sid


@dataclass(frozen=True)
class Variant:
    """A student's variant of a challenge: the seed, the scale it sets and each criterion's limit."""

    challenge: str
    student: str
    seed: int
    scale: float
    limits: tuple[tuple[str, float], ...]

    def as_dict(self) -> dict[str, Any]:
        return {"seed": str(self.seed), "scale": self.scale, "limits": dict(self.limits)}


def _round_up(x: float) -> float:
    """Up to three significant digits (a limit is never below the reference's value)."""
    if not math.isfinite(x) or x <= 0.0:
        return x
    e = math.floor(math.log10(x)) - 2
    return float(f"{math.ceil(x / 10.0 ** e) * 10.0 ** e:.3g}")


def seed_of(key: str, student_id: str) -> int:
    return int(hashlib.sha256(f"{SEED_PREFIX}{key}/{_student(student_id)}".encode()).hexdigest()[:16], 16)


def measure(spec: ChallengeSpec, sc: Scenario) -> dict[str, float]:
    """Every metric of the challenge's run, as the re-check measures it."""
    tr = simulate_all(sc)[0]
    return {m: _metric(tr, m) for m in METRICS}


def variant(key: str, student_id: str) -> Variant:
    """The student's variant (deterministic: the module docstring gives the derivation)."""
    spec = challenge(key)
    seed = seed_of(key, student_id)
    rng = np.random.Generator(np.random.PCG64(seed))
    scale = round(float(rng.uniform(1.0 - spec.spread, 1.0 + spec.spread)), 3)
    slacks = [float(rng.uniform(SLACK_LO, SLACK_HI)) for _ in spec.criteria]
    draft = Variant(key, _student(student_id), seed, scale, ())
    ref = measure(spec, apply_overrides(spec.scenario(draft), list(spec.reference)))
    limits = tuple((m, _round_up(ref[m] * (1.0 + k))) for m, k in zip(spec.criteria, slacks))
    return Variant(key, draft.student, seed, scale, limits)


def _gains(spec: ChallengeSpec, gains: Mapping[str, Any]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for name, value in gains.items():
        if name not in GAIN_NAMES:
            raise ChallengeError(f"{name!r} is not a gain")
        if name not in spec.gains:
            raise ChallengeError(f"challenge {spec.key} lets you move {', '.join(spec.gains)}; not {name}")
        vals = [float(v) for v in (value if isinstance(value, (list, tuple)) else [value])]
        if not all(math.isfinite(v) for v in vals):
            raise ChallengeError(f"gain {name}: not a finite number")
        out[name] = vals
    return out


def _verdict(var: Variant, measured: Mapping[str, float]) -> bool:
    return all(math.isfinite(measured[m]) and measured[m] <= lim for m, lim in var.limits)


def _json_num(x: float) -> float | str:
    return x if math.isfinite(x) else "inf"


def student_key(secret: str, student_id: str) -> str:
    """The key the teacher issues to a student: HMAC-SHA256(course secret, KEY_PREFIX + id), hex."""
    if not secret:
        raise ChallengeError("an empty key")
    return hmac.new(secret.encode(), (KEY_PREFIX + _student(student_id)).encode(), hashlib.sha256).hexdigest()


def _canonical(record: Mapping[str, Any]) -> bytes:
    body = {k: v for k, v in record.items() if k != "signature"}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()


def _sign(record: Mapping[str, Any], key: str) -> str:
    return hmac.new(key.encode(), _canonical(record), hashlib.sha256).hexdigest()


def hand_in(key: str, student_id: str, gains: Mapping[str, Any], student_key_hex: str) -> dict[str, Any]:
    """Run the student's gains on their variant and return the signed record."""
    spec = challenge(key)
    var = variant(key, student_id)
    g = _gains(spec, gains)
    measured = measure(spec, spec.scenario(var, g))
    record: dict[str, Any] = {
        "format": FORMAT, "version": VERSION, "student": var.student, "challenge": key,
        "variant": var.as_dict(), "gains": g, "measured": {m: _json_num(v) for m, v in measured.items()},
        "passed": _verdict(var, measured),
    }
    record["signature"] = _sign(record, student_key_hex)
    return record


# -- files --------------------------------------------------------------------------------------


def _flat(record: Mapping[str, Any]) -> list[tuple[str, str]]:
    rows = [("format", record["format"]), ("version", str(record["version"])), ("student", record["student"]),
            ("challenge", record["challenge"]), ("variant.seed", record["variant"]["seed"]),
            ("variant.scale", repr(record["variant"]["scale"]))]
    rows += [(f"variant.limit.{m}", repr(v)) for m, v in record["variant"]["limits"].items()]
    rows += [(f"gain.{n}", ",".join(repr(x) for x in v)) for n, v in record["gains"].items()]
    rows += [(f"measured.{m}", repr(v) if not isinstance(v, str) else v) for m, v in record["measured"].items()]
    rows += [("passed", "true" if record["passed"] else "false"), ("signature", record["signature"])]
    return rows


def _num(text: str) -> float | str:
    return "inf" if text == "inf" else float(text)


def _unflat(rows: list[list[str]]) -> dict[str, Any]:
    rec: dict[str, Any] = {"variant": {"limits": {}}, "gains": {}, "measured": {}}
    for row in rows:
        if len(row) != 2:
            raise ChallengeError(f"a hand-in CSV row has two fields (field,value): {row!r}")
        k, v = row
        if k == "field":
            continue
        if k == "version":
            rec[k] = int(v)
        elif k == "passed":
            rec[k] = v == "true"
        elif k == "variant.seed":
            rec["variant"]["seed"] = v
        elif k == "variant.scale":
            rec["variant"]["scale"] = float(v)
        elif k.startswith("variant.limit."):
            rec["variant"]["limits"][k.removeprefix("variant.limit.")] = float(v)
        elif k.startswith("gain."):
            rec["gains"][k.removeprefix("gain.")] = [float(x) for x in v.split(",")]
        elif k.startswith("measured."):
            rec["measured"][k.removeprefix("measured.")] = _num(v)
        else:
            rec[k] = v
    return rec


def write_hand_in(record: Mapping[str, Any], path: str | Path) -> Path:
    """Write the record as JSON (``.json``) or CSV (``.csv``)."""
    p = Path(path)
    if p.suffix == ".json":
        p.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    elif p.suffix == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["field", "value"])
        w.writerows(_flat(record))
        p.write_text(buf.getvalue(), encoding="utf-8")
    else:
        raise ChallengeError(f"{p.name}: a hand-in is a .json or a .csv file")
    return p


def read_hand_in(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ChallengeError(f"{p}: {exc.strerror or exc}") from None
    try:
        if p.suffix == ".json":
            rec = json.loads(text)
        elif p.suffix == ".csv":
            rec = _unflat(list(csv.reader(io.StringIO(text))))
        else:
            raise ChallengeError(f"{p.name}: a hand-in is a .json or a .csv file")
    except (ValueError, KeyError) as exc:
        if isinstance(exc, ChallengeError):
            raise
        raise ChallengeError(f"{p.name}: not a hand-in file ({exc})") from None
    if not isinstance(rec, dict) or rec.get("format") != FORMAT or rec.get("version") != VERSION:
        raise ChallengeError(f"{p.name}: not a {FORMAT} file of version {VERSION}")
    return rec


@dataclass(frozen=True)
class CheckResult:
    student: str
    challenge: str
    passed: bool
    measured: dict[str, float]
    limits: dict[str, float]


def _close(a: float, b: float) -> bool:
    if math.isinf(a) or math.isinf(b):
        return a == b
    return math.isclose(a, b, rel_tol=RTOL, abs_tol=1e-12)


def check_hand_in(record: Mapping[str, Any], secret: str) -> CheckResult:
    """The teacher's re-check: signature (with the student's key from ``secret``), variant, a re-run
    of the gains and every measured value and the verdict. Raises :class:`ChallengeError` (one line)
    on the first mismatch."""
    try:
        sid, key = str(record["student"]), str(record["challenge"])
        sig = str(record["signature"])
        gains, measured, var_in = record["gains"], record["measured"], record["variant"]
    except (KeyError, TypeError) as exc:
        raise ChallengeError(f"a hand-in lacks {exc}") from None
    want = _sign(record, student_key(secret, sid))
    if not hmac.compare_digest(want, sig):
        raise ChallengeError(f"bad signature: not signed with the key of student {sid!r}, or changed since")
    try:
        return _recheck(key, sid, record, gains, measured, var_in)
    except (TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, ChallengeError):
            raise
        raise ChallengeError(f"a malformed hand-in ({type(exc).__name__}: {exc})") from None


def _recheck(key: str, sid: str, record: Mapping[str, Any], gains: Any, measured: Any, var_in: Any) -> CheckResult:
    spec = challenge(key)
    var = variant(key, sid)
    if str(var_in.get("seed")) != str(var.seed) or float(var_in.get("scale")) != var.scale:
        raise ChallengeError(f"the variant is not student {sid!r}'s")
    lim_in = {m: float(v) for m, v in var_in.get("limits", {}).items()}
    if lim_in != dict(var.limits):
        raise ChallengeError(f"the limits are not those of student {sid!r}'s variant")
    g = _gains(spec, gains)
    rerun = measure(spec, spec.scenario(var, g))
    for m, v in rerun.items():
        got = float(measured.get(m, "nan"))
        if not _close(got, v):
            raise ChallengeError(f"measured {m}: the file says {got!r}, the re-run gives {v!r}")
    passed = _verdict(var, rerun)
    if bool(record.get("passed")) != passed:
        raise ChallengeError(f"the file says passed={record.get('passed')}, the re-run says {passed}")
    return CheckResult(sid, key, passed, rerun, dict(var.limits))
