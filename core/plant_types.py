"""The registry of plants: every fact about a plant, declared once.

A plant here is fully actuated, with one or two channels, in control-affine form

    q'' = f(q, q') + B(q) (u + d)                                   (1)

or, for a mechanism, ``M(q) q'' + h(q, q') = u + d`` (then f = -M^-1 h, B = M^-1). Each plant
is one :class:`PlantType` of :data:`PLANTS`: its kind (the preset's ``plant.kind``), channels,
coordinates and units, parameters with defaults, units and valid ranges, the initial state a new
run starts from, an optional 3D drawing (:attr:`PlantType.chain`) and its dynamics. The Van der Pol
circuit (50) and the two-link arm (60) are the first two declarations; the kernel keeps its own
branches for them (core/kernel.py: their traces are unchanged to the bit), and reaches every other
plant through the jitted adapters of :class:`Dynamics` that :func:`register_plant` builds from the
user's functions (core/plugins.py loads them from a file or an installed package; docs/plugins.md).

The scenario schema, the packing of parameters for the kernel, the dashboard's sliders and the
views read the plant only through :func:`plant_type`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from msgspec import Meta

from .laws import one_of
from .model import ArmParams, VdpParams

__all__ = ["Param", "Dynamics", "PlantType", "PLANTS", "PlantError", "plant_type", "plant_kinds", "register_plant",
           "pack_params", "KERNEL_VDP", "KERNEL_ARM", "KERNEL_PLUGIN"]

#: The kernel's plant branches (core/kernel.py): the two built-ins, and the one every plug-in plant takes.
KERNEL_VDP, KERNEL_ARM, KERNEL_PLUGIN = 0, 1, 2

#: Fewest rows of a packed parameter vector: the kernel's built-in branches read 7 (the arm's m1 ... g).
MIN_PACKED = 7

#: How a plug-in declares its dynamics: "affine" gives f(q, q') and B(q) of (1), "mechanism" M(q) and h(q, q').
Form = Literal["affine", "mechanism"]


class PlantError(ValueError):
    """A plant declaration that cannot be used; one line naming the plant (and its file)."""


@dataclass(frozen=True)
class Param:
    """One plant parameter: name, default, unit, meaning and its open range ``lo < x < hi``.

    Examples
    --------
    >>> from ftsmc import Param
    >>> p = Param("l", 0.5, "m", "length of the rod")
    >>> p.allowed(), Param("zeta", 0.1, hi=1.0).allowed()
    ('l > 0', '0 < zeta < 1')
    """

    name: str
    default: float
    unit: str = ""
    meaning: str = ""
    lo: float = 0.0
    hi: float = math.inf

    def allowed(self) -> str:
        return f"{self.name} > {self.lo:g}" if math.isinf(self.hi) else f"{self.lo:g} < {self.name} < {self.hi:g}"


@dataclass(frozen=True)
class Dynamics:
    """The jitted adapters through which the kernel reaches a plug-in plant (built by :func:`register_plant`).

    ``accel(q1, q2, dq1, dq2, u1, u2, p) -> (a1, a2)`` is (1) with the input u (the disturbance,
    when it enters as an input, already added); ``control(q1, q2, dq1, dq2, a1, a2, p) -> (u1, u2)``
    the input that gives the acceleration a on the model: B(q)^-1 (a - f(q, q')). ``p`` is the
    parameter tuple, ``n_params`` long; channel 2's arguments are 0 and ignored for one channel.
    """

    accel: Any
    control: Any
    n_params: int
    #: The user's functions, by role ("drift", "input_gain" / "mass", "bias"), for error messages.
    functions: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class PlantType:
    """One plant: what the preset file, the kernel, the schema, the sliders and the views know of it."""

    #: The name in preset files (``"plant": {"kind": "arm"}``).
    kind: str
    #: The display name ("Two-link arm").
    label: str
    #: Actuated channels, 1 or 2 (the kernel's state has two slots; channel 2 stays 0 for one channel).
    channels: int
    #: The model in one line, with the paper's equation number when it has one.
    equation: str
    #: The frozen dataclass of the parameters (a preset's ``plant.params``), fields in :attr:`params` order.
    params_class: type
    #: Every parameter, with unit and range (the schema, the sliders, ``--set plant.params.NAME``).
    params: tuple[Param, ...]
    #: The symbol of each channel's position ("x1" for the circuit, "q1", "q2" for the arm).
    coordinates: tuple[str, ...]
    position_unit: str
    velocity_unit: str
    #: The unit of u and d (a torque "N m" for the arm; "" for the circuit's normalized input).
    input_unit: str
    #: The kernel's branch: KERNEL_VDP, KERNEL_ARM or KERNEL_PLUGIN.
    kernel_id: int
    #: The initial state of a new run (positions then velocities).
    x0: tuple[float, ...]
    #: Where the declaration comes from: "built-in", or the plug-in's file.
    source: str = "built-in"
    #: The parameter the paper's load change replaces (the arm's m2); None: no load change.
    load_param: str | None = None
    #: A plug-in's dynamics (None for the two built-ins, which the kernel computes itself).
    dynamics: Dynamics | None = None
    #: The 3D drawing: ``chain(q, params) -> points`` with q (n, channels) positions and points
    #: (n, k, 3) in metres, the joints of a kinematic chain from its base; None: the 3D view shows
    #: each channel's Lyapunov valley instead.
    chain: Callable[[np.ndarray, Any], np.ndarray] | None = None
    #: Options of the scenario that only this plant reads (the arm's printed C and G of (60)).
    own_options: tuple[str, ...] = ()
    #: The module that declared a plug-in (its source keys the plug-in kernel's cache); None for a built-in.
    module: str | None = None

    @property
    def builtin(self) -> bool:
        return self.kernel_id != KERNEL_PLUGIN

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def defaults(self) -> Any:
        """The parameters at their defaults (an instance of :attr:`params_class`)."""
        return self.params_class()

    def joint_word(self) -> str:
        """How a person names one channel of this plant ("joint" for the arm, "channel" otherwise)."""
        return "joint" if self.kind == "arm" else "channel"


def _check_class(t: PlantType) -> None:
    names = tuple(f.name for f in dataclasses.fields(t.params_class))
    if names != t.param_names:
        raise PlantError(f"plant {t.kind!r}: parameters {t.param_names} do not match {t.params_class.__name__}'s fields {names}")


VDP = PlantType(
    kind="vdp", label="Van der Pol circuit", channels=1,
    equation="(50): x1'' = −a x1 + b x1' (1 − x1²) + u + d",
    params_class=VdpParams,
    params=(Param("a", 2.0, "", "stiffness of the linear restoring term (50)"),
            Param("b", 3.0, "", "weight of the nonlinear damping b x2 (1 - x1^2) (50)")),
    coordinates=("x1",), position_unit="", velocity_unit="", input_unit="",
    kernel_id=KERNEL_VDP, x0=(1.0, 0.0),
)
ARM = PlantType(
    kind="arm", label="Two-link arm", channels=2,
    equation="(60): M(q) q'' + C(q, q') q' + G(q) = u + d",
    params_class=ArmParams,
    params=(Param("m1", 0.5, "kg", "mass of link 1"), Param("m2", 1.5, "kg", "mass of link 2 (the load change's)"),
            Param("l1", 1.0, "m", "length of link 1"), Param("l2", 0.8, "m", "length of link 2"),
            Param("J1", 5.0, "kg m^2", "motor inertia of joint 1"), Param("J2", 5.0, "kg m^2", "motor inertia of joint 2"),
            Param("g", 9.8, "m/s^2", "gravity")),
    coordinates=("q1", "q2"), position_unit="rad", velocity_unit="rad/s", input_unit="N m",
    kernel_id=KERNEL_ARM, x0=(0.5, -0.5, 0.0, 0.0), load_param="m2",
    own_options=("coriolis_as_printed", "gravity_as_printed"),
)

#: Every plant, by kind: the two built-ins, then what plug-ins registered (core/plugins.py).
PLANTS: dict[str, PlantType] = {}
for _t in (VDP, ARM):
    _check_class(_t)
    PLANTS[_t.kind] = _t
del _t

#: Bumped at each registration, so that what is built from the registry (the preset file's type) is rebuilt.
GENERATION = [0]


def plant_kinds() -> tuple[str, ...]:
    """The registered kinds, built-ins first (a preset's ``plant.kind`` is one of them).

    Returns
    -------
    tuple of str
        The built-ins ``"vdp"`` and ``"arm"``, then every plug-in plant registered in this process.

    Examples
    --------
    >>> import ftsmc
    >>> ftsmc.plant_kinds()[:2]
    ('vdp', 'arm')
    """
    return tuple(PLANTS)


def plant_type(kind: str) -> PlantType:
    """The plant called ``kind``; a one-line :class:`PlantError` naming every registered kind otherwise."""
    t = PLANTS.get(kind)
    if t is None:
        raise PlantError(f"unknown plant kind {kind!r}; expected {one_of(list(PLANTS))}")
    return t


def pack_params(p: Any, **replace: float) -> np.ndarray:
    """The kernel's parameter vector of ``p`` (a plant's parameter dataclass): its fields in order,
    zero-padded to :data:`MIN_PACKED` rows (the arm's rows are core/layout.py's P_*); ``replace``
    overrides fields (the load change's m2)."""
    values = [float(replace.get(f.name, getattr(p, f.name))) for f in dataclasses.fields(p)]
    out = np.zeros(max(MIN_PACKED, len(values)))
    out[: len(values)] = values
    return out


# --- plug-in plants --------------------------------------------------------------------------------


def _params_class(kind: str, params: tuple[Param, ...]) -> type:
    """A frozen dataclass of the parameters, whose annotations carry the ranges (the schema reads them),
    reachable as ``ftsmc.core.plant_types.<Name>`` so that pickling a scenario (Dask) finds it."""
    fields = []
    for p in params:
        desc = f"{p.meaning} ({p.unit})" if p.unit else p.meaning
        meta = Meta(gt=p.lo, lt=None if math.isinf(p.hi) else p.hi, description=desc or p.name)
        fields.append((p.name, Annotated[float, meta],
                       dataclasses.field(default=float(p.default))))
    name = "Params_" + "".join(ch if ch.isalnum() else "_" for ch in kind)
    cls = dataclasses.make_dataclass(name, fields, frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = f"Parameters of the plug-in plant {kind!r}."
    setattr(sys.modules[__name__], name, cls)
    return cls


def _check_name(kind: str, what: str, name: str) -> None:
    if not (isinstance(name, str) and name.isidentifier() and name.isascii() and len(name) <= 40):
        raise PlantError(f"plant {kind!r}: {what} {name!r} is not a name; expected an ASCII identifier of at most 40 characters")


def ensure_new_kind(kind: str) -> None:
    """Raise :class:`PlantError` unless ``kind`` is a name no registered plant has (a preset means one plant)."""
    _check_name(kind, "kind", kind)
    if kind in PLANTS:
        other = PLANTS[kind].source
        raise PlantError(f"plant kind {kind!r} clashes with the {'built-in' if other == 'built-in' else other} "
                         f"plant of that name; expected a new kind (registered: {one_of(list(PLANTS))})")


def register_plant(
    kind: str,
    *,
    channels: int,
    params: tuple[Param, ...] | list[Param],
    dynamics: Dynamics,
    label: str = "",
    equation: str = "",
    coordinates: tuple[str, ...] | None = None,
    position_unit: str = "",
    velocity_unit: str = "",
    input_unit: str = "",
    x0: tuple[float, ...] | None = None,
    chain: Callable[[np.ndarray, Any], np.ndarray] | None = None,
    source: str = "",
    module: str | None = None,
) -> PlantType:
    """Add a plant to :data:`PLANTS` (what ``ftsmc.register_plant`` and the plug-in loader call).

    A kind that is already registered is refused (a built-in's name, or a second plug-in with the
    same kind), so a preset always means one plant. ``dynamics`` comes from
    :func:`ftsmc.core.plugin_dynamics.affine` or :func:`~ftsmc.core.plugin_dynamics.mechanism`.
    """
    where = f" ({source})" if source else ""
    ensure_new_kind(kind)
    if channels not in (1, 2):
        raise PlantError(f"plant {kind!r}{where}: channels={channels!r}; expected 1 or 2")
    params = tuple(params)
    if not params:
        raise PlantError(f"plant {kind!r}{where}: no parameters; expected at least one Param")
    seen: set[str] = set()
    for p in params:
        if not isinstance(p, Param):
            raise PlantError(f"plant {kind!r}{where}: {p!r} is not a Param")
        _check_name(kind, "parameter", p.name)
        if p.name in seen:
            raise PlantError(f"plant {kind!r}{where}: parameter {p.name!r} twice")
        seen.add(p.name)
        if not (math.isfinite(p.default) and p.lo < p.default < p.hi):
            raise PlantError(f"plant {kind!r}{where}: parameter {p.name} = {p.default!r} is outside its range; "
                             f"expected {p.allowed()}")
    if dynamics.n_params != len(params):
        raise PlantError(f"plant {kind!r}{where}: the dynamics read {dynamics.n_params} parameters, "
                         f"{len(params)} are declared")
    coords = coordinates or (("q",) if channels == 1 else ("q1", "q2"))
    if len(coords) != channels:
        raise PlantError(f"plant {kind!r}{where}: {len(coords)} coordinates for {channels} channel(s)")
    start = tuple(float(v) for v in (x0 if x0 is not None else (0.5,) * channels + (0.0,) * channels))
    if len(start) != 2 * channels or not all(math.isfinite(v) for v in start):
        raise PlantError(f"plant {kind!r}{where}: x0={x0!r}; expected {2 * channels} finite numbers (positions then velocities)")
    t = PlantType(
        kind=kind, label=label or kind, channels=channels, equation=equation,
        params_class=_params_class(kind, params), params=params, coordinates=tuple(coords),
        position_unit=position_unit,
        # the velocity's unit follows from the position's when the plug-in names none
        velocity_unit=velocity_unit or (f"{position_unit}/s" if position_unit else ""), input_unit=input_unit,
        kernel_id=KERNEL_PLUGIN, x0=start, source=source or "plug-in", dynamics=dynamics, chain=chain, module=module,
    )
    _check_class(t)
    PLANTS[kind] = t
    GENERATION[0] += 1
    return t


def unregister_plant(kind: str) -> None:
    """Remove a plug-in plant (tests; a built-in cannot be removed)."""
    t = plant_type(kind)
    if t.builtin:
        raise PlantError(f"plant {kind!r} is built in; it cannot be removed")
    del PLANTS[kind]
    GENERATION[0] += 1
