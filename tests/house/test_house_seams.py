"""Big files split at their own seams (issue 21, item 3): the scenario model apart from its file
format, the safe file writes in one module, the Dask part of the batch engine in its own, the tour's
model, facts and content apart. Each name lives in one module, and the layering holds."""

from __future__ import annotations

import ast
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from ftsmc.core import dask as core_dask
from ftsmc.core import export, files, model, scenario

ROOT = Path(__file__).resolve().parents[2]


def _imports_at_import_time(module: str) -> set[str]:
    """The ftsmc and distributed modules a fresh interpreter has loaded after ``import module``."""
    code = (f"import sys, {module}; print('\\n'.join(m for m in sys.modules "
            "if m.startswith(('ftsmc.', 'distributed', 'msgspec'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    return set(out.split())


def _module_level_imports(path: Path) -> set[str]:
    """The modules ``path`` imports at its top level (not inside functions)."""
    found: set[str] = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom):
            found.add("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def test_the_model_knows_nothing_of_the_file_format() -> None:
    top = _module_level_imports(ROOT / "core" / "model.py")
    # The model sits on the registry of laws alone (its controller names and labels): never on the file
    # format, validation or I/O.
    assert {m for m in top if m.startswith(".")} <= {".laws"}, top
    assert model.Scenario.__module__ == "ftsmc.core.model"
    assert {g.name for g in model.GAIN_SPECS} == set(model.GAIN_NAMES)
    # the file format reads the model's annotations, and writes a model back to an equal one
    sc = scenario.load_scenario(ROOT / "presets" / "vdp-test1.json")
    assert isinstance(sc, model.Scenario) and scenario.scenario_from_dict(sc.to_dict()) == sc


def test_every_name_is_defined_in_one_module() -> None:
    def defined(mod) -> set[str]:
        tree = ast.parse(Path(mod.__file__).read_text())
        names = set()
        for node in tree.body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                names.add(node.name)
            elif isinstance(node, (ast.Assign, ast.AnnAssign)):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                names.update(t.id for t in targets if isinstance(t, ast.Name))
        return names

    from ftsmc.core import batch

    pairs = [(model, scenario), (files, export), (files, scenario), (core_dask, batch)]
    for a, b in pairs:
        twice = (defined(a) & defined(b)) - {"__all__"}
        assert not twice, f"{a.__name__} and {b.__name__} both define {sorted(twice)}"
    for name in ("write_bytes_atomic", "write_files_atomic", "check_output", "protect_inputs", "read_limited",
                 "ExportError", "remove_stale_temporaries", "may_write"):
        assert getattr(files, name).__module__ == "ftsmc.core.files"
    for name in ("dask_client", "dask_timeout", "wait_for_workers", "warm_kernel", "run_dask"):
        assert getattr(core_dask, name).__module__ == "ftsmc.core.dask"


def test_batch_and_dask_import_in_one_direction() -> None:
    assert not any(m.endswith("dask") for m in _module_level_imports(ROOT / "core" / "batch.py"))
    assert ".batch" in _module_level_imports(ROOT / "core" / "dask.py")
    assert not (ROOT / "core" / "dask_plugin.py").exists()
    loaded = _imports_at_import_time("ftsmc.core.batch")
    assert "ftsmc.core.dask" not in loaded  # a local batch does not load the cluster part
    loaded = _imports_at_import_time("ftsmc.core.dask")
    assert not any(m.startswith("distributed") for m in loaded)  # nor does importing it load Dask


def test_the_worker_plugin_travels_by_name() -> None:
    pytest.importorskip("distributed")
    from distributed.diagnostics.plugin import WorkerPlugin

    plugin = core_dask.kernel_warmup()
    assert isinstance(plugin, WorkerPlugin) and plugin.name == "ftsmc-kernel-warmup"
    data = pickle.dumps(plugin)
    assert b"ftsmc.core.dask" in data and b"kernel_warmup" in data  # a reference a worker imports
    again = pickle.loads(data)
    assert isinstance(again, WorkerPlugin) and type(again) is type(plugin)


def test_the_tour_is_its_model_its_facts_and_its_steps() -> None:
    tour = ROOT / "app" / "dashboard" / "tour"
    from ftsmc.app.dashboard.tour import facts, steps
    from ftsmc.app.dashboard.tour import model as tour_model

    layers = {name: {m for m in _module_level_imports(tour / f"{name}.py") if "dashboard.tour" in m}
              for name in ("model", "facts", "steps")}
    assert layers["model"] == set()  # the model needs neither the numbers nor the texts
    assert layers["facts"] == {"ftsmc.app.dashboard.tour.model"}
    assert layers["steps"] == {"ftsmc.app.dashboard.tour.model", "ftsmc.app.dashboard.tour.facts"}
    assert _module_level_imports(tour / "steps.py") <= {"__future__"} | layers["steps"]  # data only
    assert all(step.facts is None or step.facts.__module__ == facts.__name__ for step in steps.STEPS)
    assert steps.STEPS[0].__class__ is tour_model.TourStep
    # was 1.2k lines with the model and the facts in it; the texts alone are about 40 lines a step
    # (19 steps: 700 lines; 23: 870)
    assert len((tour / "steps.py").read_text().splitlines()) < 42 * len(steps.STEPS)
    unused = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--select", "F841,F401",
                             "--output-format", "concise", str(tour)], capture_output=True, text=True)
    if "No module named ruff" not in unused.stderr:
        assert unused.returncode == 0, unused.stdout
