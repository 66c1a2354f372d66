"""Plug-in plants (core/plugins.py): the built-ins written as plug-ins give their traces and maps, the
pendulum obeys its own equation of motion, bad plug-ins give one line, Dask workers get the plug-in."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import ftsmc
from ftsmc.core import plant_types
from ftsmc.core.plugins import load_plugin, unload_plugin
from ftsmc.core.scenario import ScenarioError, scenario_from_dict
from tests.support.plugin_files import refused, write_plugin

HERE = Path(__file__).parents[1] / "support" / "plugins"
ROOT = Path(__file__).parents[2]
PENDULUM = ROOT / "examples" / "plugins" / "pendulum.py"


FILES = (HERE / "vdp_affine.py", HERE / "arm_mechanism.py", PENDULUM)


@pytest.fixture(scope="module")
def plugins():
    for path in FILES:
        load_plugin(path)
    yield plant_types.PLANTS
    for path in FILES:  # the registry is the process's: later tests see the built-ins only
        unload_plugin(path)
    assert plant_types.plant_kinds() == ("vdp", "arm")


def as_kind(sc, kind: str):
    """``sc`` with its plant declared as ``kind`` (same parameters, by name)."""
    t = plant_types.plant_type(kind)
    d = sc.to_dict()
    d["plant"] = {"kind": kind, "params": {p: d["plant"]["params"][p] for p in t.param_names}}
    return scenario_from_dict(d)


def test_the_van_der_pol_circuit_as_a_plug_in_gives_the_built_in_traces(plugins):
    sc = ftsmc.load("vdp-test2", t_final=1.5)
    d = sc.to_dict()
    d["runs"] += [{"controller": c, "x0": [1.0, 0.0]} for c in ("fntsmc", "ntsmc", "smc", "smc_bl", "sta")]
    sc = scenario_from_dict(d)
    built_in = ftsmc.simulate_all(sc)
    plug = ftsmc.simulate_all(as_kind(sc, "vdp_affine"))
    assert len(built_in) == len(plug) == 7
    for a, b in zip(built_in, plug):
        assert a.status == b.status == "ok"
        np.testing.assert_array_equal(a.t, b.t)
        for name, x in a.signals.items():
            # to 1e-12 of the signal's size; D_dot is a difference quotient over one step of D, whose
            # rounding differences it divides by dt
            tol = np.full(x.shape, 1e-12 * max(1.0, float(np.max(np.abs(x)))) / (sc.dt if name == "D_dot" else 1.0))
            if a.controller == "sta" and name in ("u", "u_cmd"):
                # k1 |s|^1/2 has an infinite slope at s = 0: a rounding of s there is 5e-12 of u (measured)
                tol[np.abs(a.signals["s"]) < 1e-8] = 1e-10
            assert np.all(np.abs(b.signals[name] - x) <= tol), (a.label, name, float(np.max(np.abs(b.signals[name] - x))))


def test_the_arm_as_a_two_channel_plug_in_gives_the_built_in_traces(plugins):
    sc = ftsmc.load("arm-test1", t_final=0.5)
    built_in = ftsmc.simulate_all(sc)
    plug = ftsmc.simulate_all(as_kind(sc, "arm_mechanism"))
    for a, b in zip(built_in, plug):
        for name in ("x1", "x2", "u", "s", "D_hat"):
            np.testing.assert_allclose(b.signals[name], a.signals[name], rtol=0, atol=1e-9, err_msg=f"{a.label} {name}")


def test_a_plug_in_map_is_the_built_in_map(plugins):
    sc = ftsmc.load("vdp-test1", t_final=1.0)
    x, y = ftsmc.parse_axis("alpha2=1:4:3"), ftsmc.parse_axis("beta2=0.5:5:2", "--y")
    a = ftsmc.run_map(sc, x, y, workers=1)
    b = ftsmc.run_map(as_kind(sc, "vdp_affine"), x, y, workers=1)
    for metric in ("reaching_time", "iae", "max_abs_u"):
        np.testing.assert_allclose(b.grid(metric), a.grid(metric), rtol=0, atol=1e-12, equal_nan=True)


def test_a_plug_in_map_is_its_cells_simulated_one_by_one(plugins):
    """A map of 9 cells (enough for the batch's lockstep groups, which cover built-in plants only)."""
    from ftsmc.core.metrics import all_metrics

    sc = ftsmc.load(str(PENDULUM.with_suffix(".json")), t_final=0.5)
    x, y = ftsmc.parse_axis("alpha2=1:4:3"), ftsmc.parse_axis("beta2=0.5:5:3", "--y")
    m = ftsmc.run_map(sc, x, y, workers=1)
    for iy, b2 in enumerate(y.values):
        for ix, a2 in enumerate(x.values):
            cell = ftsmc.override(sc, alpha2=float(a2), beta2=float(b2))
            tr = ftsmc.simulate(cell, cell.runs[0])
            assert m.grid("iae")[iy, ix] == all_metrics(tr)["iae"][0]


def test_the_pendulum_obeys_its_equation_of_motion(plugins):
    """Finite differences of the recorded q' against f + B (u + d) at the held u (trapezoid over each step)."""
    sc = ftsmc.load(str(PENDULUM.with_suffix(".json")), "options.max_samples=10000", t_final=0.3)
    p = sc.plant.params
    for tr in ftsmc.simulate_all(sc):
        assert tr.status == "ok"
        t = tr.t
        q, dq, u, d = (tr.signals[k][:, 0] for k in ("x1", "x2", "u", "d"))
        h = np.diff(t)
        assert np.allclose(h, sc.dt)

        def accel(qk, dqk, uk, dk):
            return (uk + dk - p.b * dqk - p.m * p.g * p.l * np.sin(qk)) / (p.m * p.l * p.l)

        held = u[:-1]  # u is applied over [t_k, t_k+1)
        predicted = 0.5 * (accel(q[:-1], dq[:-1], held, d[:-1]) + accel(q[1:], dq[1:], held, d[1:]))
        measured = np.diff(dq) / h
        scale = np.max(np.abs(measured)) + 1.0
        assert np.max(np.abs(measured - predicted)) < 1e-5 * scale, tr.label
        assert np.max(np.abs(np.diff(q) / h - 0.5 * (dq[:-1] + dq[1:]))) < 1e-5 * (np.max(np.abs(dq)) + 1.0)


def test_the_pendulum_runs_its_three_laws_with_a_verdict(plugins):
    res = ftsmc.run(str(PENDULUM.with_suffix(".json")), t_final=2.0)
    assert [tr.label for tr in res.traces] == ["NFNTSMC-ADO", "STA", "SMC-BL"]
    rows = res.metrics()
    assert all(math.isfinite(r["reaching_time"]) for r in rows[:2])
    assert res.verdicts["NFNTSMC-ADO"].status == "applies"
    assert res.verdicts["STA"].status == "n/a"


def test_an_unregistered_kind_is_refused_with_one_line():
    d = ftsmc.load("vdp-test1").to_dict()
    d["plant"] = {"kind": "no_such_plant"}
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(d)
    text = str(exc.value)
    assert "\n" not in text and "plant.kind" in text and "no_such_plant" in text and "vdp" in text


GOOD_MASS = "@njit\ndef mass(q, p):\n    return (p[0],)\n\n"
GOOD_BIAS = "@njit\ndef bias(q, dq, p):\n    return (p[0] * math.sin(q[0]),)\n\n"


def register(kind: str, mass: str = "mass", bias: str = "bias") -> str:
    return f"ftsmc.register_plant({kind!r}, channels=1, mass={mass}, bias={bias}, params=[Param('m', 1.0)])\n"


@pytest.mark.parametrize(("case", "body", "expected"), [
    ("import", "raise RuntimeError('boom')\n", ["does not import (line 5)", "RuntimeError: boom"]),
    ("syntax", "def broken(:\n", ["does not import", "SyntaxError"]),
    ("compile", "@njit\ndef mass(q, p):\n    return (q.nope,)\n\n" + GOOD_BIAS + register("bad_compile"),
     ["plant 'bad_compile'", "mass: numba cannot compile it"]),
    ("shape", "@njit\ndef mass(q, p):\n    return (1.0, 2.0)\n\n" + GOOD_BIAS + register("bad_shape"),
     ["mass returned 2 value(s) at x0; expected a tuple of 1"]),
    ("nan", GOOD_MASS + "@njit\ndef bias(q, dq, p):\n    return (math.nan,)\n\n" + register("bad_nan"),
     ["bias is not finite at x0"]),
    ("singular", "@njit\ndef mass(q, p):\n    return (0.0 * p[0],)\n\n" + GOOD_BIAS + register("bad_singular"),
     ["singular at x0"]),
    ("clash", GOOD_MASS + GOOD_BIAS + register("arm"), ["plant kind 'arm' clashes with the built-in plant"]),
    ("none", "x = 1\n", ["registers no plant"]),
])
def test_a_bad_plug_in_is_one_line_naming_the_file_and_the_function(tmp_path, case, body, expected):
    text = refused(write_plugin(tmp_path, f"p_{case}.py", body), lambda: dict(plant_types.PLANTS))
    for part in expected:
        assert part in text, text


def test_the_cli_refuses_a_bad_plug_in_with_exit_2(tmp_path, capsys):
    from ftsmc.app.cli import main

    path = write_plugin(tmp_path, "p_bad.py", "raise ValueError('nope')\n")
    assert main(["run", "vdp-test1", "--t-final", "0.1", "--plugin", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"ftsmc: error: {path}: does not import"), err


def test_a_plug_in_map_on_a_local_cluster_equals_threads_bit_for_bit(plugins, dask_cluster):
    sc = as_kind(ftsmc.load("vdp-test1", t_final=0.5), "vdp_affine")
    x, y = ftsmc.parse_axis("alpha2=1:4:2"), ftsmc.parse_axis("beta2=0.5:5:2", "--y")
    local = ftsmc.run_map(sc, x, y, workers=2)
    remote = ftsmc.run_map(sc, x, y, scheduler=dask_cluster)
    for metric in ("reaching_time", "iae", "chattering"):
        np.testing.assert_array_equal(remote.grid(metric), local.grid(metric))


def test_plug_in_parameters_validate_against_their_declared_range(plugins):
    d = ftsmc.load(str(PENDULUM.with_suffix(".json"))).to_dict()
    d["plant"]["params"]["l"] = -1.0
    with pytest.raises(ScenarioError, match=r"plant.params.l: -1.0 is not allowed; expected l > 0"):
        scenario_from_dict(d)
    t = plant_types.plant_type("pendulum")
    assert dataclasses.asdict(t.defaults()) == {"m": 1.0, "l": 0.5, "b": 0.1, "g": 9.81}
    assert "pendulum" in str(ftsmc.schema())


def test_an_installed_package_registers_through_the_entry_point_group(tmp_path, monkeypatch):
    from ftsmc.core import plugins

    (tmp_path / "spring_plugin.py").write_text(
        "from numba import njit\nimport ftsmc\n\n"
        "@njit\ndef drift(q, dq, p):\n    return (-p[0] * q[0],)\n\n"
        "@njit\ndef input_gain(q, p):\n    return (1.0,)\n\n"
        "ftsmc.register_plant('ep_spring', channels=1, drift=drift, input_gain=input_gain, "
        "params=[ftsmc.Param('k', 4.0)])\n")
    dist = tmp_path / "spring_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: spring-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[ftsmc.plugins]\nspring = spring_plugin\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(plugins, "_ENTRY_POINTS_DONE", [])
    try:
        assert plugins.load_entry_points() == ("ep_spring",)
        assert plant_types.plant_type("ep_spring").channels == 1
        assert plugins.load_entry_points() == ()  # once per process
    finally:
        if "ep_spring" in plant_types.PLANTS:
            plant_types.unregister_plant("ep_spring")
        sys.modules.pop("spring_plugin", None)
