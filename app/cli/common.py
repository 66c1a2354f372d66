"""What every ``ftsmc`` command shares: the scenario arguments and their loading, the output
checks (a file, a directory, standard output), the tables and number formats, the scheduler
connection, and the streams and error mapping of :func:`_main`.

Exit codes: 0 success; 2 bad input (one line on stderr, never a traceback); 1 a run that
diverged or a renderer that failed (the message says at what time and why); 130 / 143 / 141 for
an interrupt, a SIGTERM, a closed pipe. Each command family's module (``run``, ``explore``,
``tune``, ``serve``) registers its parsers with ``set_defaults(func=handler)``; a handler is
``handler(args, out, err) -> int`` and raises :class:`UsageError` for bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from ftsmc.core.files import (
    ExportError,
    check_output,
    is_stdout,
    may_write,
    protect_inputs,
    write_bytes_atomic,
)
from ftsmc.core.laws import label as law_label
from ftsmc.core.laws import law_names
from ftsmc.core.model import Scenario
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.plugins import PluginError, load_entry_points, load_plugin
from ftsmc.core.presets import preset_names, resolve_scenario
from ftsmc.core.scenario import ScenarioError, scenario_from_dict
from ftsmc.core.schema import is_valid_text, shown

from ..terminal import display_width, terminal_text


class UsageError(Exception):
    """A command-line argument that argparse or a check here rejected."""


class _Parser(argparse.ArgumentParser):
    # argparse prints the whole usage block and exits; the brief is one line and our exit code.
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message}")


class _Help(argparse.RawDescriptionHelpFormatter):
    pass


# ---------------------------------------------------------------------------------------------
# Shared argument handling


def _add_scenario_args(p: argparse.ArgumentParser, *, timing: bool = True) -> None:
    p.add_argument("scenario", metavar="PRESET|FILE.json", help="a preset name (see 'ftsmc presets') or a preset file")
    if timing:
        p.add_argument("--dt", type=float, help="step size in s (same as --set dt=...)")
        p.add_argument("--t-final", type=float, help="simulated time in s (same as --set t_final=...)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a gain or scenario field; repeatable (see below)")
    add_plugin_arg(p)


def add_plugin_arg(p: argparse.ArgumentParser) -> None:
    """``--plugin PATH``: a Python file that registers plants (docs/plugins.md), loaded before the command."""
    p.add_argument("--plugin", action="append", default=[], metavar="PATH",
                   help="load a plug-in file that registers plants (docs/plugins.md); repeatable")


def load_plugins(args: argparse.Namespace) -> None:
    """The installed plug-ins (entry points) and every ``--plugin`` file, before the command reads a preset."""
    load_entry_points()
    for path in getattr(args, "plugin", None) or []:
        load_plugin(path)


def _scenario(args: argparse.Namespace) -> Scenario:
    sc = resolve_scenario(args.scenario)
    timing = []
    for flag, key in (("dt", "dt"), ("t_final", "t_final")):
        value = getattr(args, flag, None)
        if value is not None:
            timing.append(f"{key}={value!r}")
    sc = apply_overrides(sc, timing + list(args.set))
    return add_runs(sc, getattr(args, "add", None))


def _run_index(args: argparse.Namespace, sc: Scenario) -> int:
    """The run ``--run LABEL`` names (default the first); exit 2 on a label the scenario lacks."""
    labels = [r.label for r in sc.runs]
    if args.run is None:
        return 0
    if args.run not in labels:
        raise UsageError(f"--run: {args.run!r} is not a run of {sc.name}; expected one of {', '.join(labels)}")
    return labels.index(args.run)


def add_runs(sc: Scenario, spec: str | None) -> Scenario:
    """``--add smc,smc_bl``: one more run per controller from each initial state of the scenario."""
    if not spec:
        return sc
    names = [n.strip() for n in spec.split(",") if n.strip()]
    known = law_names()  # the built-ins and the plug-in laws loaded
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise UsageError(f"--add: {spec!r}; expected a comma list of controllers from {', '.join(known)}")
    d = sc.to_dict()
    x0s = list(dict.fromkeys(tuple(r["x0"]) for r in d["runs"]))
    for name in names:
        for x0 in x0s:
            label = law_label(name, False) + ("" if len(x0s) == 1 else f" from {x0}")
            d["runs"].append({"label": label, "controller": name, "observer": False, "x0": list(x0)})
    return scenario_from_dict(d)


def _output_path(path: str, what: str) -> Path:
    """Fail before the work, not after it, when an output file cannot be created."""
    p = Path(path)
    if not is_stdout(path) and p.is_dir():
        raise UsageError(f"{what}: {path} is a directory; expected a file name")
    try:
        check_output(p)
    except ExportError as exc:
        raise UsageError(f"{what}: {exc}") from None
    return p


def _output_dir(path: str, what: str, files: Sequence[str] = ()) -> Path:
    """An output directory that exists or can be made; checked (not made) before the work, with
    ``files`` (names in it) checked as :func:`_output_path` checks one file (read-only, an input)."""
    p = Path(path)
    for a in (p, *p.parents):
        if a.is_symlink() and not a.exists():  # mkdir would say "File exists"
            try:
                os.stat(a)
                loops = False
            except OSError as exc:
                loops = exc.errno == errno.ELOOP
            raise UsageError(f"{what}: {a} is a symbolic link to {os.readlink(a)}, which "
                             f"{'loops' if loops else 'does not exist'}; expected a directory or a new name")
    existing = next((a for a in (p, *p.parents) if a.exists()), None)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{what}: {path} exists and is not a directory")
    if existing is not None and not existing.is_dir():
        raise UsageError(f"{what}: {existing} is not a directory")
    if existing is not None and not may_write(existing, existing.stat()):
        raise UsageError(f"{what}: {existing}: Permission denied (the directory is read-only, mode "
                         f"{existing.stat().st_mode & 0o7777:04o}); make it writable or choose another directory")
    if p.is_dir():
        for name in files:
            _output_path(str(p / name), what)
    return p


def _write_output(path: str, data: bytes, out: TextIO) -> None:
    """A file atomically, or standard output for ``-`` / ``/dev/stdout``."""
    if not is_stdout(path):
        write_bytes_atomic(path, data)
        return
    out.flush()
    buffer = getattr(out, "buffer", None)
    if buffer is not None:
        buffer.write(data)
        buffer.flush()
    else:  # a text stream (tests): the outputs that go to stdout are text
        out.write(data.decode("utf-8"))


def _dump(obj: Any, out: TextIO) -> None:
    out.write(json.dumps(obj, indent=2, allow_nan=False) + "\n")


def _fmt(x: Any, digits: int = 4, none: str = "-") -> str:
    if x is None:
        return none
    if isinstance(x, (list, tuple)):
        return " / ".join(_fmt(v, digits, none) for v in x)
    if isinstance(x, float) and not math.isfinite(x):
        return "nan"
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def _time(x: list, last: list) -> str:
    """A per-channel time, "never" for null, with the last entry (before the dwell rule) in brackets."""
    return " / ".join("never" if v is None and e is None else f"never ({_fmt(e)})" if v is None else _fmt(v)
                      for v, e in zip(x, last))


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    # Cells are escaped before they are measured (a label may hold ESC, a line break, a bidi
    # override), and measured in terminal columns (a wide character takes two).
    header = [terminal_text(h, newlines=False) for h in header]
    rows = [[terminal_text(c, newlines=False) for c in r] for r in rows]
    widths = [max(display_width(h), *(display_width(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = lambda cells: "  ".join(c + " " * (w - display_width(c)) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


@contextlib.contextmanager
def _scheduler(args: argparse.Namespace, err: TextIO) -> Any:
    """``--scheduler`` as one connection for the whole command (a tuning is many batches), made
    before the progress bar: the scheduler must answer, and an empty cluster get a worker (the
    wait is said on stderr), within ``--scheduler-timeout`` s, else exit 2 with one line."""
    from ftsmc.core.batch import BatchPool
    from ftsmc.core.dask import dask_timeout

    timeout = None if args.scheduler_timeout is None else dask_timeout(args.scheduler_timeout)
    if args.scheduler is None:
        yield None
        return
    def report(message: str) -> None:
        err.write(f"ftsmc: {_one_line(message)}\n")

    with BatchPool(args.scheduler, timeout=timeout, report=report) as pool:
        pool.client()
        yield pool


def _add_scheduler_args(q: argparse.ArgumentParser) -> None:
    from ftsmc.core.dask import SCHEDULER_TIMEOUT, SCHEDULER_TIMEOUT_ENV

    q.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask scheduler, e.g. tcp://10.0.0.5:8786")
    q.add_argument("--scheduler-timeout", type=float, metavar="SECONDS",
                   help=f"how long the scheduler has to answer, and an empty cluster to get a worker "
                        f"(default {SCHEDULER_TIMEOUT:g}, or ${SCHEDULER_TIMEOUT_ENV})")


def _one_line(message: str) -> str:
    """Messages quote what the user typed (a --set name, a path), which may hold a line break or
    a terminal escape: one line, every control character escaped (:func:`terminal_text`)."""
    return terminal_text(message, newlines=False)


def _check_argv(argv: Sequence[str]) -> None:
    """Refuse an argument that is not text: Python hands bytes that are not UTF-8 over as lone
    surrogates (surrogateescape), which no file, terminal or page can hold later."""
    for i, arg in enumerate(argv, start=1):
        if not isinstance(arg, str):  # main(argv) from Python: argparse judges the rest
            continue
        if not is_valid_text(arg):
            raise UsageError(f"argument {i}: {shown(arg)} is not valid text (bytes that are not UTF-8, or a lone "
                             "UTF-16 surrogate); expected UTF-8 text")
        if "\x00" in arg:  # only main(argv) can pass one; no file name or value holds it
            raise UsageError(f"argument {i}: {shown(arg)} holds a NUL character; expected text without it")


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that ``finally`` blocks run (no temporary file is left)."""


@contextlib.contextmanager
def _terminate_as_exception() -> Any:
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise _Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(parser: argparse.ArgumentParser, argv: Sequence[str] | None, out: TextIO, err: TextIO) -> int:
    try:
        argv = list(sys.argv[1:] if argv is None else argv)
        _check_argv(argv)
        # argparse prints --help to sys.stdout; send it where this call's output goes.
        with contextlib.redirect_stdout(out):
            args = parser.parse_args(argv)
        with protect_inputs(_input_files(args)):  # no output may land on a file the command reads
            return _command(args, out, err)
    except SystemExit as exc:  # --help
        return exc.code if isinstance(exc.code, int) else 0
    except (ScenarioError, UsageError, ExportError, PluginError) as exc:
        err.write(f"ftsmc: error: {_one_line(str(exc))}\n")
        return 2
    except BrokenPipeError:
        # The reader went away (``ftsmc run ... | head -1``): stop quietly, as a shell tool does.
        _drop_stdout(out)
        return 141
    except OSError as exc:
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        err.write(f"ftsmc: error: {_one_line(f'cannot write or read{where}: {exc.strerror or exc}')}\n")
        return 2
    except KeyboardInterrupt:
        err.write("ftsmc: interrupted\n")
        return 130
    except _Terminated:
        err.write("ftsmc: terminated\n")
        return 143
    except Exception as exc:  # a bug: still one line, never a traceback (the line says where)
        err.write(f"ftsmc: internal error: {_one_line(_where_it_broke(exc))}; please report it\n")
        return 1


def _where_it_broke(exc: BaseException) -> str:
    """``Type: message (at file.py:line)``: the innermost frame of ``exc``, for a bug report."""
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    at = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {exc}"[:300] + at


def _drop_stdout(out: TextIO) -> None:
    """After a broken pipe, point standard output at /dev/null so that the interpreter's last
    flush at exit does not fail (and print) again."""
    import os

    stream = getattr(out, "wrapped", out)
    if stream is not sys.stdout:
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def _input_files(args: argparse.Namespace) -> list[Path]:
    """The files a command reads: its preset file (a shipped preset's too), every preset for ``figures``."""
    from importlib import resources

    root = resources.files("ftsmc.presets")
    spec = getattr(args, "scenario", None)
    plugins = [Path(p) for p in getattr(args, "plugin", None) or []]
    if args.command == "figures":
        return plugins + [Path(str(root.joinpath(f"{n}.json"))) for n in preset_names()]
    if spec is None:
        return plugins
    return plugins + [Path(str(root.joinpath(f"{spec}.json"))) if spec in preset_names() else Path(spec)]


def _command(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run the handler the subcommand's parser set (inside ``_main``'s error handling and input protection)."""
    load_plugins(args)
    return args.func(args, out, err)
