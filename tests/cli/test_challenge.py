"""The assessed challenges: variants per student, signed hand-ins (JSON and CSV), the teacher's re-check
through the API and ``ftsmc challenge``."""

from __future__ import annotations

import io
import json

import pytest

from ftsmc.app import challenges as ch
from ftsmc.app.cli import main
from ftsmc.core.overrides import apply_overrides

pytestmark = pytest.mark.timeout(120)

SECRET = "course-secret-2026"


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def test_at_least_eight_challenges_each_with_a_solution_the_task_lacks() -> None:
    """Each challenge is a goal: the task's own gains fail it, the answer key's pass it, for every
    variant tried (the limits come from the answer key's run on that variant, with slack)."""
    assert len(ch.CHALLENGES) >= 8 and len({c.key for c in ch.CHALLENGES}) == len(ch.CHALLENGES)
    for spec in ch.CHALLENGES:
        assert set(spec.criteria) <= set(ch.METRICS) and spec.criteria
        for sid in ("ada", "grace"):
            var = ch.variant(spec.key, sid)
            sc = spec.scenario(var)
            assert [r.label for r in sc.runs] == [spec.run]
            base = ch.measure(spec, sc)
            ref = ch.measure(spec, apply_overrides(sc, list(spec.reference)))
            assert not ch._verdict(var, base), (spec.key, sid, base, var.limits)
            assert ch._verdict(var, ref), (spec.key, sid, ref, var.limits)
            for m, lim in var.limits:  # the slack is 5-15 %, rounded up to three digits
                assert ref[m] * (1 + ch.SLACK_LO) <= lim <= ref[m] * (1 + ch.SLACK_HI) * 1.01, (spec.key, m)


def test_variants_are_per_student_and_deterministic() -> None:
    a, a2, b = ch.variant("effort", "Alice "), ch.variant("effort", "alice"), ch.variant("effort", "bob")
    assert a == a2  # the id is stripped and case-folded: the same student, the same variant
    assert a.seed != b.seed and a.scale != b.scale and dict(a.limits) != dict(b.limits)
    # The derivation the docs give: sha256 of the prefix, key and id, its first 16 hex digits.
    import hashlib

    assert a.seed == int(hashlib.sha256(b"ftsmc-challenge/1/effort/alice").hexdigest()[:16], 16)
    sc_a, sc_b = ch.challenge("effort").scenario(a), ch.challenge("effort").scenario(b)
    assert sc_a.runs[0].x0 == pytest.approx((2 * a.scale, -a.scale)) and sc_a.runs[0].x0 != sc_b.runs[0].x0
    assert ch.variant("far", "alice").seed != a.seed  # another challenge, another seed
    with pytest.raises(ch.ChallengeError):
        ch.variant("effort", "a,b")


def test_the_recheck_accepts_a_genuine_hand_in_and_rejects_tampering(tmp_path) -> None:
    key = ch.student_key(SECRET, "alice")
    rec = ch.hand_in("effort", "alice", {"psi2": 1.3}, key)
    assert rec["passed"] and rec["student"] == "alice" and rec["gains"] == {"psi2": [1.3]}
    for ext in ("json", "csv"):
        path = ch.write_hand_in(rec, tmp_path / f"h.{ext}")
        back = ch.read_hand_in(path)
        assert back == json.loads(json.dumps(rec))  # the CSV carries the same record
        res = ch.check_hand_in(back, SECRET)
        assert res.passed and res.measured["max_u"] == pytest.approx(rec["measured"]["max_u"])
    # A value changed after signing: the signature no longer matches.
    forged = json.loads(json.dumps(rec))
    forged["measured"]["max_u"] = 100.0
    with pytest.raises(ch.ChallengeError, match="bad signature"):
        ch.check_hand_in(forged, SECRET)
    # The same, signed again with the student's own key (a student who lies): the re-run catches it.
    forged["signature"] = ch._sign(forged, key)
    with pytest.raises(ch.ChallengeError, match="measured max_u: the file says 100.0, the re-run gives"):
        ch.check_hand_in(forged, SECRET)
    # Another student's key, or the wrong course secret: rejected.
    other = dict(rec, signature=ch._sign(rec, ch.student_key(SECRET, "bob")))
    with pytest.raises(ch.ChallengeError, match="bad signature"):
        ch.check_hand_in(other, SECRET)
    with pytest.raises(ch.ChallengeError, match="bad signature"):
        ch.check_hand_in(rec, "another secret")
    # Renamed to another student (who has another variant) and re-signed with their key: the variant is not theirs.
    moved = dict(rec, student="bob")
    moved["signature"] = ch._sign(moved, ch.student_key(SECRET, "bob"))
    with pytest.raises(ch.ChallengeError, match="variant is not student 'bob'"):
        ch.check_hand_in(moved, SECRET)
    # A value that is not a number, signed with the student's key: one line, not a crash.
    bad = json.loads(json.dumps(rec))
    bad["measured"]["settling"] = "soon"
    bad["signature"] = ch._sign(bad, key)
    with pytest.raises(ch.ChallengeError, match="malformed hand-in"):
        ch.check_hand_in(bad, SECRET)
    # A gain the challenge does not let the student move is refused at hand-in.
    with pytest.raises(ch.ChallengeError, match="not delta"):
        ch.hand_in("effort", "alice", {"delta": 0.5}, key)


def test_the_command_line_submits_and_checks(tmp_path) -> None:
    code, out, _ = _cli("challenge", "list")
    assert code == 0 and all(c.key in out for c in ch.CHALLENGES)
    code, out, _ = _cli("challenge", "show", "noise", "--student", "carol")
    assert code == 0 and "options.noise_std" in out and "D̂ RMSE <=" in out
    code, key, _ = _cli("challenge", "key", "--student", "carol", "--key", SECRET)
    assert code == 0 and key.strip() == ch.student_key(SECRET, "carol")
    path = tmp_path / "carol.csv"
    code, out, err = _cli("challenge", "submit", "noise", "--student", "carol", "--key", key.strip(),
                          "--set", "alpha4=1", "--set", "beta4=1", "--out", str(path))
    assert code == 0 and "passed; signed" in out, err
    code, out, err = _cli("challenge", "check", str(path), "--key", SECRET)
    assert code == 0 and "verified" in out and "PASSED" in out, err
    code, out, err = _cli("challenge", "check", str(path), "--key", "wrong")
    assert code == 1 and err.count("\n") == 1 and err.startswith("ftsmc: rejected: bad signature")
    text = path.read_text().replace("measured.observer_rmse,", "measured.observer_rmse,1")
    path.write_text(text)
    code, out, err = _cli("challenge", "check", str(path), "--key", SECRET)
    assert code == 1 and err.count("\n") == 1 and "bad signature" in err
    code, _, err = _cli("challenge", "show", "nope", "--student", "x")
    assert code == 2 and err.count("\n") == 1 and "unknown challenge" in err
