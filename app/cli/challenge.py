"""``ftsmc challenge``: the assessed challenges (:mod:`ftsmc.app.challenges`) from the command line.

``list``, ``show KEY --student ID`` (the student's variant: what it sets, the limits, the gains they
may move), ``key --student ID`` (the teacher issues a student's key from the course secret),
``submit KEY --student ID --set NAME=VALUE ... --out FILE.json|.csv`` (run and sign a hand-in) and
``check FILE`` (the teacher's re-check). A key is given with ``--key`` or, kept out of the process
list, in the environment variable ``FTSMC_CHALLENGE_KEY``. ``check`` exits 0 when the file is
verified (and says whether the challenge is passed), 1 when it is rejected (one line: why).
"""

from __future__ import annotations

import argparse
import os
from typing import Any, TextIO

from .common import UsageError, _table

KEY_ENV = "FTSMC_CHALLENGE_KEY"


def _key(args: argparse.Namespace, what: str) -> str:
    key = args.key or os.environ.get(KEY_ENV, "")
    if not key:
        raise UsageError(f"--key: give {what} (or set {KEY_ENV})")
    return key


def _usage(fn):
    """A bad challenge key, gain or file is bad input: one line, exit 2."""
    def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
        from ftsmc.app.challenges import ChallengeError

        try:
            return fn(args, out, err)
        except ChallengeError as exc:
            raise UsageError(str(exc)) from None
    return run


def _fmt(x: float) -> str:
    return f"{x:.6g}"


@_usage
def cmd_list(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.app.challenges import CHALLENGES, METRICS

    rows = [[c.key, c.title, ", ".join(METRICS[m][0] for m in c.criteria)] for c in CHALLENGES]
    out.write(_table(["challenge", "title", "criteria (each <= the variant's limit)"], rows) + "\n")
    return 0


@_usage
def cmd_show(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.app.challenges import METRICS, challenge, variant

    spec, var = challenge(args.challenge), variant(args.challenge, args.student)
    name, base = spec.vary
    out.write(f"{spec.title}\n{spec.goal}\n")
    out.write(f"student {var.student}: variant seed {var.seed}, {name} = "
              f"{', '.join(_fmt(var.scale * b) for b in base)} (scale {var.scale:g})\n")
    out.write(f"scenario: {spec.preset} {' '.join(spec.overrides)} (run {spec.run})\n")
    out.write(f"you may move: {', '.join(spec.gains)}\n")
    for m, lim in var.limits:
        what, unit = METRICS[m]
        out.write(f"  {what} <= {_fmt(lim)}{' ' + unit if unit else ''}\n")
    return 0


@_usage
def cmd_key(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.app.challenges import student_key

    out.write(student_key(_key(args, "the course secret"), args.student) + "\n")
    return 0


@_usage
def cmd_submit(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.app.challenges import hand_in, write_hand_in

    gains: dict[str, list[float]] = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            raise UsageError(f"--set {item!r}: expected NAME=VALUE (a comma list: one value per joint)")
        try:
            gains[name.strip()] = [float(v) for v in value.split(",")]
        except ValueError:
            raise UsageError(f"--set {item!r}: not a number") from None
    record = hand_in(args.challenge, args.student, gains, _key(args, "your student key"))
    path = write_hand_in(record, args.out)
    verdict = "passed" if record["passed"] else "not passed"
    out.write(f"{path}: {record['challenge']} for {record['student']}, {verdict}; signed\n")
    return 0


def cmd_check(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    from ftsmc.app.challenges import METRICS, ChallengeError, check_hand_in, read_hand_in

    try:
        res = check_hand_in(read_hand_in(args.file), _key(args, "the course secret"))
    except ChallengeError as exc:
        err.write(f"ftsmc: rejected: {exc}\n")
        return 1
    out.write(f"{args.file}: verified (signature, variant and every measured value re-run) - "
              f"{res.challenge} for {res.student}: {'PASSED' if res.passed else 'NOT PASSED'}\n")
    for m, lim in res.limits.items():
        out.write(f"  {METRICS[m][0]}: {_fmt(res.measured[m])} against <= {_fmt(lim)}\n")
    return 0


def add_parsers(sub: Any) -> None:
    """Register ``challenge`` and its subcommands."""
    q = sub.add_parser("challenge", help="assessed challenges: variants per student, signed hand-ins, re-check")
    cs = q.add_subparsers(dest="challenge_command", metavar="SUBCOMMAND", parser_class=type(q))
    cs.required = True
    p = cs.add_parser("list", help="the challenges")
    p.set_defaults(func=cmd_list)
    p = cs.add_parser("show", help="a student's variant: what it sets, the limits, the gains to move")
    p.add_argument("challenge")
    p.add_argument("--student", required=True, help="the student id (the variant's seed)")
    p.set_defaults(func=cmd_show)
    p = cs.add_parser("key", help="(teacher) the key to give a student, from the course secret")
    p.add_argument("--student", required=True)
    p.add_argument("--key", help=f"the course secret (or {KEY_ENV})")
    p.set_defaults(func=cmd_key)
    p = cs.add_parser("submit", help="run your gains on your variant and write a signed hand-in")
    p.add_argument("challenge")
    p.add_argument("--student", required=True)
    p.add_argument("--key", help=f"your student key (or {KEY_ENV})")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a gain (repeatable)")
    p.add_argument("--out", required=True, help="the hand-in file: .json or .csv")
    p.set_defaults(func=cmd_submit)
    p = cs.add_parser("check", help="(teacher) verify a hand-in: signature, variant, re-run of the gains")
    p.add_argument("file")
    p.add_argument("--key", help=f"the course secret (or {KEY_ENV})")
    p.set_defaults(func=cmd_check)
