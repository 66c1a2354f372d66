"""Traces and scenarios to files: CSV, NPZ and JSON, written atomically, read back exactly.

Every format holds, per run, the time vector ``t`` (n,) and every signal of
:data:`ftsmc.core.layout.SIGNALS` as an (n, channels) array; :func:`load_traces` returns
``{run label: {"t": t, signal name: array}}`` for all three.

* CSV: one file, a ``run`` column (the label), ``t``, then one column per signal and channel
  (``x1_1, x1_2, ...``, channels counted from 1). Floats are written with ``repr``, which
  Python reads back to the same bits.
* NPZ: arrays ``run{i}/t`` and ``run{i}/{signal}`` plus ``runs``, a JSON string with the labels
  and run details.
* JSON: ``{"format": "ftsmc-traces", "runs": [{"label", ..., "t": [...], "signals": {...}}]}``;
  NaN is written as null and +-inf as the strings "Infinity" / "-Infinity" (strict JSON has
  neither).

Duplicate labels get a `` (2)``, `` (3)`` suffix so that no run is lost on the way back.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .layout import SIGNALS
from .scenario import Scenario, scenario_to_dict
from .trace import Trace

FORMAT = "ftsmc-traces"
VERSION = 1
EXTENSIONS = (".csv", ".npz", ".json")


class ExportError(ValueError):
    """A trace file that cannot be written or read; the message is one line naming the file."""


# ---------------------------------------------------------------------------------------------
# Atomic writes


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same directory and ``os.replace``.

    A reader never sees a half-written file, and a failed write leaves any old file in place.
    """
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    except OSError as exc:
        # Name the file the caller asked for, not the temporary one.
        raise OSError(exc.errno, exc.strerror, str(p)) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; give the file the mode a plain open() would have.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """UTF-8 text version of :func:`write_bytes_atomic`."""
    write_bytes_atomic(path, text.encode("utf-8"))


def scenario_to_json(sc: Scenario) -> str:
    """The scenario as preset-file JSON (loads back with :func:`ftsmc.core.scenario.load_scenario`)."""
    return json.dumps(scenario_to_dict(sc), indent=2, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------------------------
# Writing


def _labels(traces: Sequence[Trace]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for tr in traces:
        n = seen.get(tr.label, 0) + 1
        seen[tr.label] = n
        out.append(tr.label if n == 1 else f"{tr.label} ({n})")
    return out


def _check(traces: Sequence[Trace]) -> int:
    if not traces:
        raise ExportError("traces: nothing to export; expected at least one run")
    channels = {tr.channels for tr in traces}
    if len(channels) != 1:
        raise ExportError(f"traces: runs with different channel counts {sorted(channels)} cannot share a file")
    return channels.pop()


def _columns(nc: int) -> list[str]:
    return ["run", "t"] + [f"{name}_{c + 1}" for name in SIGNALS for c in range(nc)]


def traces_to_csv(traces: Sequence[Trace]) -> str:
    """All runs in one CSV table; see the module docstring for the columns."""
    nc = _check(traces)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_columns(nc))
    for label, tr in zip(_labels(traces), traces):
        table = np.column_stack([tr.t] + [tr[name] for name in SIGNALS])
        for row in table.tolist():
            w.writerow([label] + [repr(x) for x in row])
    return buf.getvalue()


def _run_info(label: str, tr: Trace) -> dict[str, Any]:
    return {
        "label": label,
        "controller": tr.controller,
        "observer": tr.observer,
        "x0": list(tr.x0),
        "channels": tr.channels,
        "dt": tr.dt,
        "status": tr.status,
        "message": tr.message,
    }


def traces_to_npz_bytes(traces: Sequence[Trace]) -> bytes:
    """All runs as a compressed ``.npz`` archive (no pickled objects)."""
    _check(traces)
    labels = _labels(traces)
    arrays: dict[str, np.ndarray] = {"runs": np.array(json.dumps([_run_info(l, tr) for l, tr in zip(labels, traces)]))}
    for i, tr in enumerate(traces):
        arrays[f"run{i}/t"] = np.asarray(tr.t)
        for name in SIGNALS:
            arrays[f"run{i}/{name}"] = np.asarray(tr[name])
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


_INF_TEXT = {math.inf: "Infinity", -math.inf: "-Infinity"}


def _json_array(a: np.ndarray) -> list:
    data = a.tolist()
    if np.isfinite(a).all():
        return data
    # Strict JSON has no NaN or inf: NaN becomes null, inf a string the loader maps back.
    def fix(v: Any) -> Any:
        if isinstance(v, list):
            return [fix(x) for x in v]
        if math.isnan(v):
            return None
        return _INF_TEXT.get(v, v)

    return fix(data)


def traces_to_json(traces: Sequence[Trace]) -> str:
    """All runs as strict JSON; see the module docstring for the layout."""
    _check(traces)
    runs = []
    for label, tr in zip(_labels(traces), traces):
        run = _run_info(label, tr)
        run["t"] = _json_array(np.asarray(tr.t))
        run["signals"] = {name: _json_array(np.asarray(tr[name])) for name in SIGNALS}
        runs.append(run)
    return json.dumps({"format": FORMAT, "version": VERSION, "runs": runs}, allow_nan=False)


def trace_format(path: str | Path) -> str:
    """The trace format ``path`` asks for: ``.csv``, ``.npz`` or ``.json``; :class:`ExportError` otherwise."""
    ext = Path(path).suffix.lower()
    if ext not in EXTENSIONS:
        raise ExportError(f"{path}: unknown trace file extension {ext or '(none)'!r}; expected one of {', '.join(EXTENSIONS)}")
    return ext


def write_traces(path: str | Path, traces: Sequence[Trace]) -> None:
    """Write traces to ``path`` atomically, in the format its extension names (.csv, .npz, .json)."""
    ext = trace_format(path)
    if ext == ".csv":
        write_text_atomic(path, traces_to_csv(traces))
    elif ext == ".npz":
        write_bytes_atomic(path, traces_to_npz_bytes(traces))
    else:
        write_text_atomic(path, traces_to_json(traces))


# ---------------------------------------------------------------------------------------------
# Reading


#: The signals of files written before the real loop added u_cmd (whose u was then also the command).
_BEFORE_U_CMD = tuple(n for n in SIGNALS if n != "u_cmd")


def _with_u_cmd(run: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    if "u_cmd" not in run:
        run["u_cmd"] = run["u"].copy()
    return run


def _load_csv(path: Path) -> dict[str, dict[str, np.ndarray]]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = csv.reader(fh)
        header = next(rows, None)
        names = SIGNALS
        if header and header[:2] == ["run", "t"] and (len(header) - 2) % len(SIGNALS) \
                and not (len(header) - 2) % len(_BEFORE_U_CMD) and "u_cmd_1" not in header:
            names = _BEFORE_U_CMD
        if not header or header[:2] != ["run", "t"] or (len(header) - 2) % len(names):
            raise ExportError(f"{path}: not an ftsmc trace CSV (expected columns run, t, x1_1, ...)")
        nc = (len(header) - 2) // len(names)
        expected = ["run", "t"] + [f"{name}_{c + 1}" for name in names for c in range(nc)]
        if header != expected:
            raise ExportError(f"{path}: unexpected columns; expected {', '.join(_columns(nc)[:4])}, ...")
        grouped: dict[str, list[list[float]]] = {}
        for lineno, row in enumerate(rows, start=2):
            if len(row) != len(header):
                raise ExportError(f"{path}: line {lineno} has {len(row)} fields; expected {len(header)}")
            grouped.setdefault(row[0], []).append([float(x) for x in row[1:]])
    out = {}
    for label, values in grouped.items():
        table = np.array(values, dtype=np.float64)
        run = {"t": table[:, 0].copy()}
        for i, name in enumerate(names):
            run[name] = np.ascontiguousarray(table[:, 1 + i * nc: 1 + (i + 1) * nc])
        out[label] = _with_u_cmd(run)
    return out


def _load_npz(path: Path) -> dict[str, dict[str, np.ndarray]]:
    with np.load(path, allow_pickle=False) as z:
        if "runs" not in z.files:
            raise ExportError(f"{path}: not an ftsmc trace archive (no 'runs' entry)")
        info = json.loads(str(z["runs"]))
        return {
            run["label"]: _with_u_cmd({"t": z[f"run{i}/t"], **{name: z[f"run{i}/{name}"] for name in SIGNALS
                                                              if name != "u_cmd" or f"run{i}/u_cmd" in z.files}})
            for i, run in enumerate(info)
        }


_INF_BACK = {"Infinity": math.inf, "-Infinity": -math.inf, None: math.nan}


def _from_json(values: Iterable) -> np.ndarray:
    def fix(v: Any) -> Any:
        if isinstance(v, list):
            return [fix(x) for x in v]
        return _INF_BACK.get(v, v) if v is None or isinstance(v, str) else v

    return np.array(fix(list(values)), dtype=np.float64)


def _load_json(path: Path) -> dict[str, dict[str, np.ndarray]]:
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ExportError(f"{path}: not an ftsmc trace JSON (expected \"format\": \"{FORMAT}\")")
    out = {}
    for run in data["runs"]:
        arrays = {"t": _from_json(run["t"])}
        for name in SIGNALS:
            if name == "u_cmd" and name not in run["signals"]:
                continue
            arrays[name] = _from_json(run["signals"][name]).reshape(len(arrays["t"]), int(run["channels"]))
        out[run["label"]] = _with_u_cmd(arrays)
    return out


def load_traces(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read a file written by :func:`write_traces`: run label -> {"t": (n,), signal: (n, channels)}."""
    p = Path(path)
    ext = trace_format(p)
    try:
        if ext == ".csv":
            return _load_csv(p)
        if ext == ".npz":
            return _load_npz(p)
        return _load_json(p)
    except OSError as exc:
        raise ExportError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except (KeyError, ValueError, json.JSONDecodeError) as exc:
        if isinstance(exc, ExportError):
            raise
        raise ExportError(f"{p}: malformed trace file ({type(exc).__name__}: {exc})") from None
