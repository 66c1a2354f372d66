"""Every command that loads a preset takes --plugin: the pendulum of examples/plugins through each, and
its generalized super-twisting law (its own gain as an axis and a tuned gain, live mode); a broken
law file is one line and exit 2."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import ftsmc
from ftsmc.app.cli import main
from ftsmc.core import laws, model, plant_types
from ftsmc.core.layout import X_DQ
from ftsmc.core.live import LiveRun
from ftsmc.core.plugins import load_plugin, unload_plugin

ROOT = Path(__file__).parents[2]
PLUGIN = str(ROOT / "examples" / "plugins" / "pendulum.py")
PRESET = str(ROOT / "examples" / "plugins" / "pendulum.json")
LAW_PLUGIN = str(ROOT / "examples" / "plugins" / "gsta.py")
LAW_PRESET = str(ROOT / "examples" / "plugins" / "vdp-gsta.json")


@pytest.fixture(autouse=True)
def forget_the_plugin():
    yield
    for path in (PLUGIN, LAW_PLUGIN):  # the CLI loaded it into this process: later tests see the built-ins only
        unload_plugin(path)
    assert plant_types.plant_kinds() == ("vdp", "arm")
    assert laws.law_names() == laws.LAW_NAMES and model.gain_names() == model.GAIN_NAMES


def ftsmc_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("command", [
    ["run", PRESET, "--t-final", "0.5", "--json"],
    ["bounds", PRESET, "--json"],
    ["sweep", PRESET, "--t-final", "0.5", "--n", "3"],
    ["dt-study", PRESET, "--t-final", "0.5", "--ts", "1e-4:4e-4:2", "--run", "STA"],
    ["worst", PRESET, "--t-final", "0.5", "--budget", "10", "--json"],
    ["tune", PRESET, "--t-final", "0.5", "--minimize", "iae", "--budget", "10", "--runs", "NFNTSMC-ADO", "--json"],
    ["schema"],
], ids=lambda c: c[0])
def test_each_command_runs_the_plug_in_plant(command, tmp_path) -> None:
    extra = ["--out", str(tmp_path / "out")] if command[0] in ("sweep", "dt-study", "worst", "tune") else []
    code, out, err = ftsmc_cli(*command, "--plugin", PLUGIN, *extra)
    assert code == 0, err
    if command[0] == "bounds":  # Theorem 2's bounds of the gains: the plant does not enter them
        assert json.loads(out)["bound_total"] > 0
    else:
        assert "pendulum" in out + "".join(p.read_text() for p in tmp_path.rglob("*") if p.is_file())
    if command[0] == "run":
        runs = json.loads(out)
        assert runs and all(r["status"] == "ok" for r in (runs if isinstance(runs, list) else runs["runs"]))


def test_without_the_plugin_the_preset_is_refused_in_one_line() -> None:
    code, _, err = ftsmc_cli("run", PRESET, "--t-final", "0.1")
    assert code == 2 and err.count("\n") == 1 and "plant.kind" in err and "pendulum" in err, err


def test_live_mode_runs_and_kicks_the_plug_in_plant() -> None:
    load_plugin(PLUGIN)
    sc = ftsmc.load(PRESET)
    loop = LiveRun(sc, sc.runs[1])
    t, sig = loop.advance(200)
    assert loop.status == "ok" and t.size == 200 and np.isfinite(sig["x1"]).all()
    before = float(loop.X[X_DQ, 0])
    loop.kick(0, 0.1)  # 0.1 N m s on the pivot: dθ' = impulse / (m l²) = 0.4 rad/s
    assert float(loop.X[X_DQ, 0]) - before == pytest.approx(0.1 / (1.0 * 0.5 * 0.5), rel=1e-12)


@pytest.mark.parametrize("command", [
    ["run", LAW_PRESET, "--t-final", "0.5", "--json"],
    ["run", "vdp-test2", "--t-final", "0.5", "--add", "gsta", "--set", "gains.gsta_k3=4", "--json"],
    ["map", LAW_PRESET, "--t-final", "0.3", "--x", "gsta_k3=1:4:2", "--y", "sta_k2=5:12:2", "--run", "GSTA"],
    ["sweep", LAW_PRESET, "--t-final", "0.3", "--n", "2", "--set", "controller=gsta"],
    ["dt-study", LAW_PRESET, "--t-final", "0.3", "--ts", "1e-4:4e-4:2", "--run", "GSTA"],
    ["tune", LAW_PRESET, "--t-final", "0.3", "--minimize", "iae", "--budget", "10", "--runs", "GSTA",
     "--gains", "gsta_k3=0.5:6", "--json"],
], ids=lambda c: c[0] + ("-add" if "--add" in c else ""))
def test_each_command_runs_the_plug_in_law(command, tmp_path) -> None:
    extra = ["--out", str(tmp_path / "out")] if command[0] in ("map", "sweep", "dt-study", "tune") else []
    code, out, err = ftsmc_cli(*command, "--plugin", LAW_PLUGIN, *extra)
    assert code == 0, err
    assert "GSTA" in out + "".join(p.read_text() for p in tmp_path.rglob("*") if p.is_file() and p.suffix != ".png")
    if command[0] == "run":
        runs = json.loads(out)
        runs = runs if isinstance(runs, list) else runs["runs"]
        gsta = [r for r in runs if r["controller"] == "gsta"]
        assert gsta and all(r["status"] == "ok" for r in runs)


def test_without_the_law_plugin_its_preset_is_refused_in_one_line() -> None:
    code, _, err = ftsmc_cli("run", LAW_PRESET, "--t-final", "0.1")
    assert code == 2 and err.count("\n") == 1 and "gsta" in err and "--plugin FILE" in err, err


def test_a_broken_law_file_is_one_line_and_exit_2(tmp_path) -> None:
    path = tmp_path / "broken_law.py"
    path.write_text("from numba import njit\nimport ftsmc\n\n@njit\ndef surface(e1, g):\n    return (e1,)\n\n"
                    "@njit\ndef reaching(s, w, g):\n    return s\n\n"
                    "ftsmc.register_law('broken', gains=['smc_c'], surface=surface, reaching=reaching)\n")
    code, _, err = ftsmc_cli("run", "vdp-test1", "--t-final", "0.1", "--plugin", str(path))
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"ftsmc: error: {path}: law 'broken': surface returned 1 value(s)"), err


def test_live_mode_runs_the_plug_in_law() -> None:
    load_plugin(LAW_PLUGIN)
    sc = ftsmc.load(LAW_PRESET)
    run = next(r for r in sc.runs if r.controller == "gsta")
    loop = LiveRun(sc, run)
    t, sig = loop.advance(300)
    assert loop.status == "ok" and t.size == 300 and np.isfinite(sig["u"]).all()
    whole = ftsmc.simulate(ftsmc.override(sc, t_final=299 * sc.dt), run)
    np.testing.assert_array_equal(sig["u"][:, 0], whole["u"][:, 0])  # live is the whole run, window by window
