"""Plug-in laws (core/plugins.py's register_law, core/plugin_laws.py): super-twisting written as a
plug-in gives the built-in's traces and maps, a plug-in law's gains are the preset's, the schema's
and the overrides', bad laws give one line, Dask workers get the law."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftsmc
from ftsmc.core import laws, model
from ftsmc.core.plugins import PluginError, load_plugin, unload_plugin
from ftsmc.core.scenario import ScenarioError, scenario_from_dict
from ftsmc.core.verdict import judge
from tests.support.plugin_files import refused, write_plugin

HERE = Path(__file__).parents[1] / "support" / "plugins"
ROOT = Path(__file__).parents[2]
CLONE = HERE / "sta_clone.py"
GSTA = ROOT / "examples" / "plugins" / "gsta.py"


@pytest.fixture(scope="module")
def plugin_laws():
    for path in (CLONE, GSTA):
        load_plugin(path)
    yield
    for path in (CLONE, GSTA):  # the registry is the process's: later tests see the built-ins only
        unload_plugin(path)
    assert laws.law_names() == laws.LAW_NAMES and model.gain_names() == model.GAIN_NAMES


def with_runs(sc, *runs: tuple[str, bool]):
    d = sc.to_dict()
    x0 = d["runs"][0]["x0"]
    d["runs"] = [{"controller": c, "observer": o, "x0": x0} for c, o in runs]
    return scenario_from_dict(d)


@pytest.mark.parametrize(("preset", "t_final"), [("vdp-test2", 1.5), ("arm-test1", 0.5)])
def test_super_twisting_as_a_plug_in_gives_the_built_in_traces(plugin_laws, preset, t_final):
    sc = with_runs(ftsmc.load(preset, t_final=t_final), ("sta", False), ("sta_clone", False), ("sta", True),
                   ("sta_clone", True))
    trs = ftsmc.simulate_all(sc)
    for a, b in ((trs[0], trs[1]), (trs[2], trs[3])):
        assert a.status == b.status == "ok" and b.controller == "sta_clone"
        np.testing.assert_array_equal(a.t, b.t)
        for name, x in a.signals.items():
            np.testing.assert_array_equal(b[name], x, err_msg=f"{preset} {a.label} {name}")
    np.testing.assert_array_equal(ftsmc.all_metrics(trs[1])["iae"], ftsmc.all_metrics(trs[0])["iae"])


def test_a_plug_in_law_map_is_the_built_in_map(plugin_laws):
    """9 cells: the built-in law's go through the lockstep kernel, the plug-in's run by run."""
    x, y = ftsmc.parse_axis("sta_k1=2:6:3"), ftsmc.parse_axis("sta_k2=5:12:3", "--y")
    base = ftsmc.load("vdp-test2", t_final=1.0)
    a = ftsmc.run_map(with_runs(base, ("sta", False)), x, y, workers=1)
    b = ftsmc.run_map(with_runs(base, ("sta_clone", False)), x, y, workers=1)
    for metric in ("reaching_time", "iae", "chattering", "max_abs_u"):
        np.testing.assert_allclose(b.grid(metric), a.grid(metric), rtol=0, atol=1e-12, equal_nan=True)


def test_a_plug_in_law_map_on_a_local_cluster_equals_threads_bit_for_bit(plugin_laws, dask_cluster):
    sc = with_runs(ftsmc.load("vdp-test2", t_final=0.5), ("gsta", False))
    x, y = ftsmc.parse_axis("gsta_k3=1:4:2"), ftsmc.parse_axis("sta_k2=5:12:2", "--y")
    local = ftsmc.run_map(sc, x, y, workers=2)
    remote = ftsmc.run_map(sc, x, y, scheduler=dask_cluster)
    for metric in ("reaching_time", "iae", "chattering"):
        np.testing.assert_array_equal(remote.grid(metric), local.grid(metric))
    assert len(set(local.grid("iae").ravel().tolist())) == 4  # the plug-in's own gain moves the runs


def test_a_plug_in_law_reads_its_own_gains_from_the_preset_and_the_overrides(plugin_laws):
    sc = ftsmc.load("vdp-test2", "controller=gsta", "gains.gsta_k3=3.5", t_final=0.3)
    assert {r.controller for r in sc.runs} == {"gsta"} and sc.gains["gsta_k3"] == (3.5,)
    assert sc.gains["gsta_k4"] == (1.0,)  # the declared default
    d = sc.to_dict()
    assert d["gains"]["gsta_k3"] == 3.5 and scenario_from_dict(d) == sc
    faster = ftsmc.simulate_all(ftsmc.override(sc, gsta_k3=8.0))[0]
    slower = ftsmc.simulate_all(sc)[0]
    assert not np.array_equal(faster["u"], slower["u"])
    schema = str(ftsmc.schema())
    assert "gsta_k3" in schema and "'gsta'" in schema or '"gsta"' in schema
    # a preset written with the plug-in loaded, naming none of its laws, does not name its gains
    plain = ftsmc.load("vdp-test2").to_dict()
    assert "gsta_k3" not in plain["gains"]


def test_a_preset_naming_an_unregistered_law_is_refused_with_one_line():
    d = ftsmc.load("vdp-test2").to_dict()
    d["runs"][0]["controller"] = "pid_law"  # a plug-in law no file here registers
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(d)
    text = str(exc.value)
    assert "\n" not in text and text.startswith('runs[0].controller: "pid_law" is not allowed') and "--plugin" in text
    d = ftsmc.load("vdp-test2").to_dict()
    d["gains"]["pid_kp"] = 2.0
    with pytest.raises(ScenarioError, match=r"^gains.pid_kp: unknown key.*--plugin FILE\)$"):
        scenario_from_dict(d)


def test_a_plug_in_law_gets_no_theorem2_verdict_and_its_surface_is_drawn(plugin_laws):
    from ftsmc.app.views.sampling import surface_x2

    sc = with_runs(ftsmc.load("vdp-test2", t_final=1.0), ("gsta", True))
    tr = ftsmc.simulate_all(sc)[0]
    v = judge(sc, tr)
    assert v.status == "n/a" and v.reason == "Theorem 2 does not cover GSTA"
    x1 = np.linspace(-1.0, 1.0, 5)
    np.testing.assert_array_equal(surface_x2(sc, "gsta", x1), -sc.gain("smc_c") * x1)
    assert laws.law("gsta").surface_family == "own" and not laws.law("gsta").has_theorem2_bounds


GOOD = ("@njit\ndef surface(e1, g):\n    return g[0] * e1, g[0]\n\n"
        "@njit\ndef reaching(s, w, g):\n    return g[0] * s\n\n")


def register(name: str, gains: str = "['smc_c']", more: str = "") -> str:
    return f"ftsmc.register_law({name!r}, gains={gains}, surface=surface, reaching=reaching{more})\n"


@pytest.mark.parametrize(("case", "body", "expected"), [
    ("compile", "@njit\ndef surface(e1, g):\n    return e1.nope, 1.0\n\n"
     "@njit\ndef reaching(s, w, g):\n    return s\n\n" + register("bad_compile"),
     ["law 'bad_compile'", "surface: numba cannot compile it"]),
    ("shape", "@njit\ndef surface(e1, g):\n    return (e1,)\n\n@njit\ndef reaching(s, w, g):\n    return s\n\n"
     + register("bad_shape"), ["surface returned 1 value(s); expected a tuple (sigma(e1), sigma'(e1))"]),
    ("nan", "@njit\ndef surface(e1, g):\n    return e1, 1.0\n\n@njit\ndef reaching(s, w, g):\n    return math.nan\n\n"
     + register("bad_nan"), ["reaching is not finite at s = 0.5 with the default gains"]),
    ("clash", GOOD + register("sta"), ["law 'sta' clashes with the built-in law of that name"]),
    ("gain clash", GOOD + register("bad_gain", "[ftsmc.Gain('smc_c', 1.0)]"),
     ["gain 'smc_c' clashes with a registered gain"]),
    ("default", GOOD + register("bad_default", "[ftsmc.Gain('kx', -1.0)]"), ["gain 'kx' has default -1.0; expected kx > 0"]),
    ("unknown gain", GOOD + register("bad_ref", "['nope']"), ["gain 'nope' is not a registered gain"]),
    ("rate", GOOD + register("bad_rate", more=", state_rate=3"), ["state_rate is int; expected a function"]),
])
def test_a_bad_law_plug_in_is_one_line_naming_the_file_and_the_function(tmp_path, case, body, expected):
    path = write_plugin(tmp_path, f"law_{case.replace(' ', '_')}.py", body)
    text = refused(path, lambda: (laws.law_names(), model.gain_names()))
    for part in expected:
        assert part in text, text


def test_a_law_plug_in_that_also_registers_a_bad_one_leaves_nothing(tmp_path):
    path = write_plugin(tmp_path, "two.py", GOOD + register("first_ok", "[ftsmc.Gain('first_k', 2.0)]") + register("sta"))
    with pytest.raises(PluginError, match="clashes"):
        load_plugin(path)
    assert "first_ok" not in laws.law_names() and "first_k" not in model.gain_names()


def test_an_edited_law_reloads_as_a_new_declaration(tmp_path):
    """The edited file is a new law: a new id, its own kernel (not compiled here: a copy compiles on
    its first run, which the tests above do), its own numbers."""
    from ftsmc.core.kernel import kernel_for
    from ftsmc.core.plant_types import plant_type
    from ftsmc.core.plugin_laws import Evaluator
    from ftsmc.core.simulate import pack_gains

    path = write_plugin(tmp_path, "edit.py", GOOD + register("edited", "[ftsmc.Gain('edit_k', 2.0)]"))
    sc = ftsmc.load("vdp-test1")
    try:
        load_plugin(path)
        first = laws.law("edited")
        r1 = Evaluator(first, *pack_gains(sc), 0).reaching(0.5)
        k1 = kernel_for(plant_type("vdp"), first.id)
        unload_plugin(path)
        assert "edited" not in laws.law_names() and "edit_k" not in model.gain_names()
        path.write_text(path.read_text().replace("return g[0] * s", "return 2.0 * g[0] * s"))
        load_plugin(path)
        second = laws.law("edited")
        assert second.id != first.id and kernel_for(plant_type("vdp"), second.id) is not k1
        assert Evaluator(second, *pack_gains(sc), 0).reaching(0.5) == 2.0 * r1
    finally:
        unload_plugin(path)


def test_a_reloaded_law_names_the_same_cached_kernel(tmp_path):
    """Unloaded and loaded again, the same file is a law with a new id, and its kernel's code does
    not depend on the id: the copy has the same cache name, so numba's disk cache serves it (a
    Dask worker that registered other laws first, too)."""
    from ftsmc.core.kernel import kernel_for
    from ftsmc.core.plant_types import plant_type

    path = write_plugin(tmp_path, "again.py", GOOD + register("again", "[ftsmc.Gain('again_k', 2.0)]"))
    try:
        load_plugin(path)
        first = laws.law("again")
        name = kernel_for(plant_type("vdp"), first.id).py_func.__qualname__
        unload_plugin(path)
        load_plugin(path)
        second = laws.law("again")
        assert second.id != first.id
        assert kernel_for(plant_type("arm"), second.id).py_func.__qualname__ == name
    finally:
        unload_plugin(path)


def test_a_law_reading_required_built_in_gains_is_checked_inside_their_ranges(tmp_path):
    """alpha2 and psi2 have no default (every preset gives them): the registration check evaluates
    the law at values inside their ranges, not at 0, where psi2 - 1 < 0 would be a false alarm."""
    body = ("@njit\ndef surface(e1, g):\n    return e1, 1.0\n\n"
            "@njit\ndef reaching(s, w, g):\n    return g[0] * math.log(g[1] - 1.0 + abs(s))\n\n"
            + register("log_law", "['alpha2', 'psi2']"))
    path = write_plugin(tmp_path, "log_law.py", body)
    try:
        load_plugin(path)
        assert laws.law("log_law").gains == ("alpha2", "psi2")
    finally:
        unload_plugin(path)
