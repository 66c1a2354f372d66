"""Plug-ins: a Python file (``--plugin PATH``, :func:`load_plugin`) or an installed package (entry-point
group ``ftsmc.plugins``) that registers plants with the declarations the built-ins use.

A plug-in file imports ``ftsmc`` and calls :func:`register_plant` (``ftsmc.register_plant``) at
import; docs/plugins.md is the tutorial and examples/plugins/pendulum.py the example. A preset
never carries code: it names a plant by its kind, and only kinds registered in the process (the
server: when it started) load.

Every failure is one :class:`PluginError` line naming the file and, where there is one, the
function: a file that does not import, a function numba cannot compile, dynamics of the wrong
shape or not finite at x(0), a kind that clashes with a registered one. A file that fails
registers nothing.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import plant_types, plugin_dynamics
from .plant_types import Param, PlantError, PlantType

__all__ = ["PluginError", "Param", "register_plant", "load_plugin", "unload_plugin", "load_entry_points",
           "loaded_plugins",
           "ENTRY_POINT_GROUP"]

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
    """A plug-in file this process loaded: its path, its text (what a Dask worker is sent) and its kinds."""

    path: str
    source: str = field(repr=False)
    module: str
    kinds: tuple[str, ...]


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
    if not kinds:
        sys.modules.pop(name, None)
        raise PluginError(f"{path}: registers no plant; expected a call of ftsmc.register_plant(...)")
    loaded = LoadedPlugin(path=str(path), source=text, module=name, kinds=kinds)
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
    sys.modules.pop(loaded.module, None)


_ENTRY_POINTS_DONE: list[bool] = []


def load_entry_points() -> tuple[str, ...]:
    """Import every installed package's plug-in (entry-point group :data:`ENTRY_POINT_GROUP`) once;
    return the kinds they registered. A broken one is one :class:`PluginError` line naming it."""
    if _ENTRY_POINTS_DONE:
        return ()
    _ENTRY_POINTS_DONE.append(True)
    from importlib.metadata import entry_points  # noqa: PLC0415 - reads every installed package's metadata

    before = set(plant_types.PLANTS)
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
    return tuple(k for k in plant_types.PLANTS if k not in before)
