"""A plug-in plant's dynamics as the kernel calls them: jitted adapters around the user's functions.

The user writes, with numba's ``@njit``, either the control-affine form of (1) in
core/plant_types.py::

    drift(q, dq, p)    -> f(q, q'), a tuple of one value per channel
    input_gain(q, p)   -> B(q), a tuple of channels² values, row by row

or the mechanism form ``M(q) q'' + h(q, q') = u + d``::

    mass(q, p)         -> M(q), a tuple of channels² values, row by row
    bias(q, dq, p)     -> h(q, q'), a tuple of one value per channel

with ``q`` and ``dq`` tuples of one float per channel and ``p`` the tuple of the declared
parameters, in order. :func:`affine` and :func:`mechanism` wrap them into the two adapters of
:class:`~ftsmc.core.plant_types.Dynamics` (acceleration from input, input from acceleration) on
the kernel's two scalar slots, recompiled with ``forceinline`` (the kernel's own helpers are, see
core/kernel.py's ``_llvm_inlined``) so that a plug-in step costs what the built-in's does.

:func:`check` compiles and evaluates them once at the plant's initial state and turns every
failure (numba cannot compile, a result of the wrong length, NaN) into one line naming the file
and the function.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

from .plant_types import Dynamics, PlantError

__all__ = ["affine", "mechanism", "check", "inlined"]


def inlined(fn: Any) -> Any:
    """``fn`` (a numba dispatcher or a plain function) compiled for inlining into the kernel."""
    py = getattr(fn, "py_func", fn)
    return njit(error_model="numpy", forceinline=True)(py)


def _need(kind: str, role: str, fn: Any) -> None:
    if not callable(fn):
        raise PlantError(f"plant {kind!r}: {role} is {type(fn).__name__}; expected a function (numba's @njit)")


def affine(kind: str, channels: int, n_params: int, drift: Any, input_gain: Any) -> Dynamics:
    """Adapters for ``q'' = f(q, q') + B(q) u`` from ``drift`` (f) and ``input_gain`` (B)."""
    _need(kind, "drift", drift)
    _need(kind, "input_gain", input_gain)
    f, b = inlined(drift), inlined(input_gain)
    if channels == 1:
        def accel(q1, q2, dq1, dq2, u1, u2, p):  # noqa: ANN001, ANN202 - numba infers the types
            return f((q1,), (dq1,), p)[0] + b((q1,), p)[0] * u1, 0.0

        def control(q1, q2, dq1, dq2, a1, a2, p):  # noqa: ANN001, ANN202
            return (a1 - f((q1,), (dq1,), p)[0]) / b((q1,), p)[0], 0.0
    else:
        def accel(q1, q2, dq1, dq2, u1, u2, p):  # noqa: ANN001, ANN202
            fq = f((q1, q2), (dq1, dq2), p)
            bq = b((q1, q2), p)
            return fq[0] + bq[0] * u1 + bq[1] * u2, fq[1] + bq[2] * u1 + bq[3] * u2

        def control(q1, q2, dq1, dq2, a1, a2, p):  # noqa: ANN001, ANN202
            fq = f((q1, q2), (dq1, dq2), p)
            bq = b((q1, q2), p)
            r1, r2 = a1 - fq[0], a2 - fq[1]
            det = bq[0] * bq[3] - bq[1] * bq[2]
            return (bq[3] * r1 - bq[1] * r2) / det, (bq[0] * r2 - bq[2] * r1) / det
    return Dynamics(inlined(accel), inlined(control), n_params, (("drift", drift), ("input_gain", input_gain)))


def mechanism(kind: str, channels: int, n_params: int, mass: Any, bias: Any) -> Dynamics:
    """Adapters for ``M(q) q'' + h(q, q') = u`` from ``mass`` (M) and ``bias`` (h)."""
    _need(kind, "mass", mass)
    _need(kind, "bias", bias)
    m, h = inlined(mass), inlined(bias)
    if channels == 1:
        def accel(q1, q2, dq1, dq2, u1, u2, p):  # noqa: ANN001, ANN202
            return (u1 - h((q1,), (dq1,), p)[0]) / m((q1,), p)[0], 0.0

        def control(q1, q2, dq1, dq2, a1, a2, p):  # noqa: ANN001, ANN202
            return m((q1,), p)[0] * a1 + h((q1,), (dq1,), p)[0], 0.0
    else:
        def accel(q1, q2, dq1, dq2, u1, u2, p):  # noqa: ANN001, ANN202
            mq = m((q1, q2), p)
            hq = h((q1, q2), (dq1, dq2), p)
            r1, r2 = u1 - hq[0], u2 - hq[1]
            det = mq[0] * mq[3] - mq[1] * mq[2]
            return (mq[3] * r1 - mq[1] * r2) / det, (mq[0] * r2 - mq[2] * r1) / det

        def control(q1, q2, dq1, dq2, a1, a2, p):  # noqa: ANN001, ANN202
            mq = m((q1, q2), p)
            hq = h((q1, q2), (dq1, dq2), p)
            return mq[0] * a1 + mq[1] * a2 + hq[0], mq[2] * a1 + mq[3] * a2 + hq[1]
    return Dynamics(inlined(accel), inlined(control), n_params, (("mass", mass), ("bias", bias)))


def _first_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:300] + ("..." if len(text) > 300 else "")


def check(kind: str, channels: int, dyn: Dynamics, params: tuple[float, ...], x0: tuple[float, ...],
          source: str) -> None:
    """Compile and evaluate the user's functions at ``x0`` with the default parameters; raise one
    :class:`PlantError` line naming ``source`` and the function on the first problem."""
    where = f"{source}: plant {kind!r}"
    p = tuple(float(v) for v in params)
    q = tuple(float(v) for v in x0[:channels])
    dq = tuple(float(v) for v in x0[channels:])
    shapes = {"drift": channels, "bias": channels, "input_gain": channels * channels, "mass": channels * channels}
    for role, fn in dyn.functions:
        args = (q, dq, p) if role in ("drift", "bias") else (q, p)
        try:
            value = inlined(fn)(*args)
        except Exception as exc:  # noqa: BLE001 - numba's typing errors, the user's own exceptions
            what = "numba cannot compile it" if type(exc).__module__.startswith("numba") else type(exc).__name__
            raise PlantError(f"{where}: {role}: {what}: {_first_line(exc)}") from None
        if not isinstance(value, tuple) or len(value) != shapes[role]:
            n = len(value) if isinstance(value, tuple) else type(value).__name__
            raise PlantError(f"{where}: {role} returned {n} value(s) at x0; expected a tuple of {shapes[role]}"
                             + (" (row by row)" if shapes[role] > channels else ""))
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value):
            raise PlantError(f"{where}: {role} is not finite at x0 = {x0}: {value}")
    # the two adapters the kernel inlines, once, on the same point
    q2 = q + (0.0,) * (2 - channels)
    dq2 = dq + (0.0,) * (2 - channels)
    try:
        a = dyn.accel(q2[0], q2[1], dq2[0], dq2[1], 0.0, 0.0, p)
        u = dyn.control(q2[0], q2[1], dq2[0], dq2[1], 0.0, 0.0, p)
    except Exception as exc:  # noqa: BLE001
        raise PlantError(f"{where}: the dynamics cannot be evaluated: {_first_line(exc)}") from None
    if not all(math.isfinite(v) for v in (*a, *u)):
        raise PlantError(f"{where}: the input gain is singular at x0 = {x0} (q'' = {a}, u for q'' = 0: {u}); "
                         "expected B(q) (or M(q)) invertible")
