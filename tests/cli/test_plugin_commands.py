"""Every command that loads a preset takes --plugin: the pendulum of examples/plugins through each."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import ftsmc
from ftsmc.app.cli import main
from ftsmc.core import plant_types
from ftsmc.core.layout import X_DQ
from ftsmc.core.live import LiveRun
from ftsmc.core.plugins import load_plugin, unload_plugin

ROOT = Path(__file__).parents[2]
PLUGIN = str(ROOT / "examples" / "plugins" / "pendulum.py")
PRESET = str(ROOT / "examples" / "plugins" / "pendulum.json")


@pytest.fixture(autouse=True)
def forget_the_plugin():
    yield
    unload_plugin(PLUGIN)  # the CLI loaded it into this process: later tests see the built-ins only
    assert plant_types.plant_kinds() == ("vdp", "arm")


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
