"""Plug-ins: a Python file (``--plugin PATH``, :func:`load_plugin`) or an installed package (entry-point
group ``ftsmc.plugins``) that registers plants and laws with the declarations the built-ins use.

A plug-in file imports ``ftsmc`` and calls :func:`register_plant` (``ftsmc.register_plant``) or
:func:`register_law` (``ftsmc.register_law``) at import; docs/plugins.md is the tutorial,
examples/plugins/pendulum.py and examples/plugins/gsta.py the examples. A preset never carries
code: it names a plant by its kind and a law by its name, and only those registered in the process
(the server: when it started) load.

Every failure is one :class:`PluginError` line naming the file and, where there is one, the
function: a file that does not import, a function numba cannot compile, dynamics of the wrong
shape or not finite at x(0), a kind or law that clashes with a registered one. A file that fails
registers nothing.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import laws, model, plant_types, plugin_dynamics
from .laws import Law
from .model import GainSpec
from .plant_types import Param, PlantError, PlantType

__all__ = ["PluginError", "Param", "Gain", "register_plant", "register_law", "load_plugin", "unload_plugin",
           "load_entry_points", "loaded_plugins", "ENTRY_POINT_GROUP"]

#: The entry-point group an installed package names its plug-in module in.
ENTRY_POINT_GROUP = "ftsmc.plugins"


class PluginError(PlantError):
    """A plug-in that cannot be used; one line naming the file (and the function).

    The CLI prints it as ``ftsmc: error: ...`` and exits 2; ``ftsmc serve`` refuses to start.

    Examples
    --------
    >>> import ftsmc
    >>> try:
    ...     ftsmc.load_plugin("/no/such/plugin.py")
    ... except ftsmc.PluginError as exc:
    ...     print(exc)
    /no/such/plugin.py: cannot read (No such file or directory); expected a Python plug-in file
    """


@dataclass(frozen=True)
class LoadedPlugin:
    """A plug-in file this process loaded: its path, its text (what a Dask worker is sent), its plants'
    kinds and its laws' names."""

    path: str
    source: str = field(repr=False)
    module: str
    kinds: tuple[str, ...]
    laws: tuple[str, ...] = ()


_LOADED: dict[str, LoadedPlugin] = {}
#: The file being imported by :func:`load_plugin` (its registrations name it as their source).
_CURRENT: list[str] = []


def loaded_plugins() -> tuple[LoadedPlugin, ...]:
    """The plug-in files loaded so far, in order."""
    return tuple(_LOADED.values())


def _source_of(fns: list[Any]) -> str:
    if _CURRENT:
        return _CURRENT[-1]
    for fn in fns:
        code = getattr(getattr(fn, "py_func", fn), "__code__", None)
        if code is not None:
            return code.co_filename
    return "plug-in"


def _module_of(fn: Any) -> str | None:
    return getattr(getattr(fn, "py_func", fn), "__module__", None)


def register_plant(
    kind: str,
    *,
    channels: int,
    params: list[Param] | tuple[Param, ...],
    drift: Any = None,
    input_gain: Any = None,
    mass: Any = None,
    bias: Any = None,
    label: str = "",
    equation: str = "",
    coordinates: tuple[str, ...] | None = None,
    position_unit: str = "",
    velocity_unit: str = "",
    input_unit: str = "",
    x0: tuple[float, ...] | None = None,
    chain: Callable[[np.ndarray, Any], np.ndarray] | None = None,
) -> PlantType:
    """Register a fully actuated plant with one or two channels (docs/plugins.md).

    Parameters
    ----------
    kind : str
        The name presets give as ``plant.kind`` (an ASCII identifier no registered plant has).
    channels : int
        1 or 2 actuated channels.
    params : list of Param
        The parameters, in the order the functions read them from ``p``.
    drift, input_gain : numba functions, optional
        The control-affine form: f(q, q') and B(q).
    mass, bias : numba functions, optional
        The mechanism form: M(q) and h(q, q').
    label, equation : str, optional
        The display name and the model in one line.
    coordinates : tuple of str, optional
        Each channel's position symbol ("θ"; default "q" or "q1", "q2").
    position_unit, velocity_unit, input_unit : str, optional
        Units of q, q' and u (and d).
    x0 : tuple of float, optional
        A new run's initial state, positions then velocities (default 0.5 and 0).
    chain : callable, optional
        The 3D drawing (below).

    Returns
    -------
    PlantType
        The declaration, as :func:`ftsmc.core.plant_types.plant_type` returns it.

    Raises
    ------
    PluginError
        One line naming the file and the function.

    Notes
    -----
    Give either the control-affine form ``q'' = f(q, q') + B(q) (u + d)`` as ``drift(q, dq, p)`` and
    ``input_gain(q, p)``, or the mechanism form ``M(q) q'' + h(q, q') = u + d`` as ``mass(q, p)``
    and ``bias(q, dq, p)``; each a numba ``@njit`` function of tuples (``q``, ``dq``: one float per
    channel; ``p``: the parameters, in the order of ``params``) returning a tuple (one value per
    channel, or channels² row by row for B and M). The functions are compiled and evaluated at
    ``x0`` with the default parameters here, so a mistake is one line now, not a failure inside a run.

    ``chain(q, params) -> points`` (optional, numpy) draws the plant in the 3D view: q of shape
    (n, channels), points (n, k, 3) in metres from the base; without it the view shows each
    channel's Lyapunov valley.

    Examples
    --------
    >>> import ftsmc
    >>> from numba import njit
    >>> @njit
    ... def drift(q, dq, p):  # a mass on a spring with damping: x'' = -k x - c x' + u
    ...     return (-p[0] * q[0] - p[1] * dq[0],)
    >>> @njit
    ... def input_gain(q, p):
    ...     return (1.0,)
    >>> t = ftsmc.register_plant("doc_spring", channels=1, drift=drift, input_gain=input_gain,
    ...                          params=[ftsmc.Param("k", 4.0, "1/s^2"), ftsmc.Param("c", 0.2, "1/s")])
    >>> t.kind, t.channels, t.param_names, "doc_spring" in ftsmc.plant_kinds()
    ('doc_spring', 1, ('k', 'c'), True)
    >>> ftsmc.register_plant("arm", channels=1, drift=drift, input_gain=input_gain, params=[ftsmc.Param("k", 1.0)])
    Traceback (most recent call last):
    ...
    ftsmc.core.plugins.PluginError: <doctest ...>: plant kind 'arm' clashes with the built-in plant of that name; ...
    >>> from ftsmc.core.plant_types import unregister_plant
    >>> unregister_plant("doc_spring")
    """
    affine_given = drift is not None or input_gain is not None
    mech_given = mass is not None or bias is not None
    source = _source_of([drift, input_gain, mass, bias])
    where = f"{source}: plant {kind!r}"
    if affine_given == mech_given:
        raise PluginError(f"{where}: give drift and input_gain (q'' = f + B (u + d)) or mass and bias "
                          "(M q'' + h = u + d), not both or neither")
    try:
        plant_types.ensure_new_kind(kind)  # before compiling anything: the clash is the first thing to say
        n = len(params)
        if affine_given:
            if drift is None or input_gain is None:
                raise PlantError(f"plant {kind!r}: {'drift' if drift is None else 'input_gain'} is missing")
            dyn = plugin_dynamics.affine(kind, channels, n, drift, input_gain)
        else:
            if mass is None or bias is None:
                raise PlantError(f"plant {kind!r}: {'mass' if mass is None else 'bias'} is missing")
            dyn = plugin_dynamics.mechanism(kind, channels, n, mass, bias)
        start = tuple(x0) if x0 is not None else (0.5,) * channels + (0.0,) * channels
        if channels in (1, 2) and len(start) == 2 * channels:
            plugin_dynamics.check(kind, channels, dyn, tuple(p.default for p in params if isinstance(p, Param)),
                                  start, source)
        fns = [f for f in (drift, input_gain, mass, bias) if f is not None]
        return plant_types.register_plant(
            kind, channels=channels, params=params, dynamics=dyn, label=label, equation=equation,
            coordinates=coordinates, position_unit=position_unit, velocity_unit=velocity_unit,
            input_unit=input_unit, x0=start, chain=chain, source=source, module=_module_of(fns[0]),
        )
    except PluginError:
        raise
    except PlantError as exc:
        text = str(exc)
        raise PluginError(text if text.startswith(source) else f"{source}: {text}") from None


def Gain(name: str, default: float, *, lo: float = 0.0, hi: float = math.inf, symbol: str = "",  # noqa: N802 - a declaration, as Param
         equation: str = "", meaning: str = "") -> GainSpec:
    """Declare a plug-in law's own gain (for :func:`register_law`'s ``gains``).

    Parameters
    ----------
    name : str
        Its name in presets (``gains.NAME``), in ``--set gains.NAME=...`` and as a map axis.
    default : float
        The value a preset that does not name it gets; inside (lo, hi).
    lo, hi : float, optional
        The open range of valid values (default: positive).
    symbol, equation, meaning : str, optional
        What its slider shows, where it acts and what it does (the slider's hint).

    Returns
    -------
    GainSpec
        The spec, as the built-in gains' (core/model.py's ``GAIN_SPECS``).

    Examples
    --------
    >>> import ftsmc
    >>> g = ftsmc.Gain("k3", 2.0, symbol="k₃", meaning="linear term")
    >>> g.name, g.default, g.allowed(), g.contains(-1.0)
    ('k3', 2.0, 'k3 > 0', False)
    """
    return GainSpec(name, symbol or name, float(lo), float(hi), equation, meaning, default=float(default))


def _trial_value(spec: GainSpec | None) -> float:
    """The value a law's check evaluates a gain at: its default, or for a built-in gain every preset
    must give (alpha1, psi2, ...), a value inside its open range (0 would be outside psi's)."""
    assert spec is not None  # _law_gains checked every name
    if spec.default is not None:
        return float(spec.default)
    return spec.lo + 1.0 if math.isinf(spec.hi) else 0.5 * (spec.lo + spec.hi)


def _law_gains(name: str, gains: Any) -> tuple[tuple[str, ...], list[GainSpec]]:
    """The law's gain names and the new gains among them; a PlantError line on a bad one."""
    if isinstance(gains, (str, GainSpec)) or not hasattr(gains, "__iter__"):
        raise PlantError(f"law {name!r}: gains is {type(gains).__name__}; expected a list of gain names and Gain(...)")
    names: list[str] = []
    new: list[GainSpec] = []
    for g in gains:
        if isinstance(g, str):
            if model.gain_spec(g) is None:
                raise PlantError(f"law {name!r}: gain {g!r} is not a registered gain; expected one of "
                                 f"{', '.join(model.gain_names())} or a new Gain(...)")
            names.append(g)
            continue
        if not isinstance(g, GainSpec):
            raise PlantError(f"law {name!r}: gain {g!r} is {type(g).__name__}; expected a gain name or Gain(...)")
        if not (g.name.isidentifier() and g.name.isascii() and len(g.name) <= 40):
            raise PlantError(f"law {name!r}: gain {g.name!r} is not a name; "
                             "expected an ASCII identifier of at most 40 characters")
        if model.gain_spec(g.name) is not None or g.name in names:
            raise PlantError(f"law {name!r}: gain {g.name!r} clashes with a registered gain of that name; "
                             "expected a new name, or the name alone (a str) to read that gain")
        if g.default is None or not (math.isfinite(g.default) and g.contains(g.default)):
            raise PlantError(f"law {name!r}: gain {g.name!r} has default {g.default}; expected {g.allowed()}")
        names.append(g.name)
        new.append(g)
    if not names:
        raise PlantError(f"law {name!r}: no gains; expected at least one")
    return tuple(names), new


def register_law(
    name: str,
    *,
    gains: list[str | GainSpec] | tuple[str | GainSpec, ...],
    surface: Any,
    reaching: Any,
    state_rate: Any = None,
    label: str = "",
    equation: str = "",
    hint: str = "",
) -> Law:
    """Register a control law on the sliding variable s = e2 + sigma(e1) (docs/plugins.md).

    Parameters
    ----------
    name : str
        The name presets give as ``runs[].controller`` (an ASCII identifier no registered law has).
    gains : list of str or Gain
        The gains the functions read from ``g``, in order: a name reads a registered gain
        (``"smc_c"``), a :func:`Gain` declares a new one (with a default, so older presets stay valid).
    surface : numba function
        ``surface(e1, g) -> (sigma(e1), sigma'(e1))``: the surface s = e2 + sigma(e1).
    reaching : numba function
        ``reaching(s, w, g) -> r``: the reaching law, s' = -r (``w``: the law's state, 0 without one).
    state_rate : numba function, optional
        ``state_rate(s, w, g) -> w'``: the law's one state row (an integrator), advanced by one
        Euler step of Ts per controller sample from w(0) = 0, as super-twisting's w.
    label, equation, hint : str, optional
        The display name (default: the name in capitals), the law in one line, a help line.

    Returns
    -------
    Law
        The declaration, as :func:`ftsmc.core.laws.law` returns it. Theorem 2 covers no plug-in
        law (its lemmas are proved for the paper's surfaces and reaching laws): the verdict of a
        run says so, and ``bounds`` names the laws it covers.

    Raises
    ------
    PluginError
        One line naming the file and the function.

    Notes
    -----
    The kernel's equivalent control is every law's: u makes the nominal model's e2' equal
    x_d'' - D_hat - sigma'(e1) e2 - r, so s' = -r for an exact model, and s' = -r + D - D_hat
    otherwise. The functions are compiled and evaluated at e1 = s = +-0.5 with the default gains
    here, so a mistake is one line now, not a failure inside a run.

    Examples
    --------
    >>> import ftsmc
    >>> from numba import njit
    >>> @njit
    ... def surface(e1, g):  # s = e2 + c e1
    ...     return g[0] * e1, g[0]
    >>> @njit
    ... def reaching(s, w, g):  # s' = -k s - q sign(s): the exponential reaching law
    ...     return g[1] * s + g[2] * (1.0 if s > 0 else -1.0 if s < 0 else 0.0)
    >>> x = ftsmc.register_law("doc_exp", gains=["smc_c", ftsmc.Gain("exp_k", 3.0), "smc_k"],
    ...                        surface=surface, reaching=reaching, label="SMC-EXP")
    >>> x.name, x.label, x.gains, x.has_theorem2_bounds
    ('doc_exp', 'SMC-EXP', ('smc_c', 'exp_k', 'smc_k'), False)
    >>> ftsmc.register_law("sta", gains=["smc_c"], surface=surface, reaching=reaching)
    Traceback (most recent call last):
    ...
    ftsmc.core.plugins.PluginError: <doctest ...>: law 'sta' clashes with the built-in law of that name; ...
    >>> from ftsmc.core.plugins import unregister_law
    >>> unregister_law("doc_exp")
    """
    source = _source_of([surface, reaching, state_rate])
    try:
        if not (isinstance(name, str) and name.isidentifier() and name.isascii() and len(name) <= 40):
            raise PlantError(f"law {name!r}: not a name; expected an ASCII identifier of at most 40 characters")
        other = laws.find(name)
        if other is not None:
            whose = "built-in" if other.builtin else other.source
            raise PlantError(f"law {name!r} clashes with the {whose} law of that name; expected a new name "
                             f"(registered: {laws.one_of(laws.law_names())})")
        for role, fn in (("surface", surface), ("reaching", reaching), ("state_rate", state_rate)):
            if fn is not None and not callable(fn):
                raise PlantError(f"law {name!r}: {role} is {type(fn).__name__}; expected a function (numba's @njit)")
            if fn is None and role != "state_rate":
                raise PlantError(f"law {name!r}: {role} is missing")
        names, new = _law_gains(name, gains)
        specs = {g.name: g for g in new}
        defaults = tuple(_trial_value(specs.get(n) or model.gain_spec(n)) for n in names)
        from .plugin_laws import LawFunctions, check  # noqa: PLC0415 - compiles with numba

        model.register_gains(new)
        try:
            fns = LawFunctions(surface, reaching, state_rate, names, tuple(model.gain_row(n) for n in names))
            check(name, fns, defaults, source)
            x = Law(name, label or name.upper().replace("_", "-"), laws.next_id(), "", "", equation or label or name,
                    names, None, None, "own", hint or f"plug-in law ({source})",
                    state=("w",) if state_rate is not None else (), functions=fns, source=source)
            return laws.register(x)
        except BaseException:
            model.unregister_gains([g.name for g in new])
            raise
    except PluginError:
        raise
    except (PlantError, ValueError) as exc:
        text = str(exc)
        raise PluginError(text if text.startswith(source) else f"{source}: {text}") from None


def unregister_law(name: str) -> None:
    """Remove a plug-in law and the gains it declared (a notebook re-registering an edited law)."""
    x = laws.find(name)
    if x is None or x.builtin:
        return
    laws.unregister(name)
    still = {g for y in laws.all_laws() for g in y.gains}
    model.unregister_gains([g for g in x.gains if g not in still and g not in model.GAIN_SPEC_BY_NAME])


def _import_error(path: Path, exc: BaseException) -> PluginError:
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename == str(path)]
    line = f" (line {frames[-1].lineno})" if frames else ""
    if isinstance(exc, SyntaxError) and exc.lineno:
        line = f" (line {exc.lineno})"
    text = " ".join(str(exc).split())[:300]
    return PluginError(f"{path}: does not import{line}: {type(exc).__name__}: {text}")


def load_plugin(path: str | Path) -> LoadedPlugin:
    """Import a plug-in file, which registers its plants; loading the same file again does nothing.

    Parameters
    ----------
    path : str or Path
        A Python file that calls :func:`register_plant` (examples/plugins/pendulum.py).

    Returns
    -------
    LoadedPlugin
        The file, its text and the kinds it registered.

    Raises
    ------
    PluginError
        One line naming the file when it cannot be read, does not import, or registers a plant
        that cannot be used; then nothing of the file stays registered.

    Examples
    --------
    >>> import ftsmc
    >>> from pathlib import Path
    >>> path = Path(ftsmc.__file__).parents[1] / "examples" / "plugins" / "pendulum.py"  # in the checkout
    >>> ftsmc.load_plugin(path).kinds
    ('pendulum',)
    >>> sc = ftsmc.load(path.with_suffix(".json"))  # a preset naming the plug-in's plant by its kind
    >>> sc.plant.kind, sc.plant.params.l, [r.label for r in sc.runs]
    ('pendulum', 0.5, ['NFNTSMC-ADO', 'STA', 'SMC-BL'])
    >>> from ftsmc.core.plugins import unload_plugin
    >>> unload_plugin(path)
    >>> "pendulum" in ftsmc.plant_kinds()
    False
    """
    p = Path(path).expanduser()
    try:
        resolved = p.resolve(strict=True)
        if not resolved.is_file():
            raise PluginError(f"{p}: not a file; expected a Python plug-in file")
        text = resolved.read_text(encoding="utf-8")
    except PluginError:
        raise
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        why = getattr(exc, "strerror", None) or type(exc).__name__
        raise PluginError(f"{p}: cannot read ({why}); expected a Python plug-in file") from None
    key = str(resolved)
    if key in _LOADED:
        return _LOADED[key]
    return _load_text(resolved, text)


def module_name(stem: str, text: str) -> str:
    """The module a plug-in is imported as: its file's stem and a digest of its text. numba's cached
    kernel names it, so a Dask worker's copy of the same file must import under the same name."""
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:12]
    return "ftsmc_plugin_" + "".join(ch if ch.isalnum() else "_" for ch in stem) + "_" + digest


def _load_text(path: Path, text: str, name: str | None = None) -> LoadedPlugin:
    name = name or module_name(path.stem, text)
    if name in sys.modules:  # the same text from another path: one module, one registration
        for loaded in _LOADED.values():
            if loaded.module == name:
                return loaded
    before = set(plant_types.PLANTS)
    laws_before = set(laws.law_names())
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{path}: not a Python file; expected a .py plug-in")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache and pickling find the plug-in's functions by module name
    _CURRENT.append(str(path))
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        for kind in set(plant_types.PLANTS) - before:
            plant_types.unregister_plant(kind)
        for law_name in set(laws.law_names()) - laws_before:
            unregister_law(law_name)
        sys.modules.pop(name, None)
        if isinstance(exc, PluginError):
            raise
        if isinstance(exc, PlantError):
            raise PluginError(f"{path}: {exc}") from None
        if isinstance(exc, (KeyboardInterrupt, SystemExit)):
            raise
        raise _import_error(path, exc) from None
    finally:
        _CURRENT.pop()
    kinds = tuple(k for k in plant_types.PLANTS if k not in before)
    own_laws = tuple(n for n in laws.law_names() if n not in laws_before)
    if not kinds and not own_laws:
        sys.modules.pop(name, None)
        raise PluginError(f"{path}: registers no plant and no law; expected a call of ftsmc.register_plant(...) "
                          "or ftsmc.register_law(...)")
    loaded = LoadedPlugin(path=str(path), source=text, module=name, kinds=kinds, laws=own_laws)
    _LOADED[str(path)] = loaded
    return loaded


def load_plugin_text(path: str, text: str, folder: Path) -> LoadedPlugin:
    """Load a plug-in sent as text (a Dask worker gets the client's files so): written under
    ``folder`` by content, so that numba's cache of its kernel survives the worker."""
    if path in _LOADED and _LOADED[path].source == text:
        return _LOADED[path]
    name = module_name(Path(path).stem, text)
    target = folder / f"{name}.py"
    if not target.exists():
        folder.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(target)
    loaded = _LOADED.get(str(target.resolve())) or _load_text(target.resolve(), text, name)
    _LOADED[path] = loaded
    return loaded


def unload_plugin(path: str | Path) -> None:
    """Forget a plug-in file loaded by :func:`load_plugin`: its plants leave the registry (a notebook
    reloading an edited file, a test cleaning up). Its compiled kernels stay in numba's cache."""
    key = str(Path(path).expanduser().resolve())
    loaded = _LOADED.pop(key, None)
    if loaded is None:
        return
    for other in [k for k, v in _LOADED.items() if v is loaded]:
        del _LOADED[other]
    for kind in loaded.kinds:
        if kind in plant_types.PLANTS:
            plant_types.unregister_plant(kind)
    for law_name in loaded.laws:
        unregister_law(law_name)
    sys.modules.pop(loaded.module, None)


_ENTRY_POINTS_DONE: list[bool] = []


def load_entry_points() -> tuple[str, ...]:
    """Import every installed package's plug-in (entry-point group :data:`ENTRY_POINT_GROUP`) once;
    return the plant kinds and law names they registered. A broken one is one :class:`PluginError`
    line naming it."""
    if _ENTRY_POINTS_DONE:
        return ()
    _ENTRY_POINTS_DONE.append(True)
    from importlib.metadata import entry_points  # noqa: PLC0415 - reads every installed package's metadata

    before = set(plant_types.PLANTS) | set(laws.law_names())
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            target = ep.load()
            if callable(target):
                target()
        except PlantError as exc:
            raise PluginError(f"entry point {ep.name} ({ep.value}): {exc}") from None
        except Exception as exc:  # noqa: BLE001 - a broken installed package
            text = " ".join(str(exc).split())[:300]
            raise PluginError(f"entry point {ep.name} ({ep.value}): does not import: {type(exc).__name__}: {text}") from None
    return tuple(k for k in (*plant_types.PLANTS, *laws.law_names()) if k not in before)
