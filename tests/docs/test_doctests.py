"""Docs that run: every module of ``ftsmc.core`` runs its docstring examples as doctests, and every
name ``ftsmc`` exports has a numpydoc docstring with an example (``ftsmc.api``'s own doctests run
in tests/api/test_api.py).

The modules are imported by their installed names (``ftsmc.core.x``, never ``core.x``: the
package-dir mapping makes the folder ``core/`` the package ``ftsmc.core``), so an example runs
against the very objects a user gets. (pytest's ``--doctest-modules`` would import
``core/signals.py`` as ``core.signals``, a second copy of the module with its own classes.)
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
import re
import time
from pathlib import Path

import pytest

import ftsmc
import ftsmc.core

ROOT = Path(__file__).resolve().parents[2]
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
CORE_MODULES = sorted(f"ftsmc.core.{m.name}" for m in pkgutil.iter_modules(ftsmc.core.__path__))
#: Seconds one module's examples may take once the kernel is compiled (short t_final everywhere).
BUDGET_S = 60.0


@pytest.fixture(scope="module")
def compiled() -> None:
    # Compile (or load from numba's cache) the kernel once, so each module's budget is its examples'.
    ftsmc.run("vdp-test2", t_final=0.01)
    ftsmc.run("arm-test1", t_final=0.01)


@pytest.mark.serial  # each module's examples are timed against BUDGET_S
@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["ftsmc.core", *CORE_MODULES])
def test_core_docstring_examples_run(name: str, compiled: None) -> None:
    module = importlib.import_module(name)
    t0 = time.perf_counter()
    res = doctest.testmod(module, optionflags=FLAGS, verbose=False, report=True)
    elapsed = time.perf_counter() - t0
    assert res.failed == 0, f"{name}: {res.failed} of {res.attempted} examples failed (see the output above)"
    assert elapsed < BUDGET_S, f"{name}: the examples took {elapsed:.1f} s"


def test_core_examples_are_doctests() -> None:
    # Every module that shows an example shows it as a doctest: no "Example::" literal blocks left.
    for path in [*sorted((ROOT / "core").glob("*.py")), *sorted((ROOT / "ftsmc").glob("*.py"))]:
        assert "Example::" not in path.read_text(), f"{path.relative_to(ROOT)}: an Example:: block, not a doctest"
    finder = doctest.DocTestFinder()
    with_examples = [n for n in ["ftsmc.core", *CORE_MODULES]
                     if any(t.examples for t in finder.find(importlib.import_module(n)))]
    for name in ("", "batch", "bounds", "gainmap", "metrics", "model", "overrides", "presets", "scenario",
                 "signals", "simulate", "trace", "tune", "worst"):
        name = f"ftsmc.core.{name}".rstrip(".")
        assert name in with_examples, name


def _sections(doc: str) -> set[str]:
    return set(re.findall(r"^\s*(\w+)\n\s*-{3,}\s*$", doc, re.M))


@pytest.mark.parametrize("name", ftsmc.__all__)
def test_every_exported_name_has_a_numpydoc_docstring(name: str) -> None:
    obj = getattr(ftsmc, name)
    doc = inspect.getdoc(obj) or ""
    sections = _sections(doc)
    assert "Examples" in sections and ">>> " in doc, f"ftsmc.{name}: no Examples section with a doctest"
    if inspect.isclass(obj):
        return
    params = [p for p in inspect.signature(obj).parameters.values()]
    if params:
        assert "Parameters" in sections, f"ftsmc.{name}: no Parameters section"
    assert "Returns" in sections or "Yields" in sections, f"ftsmc.{name}: no Returns section"


def test_one_loader_in_the_notebook_namespace() -> None:
    # ftsmc.load takes a preset name, a file or a Scenario; the exact loaders stay in ftsmc.core.
    assert "load" in ftsmc.__all__
    for name in ("load_preset", "load_scenario"):
        assert name not in ftsmc.__all__ and not hasattr(ftsmc, name), name
        assert callable(getattr(ftsmc.core, name)), name
    assert ftsmc.load("vdp-test1") == ftsmc.core.load_preset("vdp-test1")


def test_the_reference_is_importable_without_path_edits() -> None:
    # pyproject's pythonpath = ["."]: the tests import bench.reference as a package.
    import bench.reference

    assert callable(bench.reference.simulate_reference)
    edit = "sys.path." + "insert"  # split, so this file does not match itself
    for path in sorted((ROOT / "tests").glob("test_*.py")):
        assert edit not in path.read_text(), f"{path.name} edits sys.path"
