"""The registry of control laws: every fact about a law, in one place.

Each law the kernel knows is one :class:`Law` of :data:`LAWS`, in the order the paper compares them
(the proposed NFNTSMC (15)/(37), FNTSMC (56)-(57), NTSMC (58)-(59), then the classical baseline
and the super-twisting algorithm, which are not in the paper). Everything that lists, names,
labels or bounds a law derives from here:
the model's ``CONTROLLERS`` tuple and the kernel's ``CONTROLLER_IDS`` (core/layout.py), which
lemma bounds each phase (core/bounds.py, Lemmas 1-3 and Theorem 2), the dashboard's variants, the
phase view's surface drawings, the override help and every "expected one of ..." message.

This module imports nothing of ftsmc, so that the model, the layout and the kernel may import it
without an import circle. Adding a built-in law is a row here plus its branch in core/controllers.py
(and, for a law with internal state, its rate in controllers.law_state_rate). A plug-in law
(core/plugins.py's ``register_law``) is a :class:`Law` with its own functions (``functions``),
registered at run time with :func:`register`: :func:`all_laws`, :func:`law_names`, :func:`law` and
:func:`find` see it, :data:`LAWS` (the built-ins, whose ids the kernel's branches are) does not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

#: The form of a law's sliding surface, which picks how the phase view draws it: "regions" is the
#: switched surface (17) drawn region by region, "power" a one-piece terminal surface, "linear"
#: the classical s = e2 + c e1 (drawn once for the laws that share it), "own" a plug-in law's
#: s = e2 + sigma(e1), drawn from its own function.
SurfaceFamily = Literal["regions", "power", "linear", "own"]


@dataclass(frozen=True)
class Law:
    """One control law: its names, its equations, the gains it reads and the bounds that cover it."""

    #: The name in preset files and overrides (``controller=fntsmc``).
    name: str
    #: The display label of a run of this law without the observer; "-ADO" is added with it.
    label: str
    #: The kernel's integer for the law (core/layout.py; part of the compiled code, never renumber).
    id: int
    #: The paper's equation of the sliding surface, e.g. "(15)"; "" for the classical baseline.
    surface_eq: str
    #: The paper's equation of the reaching law, e.g. "(37)"; "" for the classical baseline.
    reaching_eq: str
    #: The law as the comparison shows it (the dashboard's variant list).
    equation: str
    #: The gains the law reads (names of core/model.py's GAIN_SPECS).
    gains: tuple[str, ...]
    #: The lemma (1, 2 or 3) whose scalar system the surface obeys, or None: no fixed-time bound.
    surface_lemma: int | None
    #: The lemma the reaching phase obeys, or None (the classical baseline's time depends on |s(0)|).
    reaching_lemma: int | None
    #: How the phase view draws the surface (:data:`SurfaceFamily`).
    surface_family: SurfaceFamily
    #: A one-line description for help texts and menus.
    hint: str
    #: The law with the observer (18) fed forward, as the comparison shows it; "" if the paper
    #: compares no such variant (the dashboard offers the variant only where this is set).
    observer_equation: str = ""
    #: The law's internal state, one name per row (e.g. STA's integral term "w"): the kernel keeps
    #: one such row per channel (X_W, core/layout.py), starts it at 0 and advances it by one Euler
    #: step of Ts at each controller sample with the rate controllers.law_state_rate gives; () for
    #: a memoryless law, whose row stays 0 and is never read.
    state: tuple[str, ...] = ()
    #: A plug-in law's compiled functions (core/plugin_laws.py's ``LawFunctions``); None for a built-in.
    functions: Any = field(default=None, compare=False, repr=False)
    #: Where a plug-in law was registered (its file), for messages.
    source: str = ""

    @property
    def builtin(self) -> bool:
        """Whether the kernel's own branches (core/controllers.py) implement the law."""
        return self.functions is None

    @property
    def has_theorem2_bounds(self) -> bool:
        """Whether Theorem 2's reasoning (T_r (42), T_s (45)) covers the law."""
        return self.surface_lemma is not None and self.reaching_lemma is not None

    @property
    def equations(self) -> str:
        """The surface and reaching equations, e.g. "(15)/(37)"; "" for the baseline."""
        return "/".join(e for e in (self.surface_eq, self.reaching_eq) if e)


_SURFACE = ("alpha1", "beta1", "psi1", "phi1")
_REACHING = ("alpha2", "beta2", "psi2", "phi2")

#: Every law, in the order tables and menus list them. The ids are the kernel's (traces depend on them).
LAWS: tuple[Law, ...] = (
    Law("nfntsmc", "NFNTSMC", 0, "(15)", "(37)", "(54)-(55)", _SURFACE + ("delta", "theta") + _REACHING,
        3, 3, "regions", "the proposed law: switched nonsingular fast terminal surface (15), reaching law (37)",
        "(15) + (18) + (38)"),
    Law("fntsmc", "FNTSMC", 1, "(56)", "(57)", "(56)-(57)", _SURFACE + ("delta",) + _REACHING,
        2, 2, "power", "fast terminal SMC of reference [19], Lemma 2 on both phases"),
    Law("ntsmc", "NTSMC", 2, "(58)", "(59)", "(58)-(59)", _SURFACE + ("delta",) + _REACHING,
        1, 1, "power", "nonsingular terminal SMC, Lemma 1 on both phases"),
    Law("smc", "SMC", 3, "", "", "classical baseline: s = e2 + c e1, equivalent control − K sign(s)",
        ("smc_c", "smc_k"), None, None, "linear", "classical baseline (not in the paper): -K sign(s)"),
    Law("smc_bl", "SMC-BL", 4, "", "", "classical baseline with a boundary layer: − K sat(s/ε)",
        ("smc_c", "smc_k", "smc_eps"), None, None, "linear",
        "classical baseline with a boundary layer (not in the paper): -K sat(s/eps)"),
    Law("sta", "STA", 5, "", "", "super-twisting (Levant): s = e2 + c e1, equivalent control − k1 |s|^½ sign(s) + w, "
        "w' = − k2 sign(s)", ("smc_c", "sta_k1", "sta_k2"), None, None, "linear",
        "super-twisting (Levant; not in the paper): continuous u, s = s' = 0 in finite time if k1, k2 dominate |D'|",
        state=("w",)),
)

#: The names of :data:`LAWS`, in order.
LAW_NAMES: tuple[str, ...] = tuple(x.name for x in LAWS)

# Every law registered now, built-ins first; and every name's kernel id (core/layout.py's
# CONTROLLER_IDS is this dict). A plug-in's id is never reused in the process: core/kernel.py's
# kernel_for keeps each law's kernel by it.
_REGISTRY: dict[str, Law] = {x.name: x for x in LAWS}
IDS: dict[str, int] = {x.name: x.id for x in LAWS}
_NEXT_ID = [len(LAWS)]
#: The most laws (built-in and plug-in) one process registers: the kernel's law-state mask is 64 bits.
MAX_LAWS = 63


def all_laws() -> tuple[Law, ...]:
    """Every law registered now: :data:`LAWS`, then the plug-ins in the order they registered."""
    return tuple(_REGISTRY.values())


def law_names() -> tuple[str, ...]:
    """The names of :func:`all_laws`, in order."""
    return tuple(_REGISTRY)


def next_id() -> int:
    """The kernel id the next plug-in law gets (ValueError when the process has used them all)."""
    if _NEXT_ID[0] > MAX_LAWS:
        raise ValueError(f"more than {MAX_LAWS} laws registered in one process")
    return _NEXT_ID[0]


def register(x: Law) -> Law:
    """Add a plug-in law (core/plugins.py's ``register_law`` builds and checks it)."""
    if x.name in _REGISTRY:
        raise ValueError(f"controller {x.name!r} is registered already")
    if x.id != next_id():
        raise ValueError(f"controller {x.name!r}: id {x.id}, expected {next_id()}")
    _NEXT_ID[0] += 1
    _REGISTRY[x.name] = x
    IDS[x.name] = x.id
    return x


def unregister(name: str) -> None:
    """Remove a plug-in law (its id stays used); a built-in cannot be removed."""
    if name in LAW_NAMES:
        raise ValueError(f"controller {name!r} is built in")
    _REGISTRY.pop(name, None)
    IDS.pop(name, None)


def by_id(ctrl: int) -> Law | None:
    """The registered law whose kernel id is ``ctrl``, or None."""
    return next((x for x in _REGISTRY.values() if x.id == ctrl), None)


def one_of(names: Sequence[str]) -> str:
    """``a, b or c``: the list every "expected one of" message quotes."""
    names = list(names)
    if len(names) <= 1:
        return "".join(names)
    return ", ".join(names[:-1]) + " or " + names[-1]


def bounded_names() -> tuple[str, ...]:
    """The laws Theorem 2 covers, in registry order."""
    return tuple(x.name for x in LAWS if x.has_theorem2_bounds)


def law(name: str) -> Law:
    """The law called ``name``; a one-line ValueError naming every law otherwise."""
    x = _REGISTRY.get(name)
    if x is None:
        raise ValueError(f"unknown controller {name!r}; expected {one_of(law_names())}")
    return x


def find(name: str) -> Law | None:
    """The law called ``name``, or None."""
    return _REGISTRY.get(name)


def label(controller: str, observer: bool) -> str:
    """The label of a run that names none: its law's, "-ADO" with the observer (18) ("NFNTSMC-ADO").

    A name not in the registry gets its upper-cased self (the label of a run the validator has
    not seen yet, e.g. in an error message).
    """
    x = find(controller)
    base = x.label if x is not None else controller.upper().replace("_", "-")
    return base + ("-ADO" if observer else "")
