"""Gain maps: a metric over a grid of two parameters, one batch (:mod:`ftsmc.core.batch`).

An axis is ``NAME=LO:HI:N[:log]`` with NAME spelled as for ``--set`` (``alpha2``, ``alpha4[1]``,
``plant.params.m2``, ``disturbance.amp``, ...): N values from LO to HI, evenly spaced or, with
``:log``, geometrically. Every value of both axes is checked against the validator before anything
runs (:func:`check_axis`), so a range that leaves a gain's valid interval is refused up front.

The grid's variants are ordered row by row: cell (iy, ix) is variant ``iy * nx + ix``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .batch import BATCH_STEP_BUDGET, BatchError, BatchResult, assignments_of, format_value, run_batch
from .model import Scenario
from .names import split_axis, split_joint
from .names import tokens as name_tokens
from .overrides import apply_overrides
from .scenario import ScenarioError, over_budget, scenario_to_dict

__all__ = ["MAX_AXIS_POINTS", "Axis", "MapResult", "check_axis", "coarse_cells", "current_value", "parse_axis", "run_map",
           "run_map_refined"]

#: Largest number of values on one axis.
MAX_AXIS_POINTS = 200

@dataclass(frozen=True)
class Axis:
    """One axis of a map: ``n`` values of ``name`` from ``lo`` to ``hi`` (geometric if ``log``).

    Attributes
    ----------
    name : str
        A ``--set`` name: a gain (``alpha2``, one joint: ``alpha4[1]``) or a field (``dt``, ...).
    lo, hi : float
        The first and the last value.
    n : int
        How many values (2 to :data:`MAX_AXIS_POINTS`).
    log : bool
        Geometric spacing instead of linear.

    Examples
    --------
    >>> import ftsmc
    >>> ax = ftsmc.Axis("beta2", 0.1, 10.0, 3, log=True)
    >>> ax.values.tolist(), ax.text()
    ([0.1, 1.0, 10.0], 'beta2=0.1:10.0:3:log')
    """

    name: str
    lo: float
    hi: float
    n: int
    log: bool = False

    @property
    def values(self) -> np.ndarray:
        if self.log:
            return np.geomspace(self.lo, self.hi, self.n)
        return np.linspace(self.lo, self.hi, self.n)

    def text(self) -> str:
        return f"{self.name}={format_value(self.lo)}:{format_value(self.hi)}:{self.n}" + (":log" if self.log else "")


def parse_axis(text: str, flag: str = "--x") -> Axis:
    """Read ``NAME=LO:HI:N[:log]``; one-line :class:`ScenarioError` on anything else.

    Parameters
    ----------
    text : str
        As after ``ftsmc map --x``: ``alpha2=0.5:4:40``, ``beta2=0.1:10:30:log``.
    flag : str, optional
        The option named in the error message.

    Returns
    -------
    Axis
        Not yet checked against a scenario (:func:`run_map` does that).

    Raises
    ------
    ScenarioError
        Bad syntax, LO >= HI, non-finite ends, or N outside 2 to :data:`MAX_AXIS_POINTS`.

    Examples
    --------
    >>> import ftsmc
    >>> ftsmc.parse_axis("alpha2=1:4:3")
    Axis(name='alpha2', lo=1.0, hi=4.0, n=3, log=False)
    >>> ftsmc.parse_axis("alpha2=4:1:3")
    Traceback (most recent call last):
    ...
    ftsmc.core.scenario.ScenarioError: --x: 'alpha2=4:1:3'; expected LO < HI
    """
    parts = split_axis(text)
    if parts is None:
        raise ScenarioError(f"{flag}: {text!r}; expected NAME=LO:HI:N[:log], e.g. alpha2=0.5:4:40 or beta2=0.1:10:30:log")
    name, lo_s, hi_s, n_s, scale = parts
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise ScenarioError(f"{flag}: {text!r}; LO and HI must be numbers") from None
    try:
        n = int(n_s)
    except ValueError:
        raise ScenarioError(f"{flag}: {text!r}; N must be a whole number") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ScenarioError(f"{flag}: {text!r}; LO and HI must be finite")
    if not lo < hi:
        raise ScenarioError(f"{flag}: {text!r}; expected LO < HI")
    if not 2 <= n <= MAX_AXIS_POINTS:
        raise ScenarioError(f"{flag}: {text!r}; expected 2 <= N <= {MAX_AXIS_POINTS}")
    if scale not in (None, "log"):
        raise ScenarioError(f"{flag}: {text!r}; the optional fourth part is 'log'")
    if scale == "log" and lo <= 0:
        raise ScenarioError(f"{flag}: {text!r}; a log axis needs LO > 0")
    return Axis(name, lo, hi, n, scale == "log")


def check_axis(sc: Scenario, axis: Axis, flag: str = "--x") -> list[Scenario]:
    """Every value of ``axis`` through the validator; the first refused one is a one-line error."""
    out = []
    for v in axis.values:
        try:
            out.append(apply_overrides(sc, [f"{axis.name}={format_value(v)}"]))
        except ScenarioError as exc:
            raise ScenarioError(f"{flag} {axis.text()}: {exc}") from None
    return out


def map_steps(sc: Scenario, xs: list[Scenario], ys: list[Scenario]) -> int:
    """Kernel steps of one run over the grid, from each axis value's dt and t_final (no grid built)."""
    total = 0
    for y in ys:
        for x in xs:
            dt = x.dt if x.dt != sc.dt else y.dt
            t_final = x.t_final if x.t_final != sc.t_final else y.t_final
            total += int(round(t_final / dt)) + 1
    return total


def current_value(sc: Scenario, name: str) -> float | None:
    """The number ``name`` has in ``sc`` (a gain: its first joint unless indexed), or None."""
    gain, joint = split_joint(name)
    if name in sc.gains:
        return float(sc.gains[name][0])
    if joint is not None and gain in sc.gains and joint < sc.channels:
        return float(sc.gains[gain][joint])
    d: Any = scenario_to_dict(sc)
    head, _, field = name.partition(".")
    if head in ("disturbance", "desired") and field in ("amp", "freq_hz", "phase", "rate"):
        terms = [t for ch in d[head] for t in ch]
        return float(terms[0].get(field, 0.0)) if terms else None
    try:
        for tok in name_tokens(name):
            d = d[tok]
    except (ScenarioError, KeyError, IndexError, TypeError):
        return None
    return float(d) if isinstance(d, (int, float)) and not isinstance(d, bool) else None


@dataclass(frozen=True)
class MapResult:
    """A batch over the grid of ``x`` by ``y`` (cell (iy, ix) is variant iy * nx + ix).

    Attributes
    ----------
    x, y : Axis
        The axes; ``shape`` is ``(y.n, x.n)``.
    batch : BatchResult
        The batch behind the grid, one variant per cell.

    Examples
    --------
    >>> import ftsmc
    >>> m = ftsmc.run_map(ftsmc.load("vdp-test1", t_final=1.0), ftsmc.parse_axis("alpha2=1:4:3"),
    ...                   ftsmc.parse_axis("beta2=1:8:2", "--y"), run="NFNTSMC")
    >>> m.shape, m.grid("bound_total").shape, m.cell_status()[0].tolist()
    ((2, 3), (2, 3), ['ok', 'ok', 'ok'])
    >>> next(m.rows())["ix"], next(m.rows())["iy"]
    (0, 0)
    """

    x: Axis
    y: Axis
    batch: BatchResult

    @property
    def shape(self) -> tuple[int, int]:
        return self.y.n, self.x.n

    def grid(self, metric: str, run: int | str = 0, channel: int | None = None) -> np.ndarray:
        """``metric`` on the grid, (ny, nx); ``channel`` None gives the largest over the channels
        (NaN if any channel is NaN: the slowest joint decides whether a cell settled)."""
        v = self.batch.value(metric, run)
        v = v.max(axis=1) if channel is None else v[:, channel]
        return v.reshape(self.shape)

    def cell_status(self, run: int | str = 0) -> np.ndarray:
        """``ok`` / ``diverged`` / ``refused`` per cell, (ny, nx)."""
        return self.batch.status[:, self.batch.run_index(run)].reshape(self.shape)

    def categories(self, metric: str, run: int | str = 0) -> np.ndarray:
        """Per cell, (ny, nx): 0 scored, 1 never (an ok run without a value), 2 diverged, 3 refused."""
        status = self.cell_status(run)
        cat = np.where(np.isfinite(self.grid(metric, run)), 0, 1)
        cat[status == "diverged"] = 2
        cat[status == "refused"] = 3
        return cat

    def summary(self, metrics: Sequence[str], run: int | str = 0) -> dict[str, dict[str, Any]]:
        """Per metric: the cells scored, never, diverged and refused, and the scored range (None if none)."""
        out: dict[str, dict[str, Any]] = {}
        for m in metrics:
            cat = self.categories(m, run)
            z = self.grid(m, run)[cat == 0]
            out[m] = {"scored": int((cat == 0).sum()), "never": int((cat == 1).sum()),
                      "diverged": int((cat == 2).sum()), "refused": int((cat == 3).sum()),
                      "min": float(z.min()) if z.size else None, "max": float(z.max()) if z.size else None}
        return out

    def report(self, metrics: Sequence[str] = (), files: Sequence[str | Path] = ()) -> dict[str, Any]:
        """The map as the report ``ftsmc map --json`` prints: the grid, the cells that diverged or
        were refused, the batch's cost, :meth:`summary` of ``metrics`` and the ``files`` written.
        A map simulates one run (:func:`run_map`), so its first is the one reported."""
        status = self.cell_status()
        b = self.batch
        return {"preset": b.base.name, "run": b.runs[0], "x": self.x.text(), "y": self.y.text(),
                "cells": self.x.n * self.y.n, "diverged": int((status == "diverged").sum()),
                "refused": int((status == "refused").sum()), "steps": b.steps, "elapsed_s": round(b.elapsed, 3),
                "scheduler": b.scheduler, "metrics": self.summary(metrics), "files": [str(f) for f in files]}

    def rows(self):
        """The batch's tidy rows with the cell's ``ix``, ``iy`` in front."""
        nx = self.x.n
        for row in self.batch.rows():
            i = row["variant"]
            yield {"ix": i % nx, "iy": i // nx, **row}


def _check_map(sc: Scenario, x: Axis, y: Axis, budget: int) -> None:
    """Two different axes, each value valid, the grid's steps within ``budget``: one-line errors."""
    if x.name == y.name:
        raise ScenarioError(f"--y: {y.name} is already the x axis; expected two different names")
    steps = map_steps(sc, check_axis(sc, x, "--x"), check_axis(sc, y, "--y"))
    if steps > budget:
        # checked here too, before run_batch validates every cell: a huge grid fails at once
        raise BatchError(f"the map asks for too many steps ({x.n} x {y.n} cells): {over_budget(steps, budget)}; "
                         "fewer cells, a shorter t_final or a larger dt")


def map_variants(x: Axis, y: Axis) -> list[dict[str, float]]:
    return [{x.name: float(vx), y.name: float(vy)} for vy in y.values for vx in x.values]


def run_map(sc: Scenario, x: Axis, y: Axis, *, run: int | str = 0, **batch_kwargs: Any) -> MapResult:
    """Check both axes, then simulate every cell's ``run`` (keywords go to :func:`run_batch`).

    Parameters
    ----------
    sc : Scenario
        The scenario every cell modifies.
    x, y : Axis
        Two different names, each a gain or field of ``sc`` (from :func:`parse_axis`).
    run : int or str, optional
        The run of ``sc`` simulated in every cell, by index or label.
    **batch_kwargs
        ``workers``, ``scheduler``, ``progress``, ``cancel``, ``max_steps``, ... of :func:`run_batch`.

    Returns
    -------
    MapResult
        The grid of every metric and bound.

    Raises
    ------
    ScenarioError
        The same name twice, or a name ``sc`` does not have.
    BatchError
        More steps than ``max_steps`` (checked before anything runs).

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=2.0)
    >>> m = ftsmc.run_map(sc, ftsmc.parse_axis("alpha2=1:4:3"), ftsmc.parse_axis("beta2=0.1:10:3:log", "--y"))
    >>> m.grid("bound_total").round(3)       # T (47): rows beta2, columns alpha2
    array([[8.02 , 4.759, 3.681],
           [3.349, 2.655, 2.322],
           [1.446, 1.42 , 1.398]])
    """
    _check_map(sc, x, y, batch_kwargs.get("max_steps", BATCH_STEP_BUDGET))
    return MapResult(x, y, run_batch(sc, map_variants(x, y), runs=[run], **batch_kwargs))


def coarse_cells(nx: int, ny: int) -> np.ndarray:
    """Whether each cell (iy, ix) of an ny x nx grid is in the coarse pass: every other row and
    column, the last ones included, so the coarse map spans the whole grid."""
    def take(n: int) -> np.ndarray:
        keep = np.arange(n) % 2 == 0
        keep[-1] = True
        return keep

    return take(ny)[:, None] & take(nx)[None, :]


def _nearest_coarse(keep: np.ndarray) -> np.ndarray:
    """For each cell of the grid, the flat index of a coarse cell next to it (itself if coarse)."""
    ny, nx = keep.shape
    rows, cols = np.flatnonzero(keep.any(axis=1)), np.flatnonzero(keep.any(axis=0))
    iy = rows[np.abs(np.arange(ny)[:, None] - rows[None, :]).argmin(axis=1)]
    ix = cols[np.abs(np.arange(nx)[:, None] - cols[None, :]).argmin(axis=1)]
    return (iy[:, None] * nx + ix[None, :]).ravel()


def _merged(base: Scenario, texts: list[tuple[str, ...]], parts: Sequence[tuple[np.ndarray, BatchResult]]) -> BatchResult:
    """One batch of the grid's variants from batches of some of them (``parts``: the variant indices of each)."""
    first = parts[0][1]
    n = len(texts)
    status = np.full((n, len(first.runs)), "refused", dtype=object)
    reason = np.full(status.shape, "", dtype=object)
    values = np.full((n, *first.values.shape[1:]), np.nan)
    for idx, b in parts:
        status[idx], reason[idx], values[idx] = b.status, b.reason, b.values
    return BatchResult(base=base, variants=tuple(texts), runs=first.runs, status=status, reason=reason, values=values,
                       steps=sum(b.steps for _, b in parts), elapsed=sum(b.elapsed for _, b in parts),
                       scheduler=first.scheduler, metric_names=first.metric_names, run_indices=first.run_indices)


def run_map_refined(
    sc: Scenario, x: Axis, y: Axis, *, run: int | str = 0, on_coarse: Callable[[MapResult], None] | None = None,
    **batch_kwargs: Any,
) -> MapResult:
    """:func:`run_map` in two passes: the coarse cells (:func:`coarse_cells`, about a quarter), then the rest.

    After the first pass ``on_coarse`` gets the whole grid drawn from it: each cell not yet simulated
    shows its nearest coarse cell's values (its variant text says the cell's own gains). The result
    is the full map, every cell's values equal to :func:`run_map`'s (each cell is simulated once, by
    the same engine); ``progress`` counts both passes' variants as one. Keywords go to
    :func:`~ftsmc.core.batch.run_batch` (``progress``, ``cancel``, ...).
    """
    _check_map(sc, x, y, batch_kwargs.get("max_steps", BATCH_STEP_BUDGET))
    variants = map_variants(x, y)
    texts = [assignments_of(v) for v in variants]
    keep = coarse_cells(x.n, y.n).ravel()
    first, rest = np.flatnonzero(keep), np.flatnonzero(~keep)
    progress = batch_kwargs.pop("progress", None)
    total = len(variants)

    def shifted(offset: int):
        if progress is None:
            return None
        return lambda done, _n: progress(offset + done, total)

    coarse = run_batch(sc, [variants[i] for i in first], runs=[run], progress=shifted(0), **batch_kwargs)
    if on_coarse is not None:
        near = _nearest_coarse(keep.reshape(y.n, x.n))
        where = np.full(total, -1)
        where[first] = np.arange(first.size)
        drawn = _merged(sc, texts, [(np.arange(total), _take(coarse, where[near]))])
        on_coarse(MapResult(x, y, drawn))
    if rest.size == 0:
        return MapResult(x, y, _merged(sc, texts, [(first, coarse)]))
    fine = run_batch(sc, [variants[i] for i in rest], runs=[run], progress=shifted(first.size), **batch_kwargs)
    return MapResult(x, y, _merged(sc, texts, [(first, coarse), (rest, fine)]))


def _take(b: BatchResult, idx: np.ndarray) -> BatchResult:
    """The batch's variants at ``idx`` (repeats allowed), as a batch."""
    return BatchResult(base=b.base, variants=tuple(b.variants[i] for i in idx), runs=b.runs, status=b.status[idx],
                       reason=b.reason[idx], values=b.values[idx], steps=b.steps, elapsed=b.elapsed,
                       scheduler=b.scheduler, metric_names=b.metric_names, run_indices=b.run_indices)
