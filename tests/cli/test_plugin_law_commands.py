"""Every command that loads a preset takes a plug-in law too: the generalized super-twisting law of
examples/plugins through each, its own gain as an axis and a tuned gain, live mode; a broken law
file is one line and exit 2."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import ftsmc
from ftsmc.app.cli import main
from ftsmc.core import laws, model
from ftsmc.core.live import LiveRun
from ftsmc.core.plugins import load_plugin, unload_plugin

ROOT = Path(__file__).parents[2]
PLUGIN = str(ROOT / "examples" / "plugins" / "gsta.py")
PRESET = str(ROOT / "examples" / "plugins" / "vdp-gsta.json")


@pytest.fixture(autouse=True)
def forget_the_plugin():
    yield
    unload_plugin(PLUGIN)  # the CLI loaded it into this process: later tests see the built-ins only
    assert laws.law_names() == laws.LAW_NAMES and model.gain_names() == model.GAIN_NAMES


def ftsmc_cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("command", [
    ["run", PRESET, "--t-final", "0.5", "--json"],
    ["run", "vdp-test2", "--t-final", "0.5", "--add", "gsta", "--set", "gains.gsta_k3=4", "--json"],
    ["map", PRESET, "--t-final", "0.3", "--x", "gsta_k3=1:4:2", "--y", "sta_k2=5:12:2", "--run", "GSTA"],
    ["sweep", PRESET, "--t-final", "0.3", "--n", "2", "--set", "controller=gsta"],
    ["dt-study", PRESET, "--t-final", "0.3", "--ts", "1e-4:4e-4:2", "--run", "GSTA"],
    ["tune", PRESET, "--t-final", "0.3", "--minimize", "iae", "--budget", "10", "--runs", "GSTA",
     "--gains", "gsta_k3=0.5:6", "--json"],
], ids=lambda c: c[0] + ("-add" if "--add" in c else ""))
def test_each_command_runs_the_plug_in_law(command, tmp_path) -> None:
    extra = ["--out", str(tmp_path / "out")] if command[0] in ("map", "sweep", "dt-study", "tune") else []
    code, out, err = ftsmc_cli(*command, "--plugin", PLUGIN, *extra)
    assert code == 0, err
    assert "GSTA" in out + "".join(p.read_text() for p in tmp_path.rglob("*") if p.is_file() and p.suffix != ".png")
    if command[0] == "run":
        runs = json.loads(out)
        runs = runs if isinstance(runs, list) else runs["runs"]
        gsta = [r for r in runs if r["controller"] == "gsta"]
        assert gsta and all(r["status"] == "ok" for r in runs)


def test_without_the_plugin_the_preset_is_refused_in_one_line() -> None:
    code, _, err = ftsmc_cli("run", PRESET, "--t-final", "0.1")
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
    load_plugin(PLUGIN)
    sc = ftsmc.load(PRESET)
    run = next(r for r in sc.runs if r.controller == "gsta")
    loop = LiveRun(sc, run)
    t, sig = loop.advance(300)
    assert loop.status == "ok" and t.size == 300 and np.isfinite(sig["u"]).all()
    whole = ftsmc.simulate(ftsmc.override(sc, t_final=299 * sc.dt), run)
    np.testing.assert_array_equal(sig["u"][:, 0], whole["u"][:, 0])  # live is the whole run, window by window
