"""The ``ftsmc`` command line: presets, run, bounds, figures, sweep, map, dt-study, tune, worst, serve, challenge.

One module per command family, each owning its parsers, help texts and handlers:
:mod:`.run` (presets, schema, run, bounds, figures), :mod:`.explore` (sweep, map, dt-study),
:mod:`.tune` (tune, tune --pareto, worst), :mod:`.serve` and :mod:`.challenge` (the assessed
challenges); :mod:`.common` holds what they share
(scenario arguments, output checks, tables, the error mapping). Exit codes: 0 success; 2 bad
input (one line on stderr, never a traceback); 1 a run that diverged or a renderer that failed
(the message says at what time and why). ``main(argv)`` returns the code, so tests call it
in-process.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TextIO, cast

from ..terminal import HumanStream
from . import challenge, explore, run, serve, tune
from .common import UsageError, _main, _Parser, _terminate_as_exception, add_runs

__all__ = ["UsageError", "add_runs", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The whole parser; each family registers its subcommands (in the order ``--help`` lists them)."""
    p = _Parser(prog="ftsmc", description="Fixed-time NFNTSMC with an adaptive disturbance observer: "
                                          "the paper's scenarios, bounds and figures.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for family in (run, explore, tune, serve, challenge):
        family.add_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None, *, stdout: TextIO | None = None, stderr: TextIO | None = None) -> int:
    """Run the command line; return the exit code (0 ok, 1 diverged or failed, 2 bad input)."""
    # Every human-facing write goes through one filter (app/terminal.py): no control character
    # from a label, a name or a path reaches the terminal; bytes for data pass by its buffer.
    # HumanStream is a TextIO by delegation (every other attribute is the stream's).
    out = cast(TextIO, HumanStream(stdout or sys.stdout))
    err = cast(TextIO, HumanStream(stderr or sys.stderr))
    parser = build_parser()
    with _terminate_as_exception():
        return _main(parser, argv, out, err)
