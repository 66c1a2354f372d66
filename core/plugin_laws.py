"""A plug-in law's functions as the kernel and the views call them.

The user writes, with numba's ``@njit``, the law on one channel (docs/plugins.md)::

    surface(e1, g)       -> (sigma(e1), sigma'(e1)): the sliding variable is s = e2 + sigma(e1)
    reaching(s, w, g)    -> r(s, w): the reaching law, s' = -r
    state_rate(s, w, g)  -> w': the rate of the law's one state row (optional)

with ``g`` the tuple of the law's gains in the order it declares them. The kernel's equivalent
control is the same for every law: u makes e2' = x_d'' - D_hat - sigma'(e1) e2 - r for the nominal
model, so that s' = -r when the model is exact and the observer has D (core/kernel.py). That is why
the surface must have the form e2 + sigma(e1): the built-in surfaces (15), (56), (58) and the
linear one all do.

:func:`kernel_helpers` builds the three helpers a plug-in law's copy of the kernel binds in place
of the built-ins' (``_surface``, ``_reaching``, ``_law_state_rate``) and the ``gains_of`` that
also reads the law's gain rows of G; :class:`Evaluator` evaluates a law (built-in or plug-in) from
Python, for the phase view's surface curve and the verdict's sampled-law checks; :func:`check`
compiles and evaluates the user's functions once, so a mistake is one line at registration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from .controllers import reaching, surface
from .laws import Law
from .layout import N_GAINS, coeffs_of, gains_of
from .plant_types import PlantError
from .plugin_dynamics import inlined

__all__ = ["LawFunctions", "Evaluator", "kernel_helpers", "check"]


@dataclass(frozen=True)
class LawFunctions:
    """A plug-in law's user functions and the rows of G its gains sit at."""

    surface: Any
    reaching: Any
    state_rate: Any | None
    #: The law's gains, in the order its functions read them from ``g``.
    gains: tuple[str, ...]
    #: Their rows of G (core/model.py's ``gain_row``), fixed for the process.
    rows: tuple[int, ...]
    #: The law's own (jitted for inlining) copies, built once.
    _own: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def functions(self) -> tuple[tuple[str, Any], ...]:
        """(role, function) of every function the user gave."""
        out = [("surface", self.surface), ("reaching", self.reaching)]
        if self.state_rate is not None:
            out.append(("state_rate", self.state_rate))
        return tuple(out)

    def own(self, role: str) -> Any:
        """The user's function ``role`` compiled for inlining into the kernel."""
        got = self._own.get(role)
        if got is None:
            got = self._own[role] = inlined(getattr(self, role))
        return got


def _appending(head: Any, item: Any) -> Any:
    """``x -> head(x) + (item(x),)``, jitted for inlining: a tuple's length is part of its type,
    so a reader of n values is n such steps (LLVM folds them into n loads)."""
    def step(G, c):  # noqa: ANN001, ANN202 - numba infers the types
        return head(G, c) + (item(G, c),)

    return njit(error_model="numpy", forceinline=True)(step)


def _row_reader(row: int) -> Any:
    """``(G, c) -> G[row, c]``."""
    def read(G, c):  # noqa: ANN001, ANN202
        return G[row, c]

    return njit(error_model="numpy", forceinline=True)(read)


def _tuple_item(i: int) -> Any:
    """``(g, c) -> g[i]`` (c unused: the same shape as :func:`_row_reader`)."""
    def item(g, c):  # noqa: ANN001, ANN202
        return g[i]

    return njit(error_model="numpy", forceinline=True)(item)


@njit(error_model="numpy", forceinline=True)
def _empty(x, c):  # noqa: ANN001, ANN202
    return ()


def _reader(items: list[Any], first: Any = _empty) -> Any:
    """``(x, c) -> first(x, c) + (items[0](x, c), items[1](x, c), ...)``."""
    out = first
    for item in items:
        out = _appending(out, item)
    return out


def kernel_helpers(x: Law) -> dict[str, Any]:
    """The globals a copy of the kernel binds for plug-in law ``x`` (core/kernel.py's ``kernel_for``).

    ``gains_of`` gives the built-in gains' tuple followed by the law's own gains (from their rows
    of G; the observer reads the built-in entries of the same tuple); the law's helpers take the
    law's gains from its tail, in the law's order.
    """
    fns: LawFunctions = x.functions
    n = len(fns.rows)
    gains_ext = _reader([_row_reader(r) for r in fns.rows], first=gains_of)
    pick = _reader([_tuple_item(N_GAINS + i) for i in range(n)])
    own_surface, own_reaching = fns.own("surface"), fns.own("reaching")

    def _surface(ctrl, e1, e2, g, k):  # noqa: ANN001, ANN202
        sg, dsg = own_surface(e1, pick(g, 0))
        return e2 + float(sg), float(dsg), 0.0

    def _reaching(ctrl, s, g, reaching_printed, w):  # noqa: ANN001, ANN202
        return float(own_reaching(s, w, pick(g, 0)))

    jit = njit(error_model="numpy", forceinline=True)
    out = {"gains_of": gains_ext, "_surface": jit(_surface), "_reaching": jit(_reaching),
           # every bit: the copy runs this law only, and its code must not depend on the law's id (a
           # reloaded law, or a Dask worker that registered others first, gets another id and
           # would otherwise miss the cached kernel)
           "STATEFUL_LAWS": -1 if fns.state_rate is not None else 0}
    if fns.state_rate is not None:
        own_rate = fns.own("state_rate")

        def _law_state_rate(ctrl, s, w, g):  # noqa: ANN001, ANN202
            return float(own_rate(s, w, pick(g, 0)))

        out["_law_state_rate"] = jit(_law_state_rate)
    return out


class Evaluator:
    """One law on one channel of packed gains, evaluated from Python with the kernel's own functions.

    ``surface(e1, e2)`` gives (s, n_a, n_b) as core/controllers.py's ``surface``; ``reaching(s,
    printed, w)`` the reaching law r (s' = -r).
    """

    def __init__(self, x: Law, G: np.ndarray, K: np.ndarray, c: int) -> None:
        self.law = x
        if x.builtin:
            self._g, self._k = gains_of(G, c), coeffs_of(K, c)
        else:
            fns: LawFunctions = x.functions
            self._g = tuple(float(G[r, c]) for r in fns.rows)

    def surface(self, e1: float, e2: float) -> tuple[float, float, float]:
        if self.law.builtin:
            s, n_a, n_b = surface(self.law.id, e1, e2, self._g, self._k)
            return float(s), float(n_a), float(n_b)
        sg, dsg = self.law.functions.surface(e1, self._g)
        return e2 + float(sg), float(dsg), 0.0

    def reaching(self, s: float, printed: bool = False, w: float = 0.0) -> float:
        if self.law.builtin:
            return float(reaching(self.law.id, s, self._g, printed, w))
        return float(self.law.functions.reaching(s, w, self._g))


def _first_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:300] + ("..." if len(text) > 300 else "")


def check(name: str, fns: LawFunctions, defaults: tuple[float, ...], source: str) -> None:
    """Compile and evaluate the user's functions at e1, s = +-0.5 (w = 0) with the trial gains
    ``defaults`` (core/plugins.py: the defaults, a valid value for a required built-in gain);
    raise one :class:`PlantError` line naming ``source`` and the function on the first problem."""
    where = f"{source}: law {name!r}"
    g = tuple(float(v) for v in defaults)
    for role, _ in fns.functions:
        for point in (0.5, -0.5):
            args = (point, g) if role == "surface" else (point, 0.0, g)
            try:
                value = fns.own(role)(*args)
            except Exception as exc:  # noqa: BLE001 - numba's typing errors, the user's own exceptions
                what = "numba cannot compile it" if type(exc).__module__.startswith("numba") else type(exc).__name__
                raise PlantError(f"{where}: {role}: {what}: {_first_line(exc)}") from None
            values = value if role == "surface" else (value,)
            if role == "surface" and (not isinstance(value, tuple) or len(value) != 2):
                n = len(value) if isinstance(value, tuple) else type(value).__name__
                raise PlantError(f"{where}: surface returned {n} value(s); expected a tuple (sigma(e1), sigma'(e1))")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                raise PlantError(f"{where}: {role} returned {value!r}; expected {'numbers' if role == 'surface' else 'a number'}")
            if not all(math.isfinite(v) for v in values):
                at = "e1" if role == "surface" else "s"
                raise PlantError(f"{where}: {role} is not finite at {at} = {point} with the default gains: {value}")
