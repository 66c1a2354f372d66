"""Reliability and security: bad input gets one clear message and changes nothing, diverging gains
are reported and leave the dashboard usable, files are written atomically, runs are deterministic,
and no user input reaches an evaluator, a pickle or a shell.

The dashboard checks run a real viser server on a free loopback port and drive it through the
headless websocket client of tests/support/viser_client.py, the way a browser tab would.
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import copy
import io
import json
import math
import mimetypes
import os
import re
import tempfile
import threading
import time
import tracemalloc
import uuid as uuid_mod
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import ftsmc.core.export as export_mod
import ftsmc.core.files as files_mod
from ftsmc.app.cli import build_parser, main
from ftsmc.app.dashboard import Dashboard
from ftsmc.app.dashboard.model.state import AS_PRINTED_FLAGS
from ftsmc.core import load_preset, preset_names
from ftsmc.core.model import GAIN_NAMES, MAX_STEPS
from ftsmc.core.scenario import MAX_FILE_BYTES, ScenarioError, parse_scenario_json
from ftsmc.core.simulate import Cancelled, simulate
from tests.support.dash_tabs import served, settled, tab
from tests.support.json_paths import json_paths, json_values
from tests.support.viser_client import ViserClient

ROOT = Path(__file__).resolve().parents[2]
WAIT = 30.0  # s: room for a loaded 2-core CI machine; timing is not what these tests measure

pytestmark = pytest.mark.timeout(300)


# ---------------------------------------------------------------------------------------------
# Helpers


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def upload(client: ViserClient, button_uuid: str, filename: str, content: bytes) -> None:
    """Upload a file the way the browser does: a start message, then the content in one part."""
    transfer = uuid_mod.uuid4().hex
    client.send({"type": "FileTransferStartUpload", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "filename": filename, "mime_type": "application/json", "part_count": 1, "size_bytes": len(content)})
    client.send({"type": "FileTransferPart", "source_component_uuid": button_uuid, "transfer_uuid": transfer,
                 "part_index": 0, "content": content}, timeout=WAIT)


def widget_values(app) -> dict:
    """Every value a tab's panels show: each gain slider, each scenario widget, the preset."""
    out = {f"gain {k}": h.value for k, h in app.gains_panel.sliders.items()}
    for key, w in app.scenario_panel.widgets.items():
        for i, h in enumerate(w if isinstance(w, tuple) else (w,)):
            out[f"{key}.{i}"] = h.value
    out.update({f"variant {k}": b.value for k, b in app.scenario_panel.variants.items()})
    out["preset"] = app.scenario_panel.preset.value
    out["preset options"] = tuple(app.scenario_panel.preset.options)
    return out


def state_of(app) -> tuple:
    """The model (gains, options, runs, timing, ...) and every widget value of a tab."""
    return (copy.deepcopy(app.model.to_dict()), widget_values(app), app.preset_label, app.requests)


@pytest.fixture(scope="module")
def dash():
    with served("vdp-test1") as d:
        yield d


@pytest.fixture(scope="module")
def vdp_tab(dash):
    """One tab kept open for the upload fuzzing (a new tab per example would be slow)."""
    with tab(dash) as (client, app):
        yield client, app


# ---------------------------------------------------------------------------------------------
# Uploads through the running server: bad files get a notification and change nothing


PRESETS = {name: load_preset(name).to_dict() for name in preset_names()}
GOOD = json.dumps(PRESETS["vdp-test2"])

json_value = json_values(max_size=4, max_leaves=20)


@st.composite
def mutated_preset(draw) -> bytes:
    d = copy.deepcopy(PRESETS[draw(st.sampled_from(sorted(PRESETS)))])
    paths = list(json_paths(d))
    path = paths[draw(st.integers(0, len(paths) - 1))]
    value = draw(st.one_of(json_value, st.sampled_from([1e308, -1e308, 1e-320, 0, -1, "", [], {}, None])))
    target = d
    for p in path[:-1]:
        target = target[p]
    target[path[-1]] = value
    return json.dumps(d).encode()


SPECIAL_TEXT = st.sampled_from([
    GOOD.replace('"dt": 0.0001', '"dt": NaN'),
    GOOD.replace('"dt": 0.0001', '"dt": Infinity'),
    GOOD.replace('"dt": 0.0001', '"dt": 1e999'),
    GOOD.replace('"t_final": 10.0', '"t_final": 1e300'),
    GOOD.replace('"dt": 0.0001', '"dt": 1e-12'),  # over the step budget
    GOOD[: len(GOOD) // 2],
    re.sub(r'"alpha2": [-0-9.e]+', '"alpha2": -Infinity', GOOD, count=1),
    "[" * 20_000 + "]" * 20_000,
    '{"a": ' * 3000 + "1" + "}" * 3000,
    "", "null", "[]", "{}", '"text"', "1e999",
])

bad_file = st.one_of(
    st.binary(max_size=300),
    json_value.map(lambda v: json.dumps(v).encode()),
    mutated_preset(),
    SPECIAL_TEXT.map(str.encode),
    SPECIAL_TEXT.map(lambda s: s.encode("utf-16")),
    st.just(GOOD.encode("utf-16")),
    st.just(GOOD.encode("utf-32")),
    st.just(b"\xef\xbb\xbf" + GOOD.encode() + b"\xff"),
    st.just((GOOD + " " * (MAX_FILE_BYTES + 10)).encode()),  # over the size limit, valid JSON otherwise
)


def _locally_invalid(content: bytes) -> bool:
    try:
        parse_scenario_json(content)
    except ScenarioError:
        return True
    return False


def _check_rejected(client, app, filename: str, content: bytes) -> None:
    before = state_of(app)
    mark = client.mark()
    upload(client, app.export_panel.upload._impl.uuid, filename, content)
    msg = client.wait_for_message("NotificationShowMessage", after=mark, timeout=WAIT)
    props = msg.data["props"]
    assert props["title"] == f"{filename}: not loaded"
    body = props["body"]
    assert body and "\n" not in body and len(body) < 400 and "Traceback" not in body
    assert ":" in body  # "<key>: <what is wrong>"
    assert props.get("color") == "red"
    time.sleep(0.05)  # anything the upload might (wrongly) have started would show by now
    assert state_of(app) == before


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large])
@given(content=bad_file, name=st.sampled_from(["bad.json", "preset.json", "x.txt", "ü ñ.json"]))
def test_bad_uploads_notify_and_change_nothing(vdp_tab, capfd, content: bytes, name: str) -> None:
    assume(_locally_invalid(content))
    client, app = vdp_tab
    _check_rejected(client, app, name, content)
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err and "Exception" not in out + err


def test_upload_over_the_size_limit_and_deep_nesting_are_refused(vdp_tab, capfd) -> None:
    client, app = vdp_tab
    big = (GOOD + " " * (2 * MAX_FILE_BYTES)).encode()
    _check_rejected(client, app, "huge.json", big)
    assert "too large" in client.messages("NotificationShowMessage")[-1].data["props"]["body"]
    _check_rejected(client, app, "deep.json", ("[" * 200_000 + "]" * 200_000).encode())
    _check_rejected(client, app, "nan.json", re.sub(r'"alpha1": [-0-9.e]+', '"alpha1": NaN', GOOD, count=1).encode())
    assert "gains.alpha1" in client.messages("NotificationShowMessage")[-1].data["props"]["body"]
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err


def test_a_good_upload_after_bad_ones_still_loads(dash) -> None:
    with tab(dash) as (client, app):
        _check_rejected(client, app, "bad.json", b"{")
        d = copy.deepcopy(PRESETS["vdp-test3"])
        d["name"] = "after-bad"
        published = app.published
        upload(client, app.export_panel.upload._impl.uuid, "good.json", json.dumps(d).encode())
        settled(app, published + 1)
        assert app.last.scenario.name == "after-bad"
        assert app.preset_label == "upload: after-bad"


# ---------------------------------------------------------------------------------------------
# Hostile widget values from a tab: refused, explained, nothing changes


def test_out_of_range_values_sent_by_a_tab_are_refused(dash, capfd) -> None:
    with tab(dash) as (client, app):
        w = app.scenario_panel.widgets
        cases = [
            (w["dt"], math.nan), (w["dt"], -1.0), (w["dt"], math.inf), (w["dt"], 0.0),
            (w["tf"], math.inf), (w["tf"], -5.0), (w["tf"], 1e12),
            (app.gains_panel.sliders[("alpha1", 0)], -3.0), (app.gains_panel.sliders[("phi1", 0)], 1.5),
            (app.gains_panel.sliders[("psi2", 0)], 0.5), (app.gains_panel.sliders[("mu", 0)], math.nan),
            (w["noise"], -1.0), (w["noise"], math.inf),
        ]
        model = copy.deepcopy(app.model.to_dict())
        requests = app.requests
        for handle, value in cases:
            mark = client.mark()
            client.set_value(handle._impl.uuid, value)
            warning = app.scenario_panel.warning._impl.uuid

            def warned(c) -> bool:  # a new warning for this value, not the last case's
                return any(m.data.get("uuid") == warning and "Not applied" in str(m.data["updates"].get("_markdown"))
                           for m in c.messages("GuiUpdateMessage", after=mark))

            client.wait_for(warned, timeout=WAIT, what=f"a warning for {handle.label} = {value}")
            assert app.model.to_dict() == model, (handle.label, value)
            assert app.requests == requests
            assert not client.messages("NotificationShowMessage", after=mark)
        out, err = capfd.readouterr()
        assert "Traceback" not in out + err


def test_dt_and_duration_widgets_cannot_exceed_the_step_budget(dash) -> None:
    """The widgets' own ranges (dt >= 1e-6 s, duration <= 120 s) allow 1.2e8 steps; the same
    validation as a preset file refuses anything over MAX_STEPS, whichever widget asks for it."""
    with tab(dash) as (client, app):
        w = app.scenario_panel.widgets
        assert w["tf"].max / w["dt"].min > MAX_STEPS  # the widget limits alone would not hold
        client.set_value(w["dt"]._impl.uuid, 1e-5)  # 5 s / 1e-5 = 5e5 steps: allowed
        settled(app, app.published + 1)
        assert app.last.scenario.dt == 1e-5
        requests = app.requests
        for handle, value, _steps in ((w["tf"], 120.0, 1.2e7), (w["tf"], 60.0, 6e6), (w["dt"], 9e-7, 5.6e6),
                                     (w["tf"], 1e9, 1e14)):
            mark = client.mark()
            client.set_value(handle._impl.uuid, value)
            warning = app.scenario_panel.warning._impl.uuid

            def warned(c) -> bool:
                el = c.element(warning)
                return el is not None and el.updated_seq > mark and "budget" in (el.content or "")

            client.wait_for(warned, timeout=WAIT, what=f"the step-budget warning for {value}")
            tf, dt = (value, 1e-5) if handle is w["tf"] else (5.0, value)
            assert f"too many steps for one run: {tf!r}/{dt!r} = {round(tf / dt):,} &#62; {MAX_STEPS:,}" \
                in app.scenario_panel.warning.content
            assert app.requests == requests
            assert (app.model.dt, app.model.t_final) == (1e-5, 5.0)
        assert app.last.scenario.n_steps <= MAX_STEPS


# ---------------------------------------------------------------------------------------------
# Diverging gains: the kernel stops, the dashboard says so and stays usable


def test_diverging_gain_is_shown_and_the_tab_recovers(dash, capfd) -> None:
    with tab(dash) as (client, app):
        metrics = app.results.metrics_html._impl.uuid
        status = app.status._impl.uuid
        client.set_value(app.scenario_panel.widgets["dt"]._impl.uuid, 0.01)
        settled(app, app.published + 1)
        published = app.published
        t0 = time.monotonic()
        client.set_value(app.gains_panel.sliders[("alpha2", 0)]._impl.uuid, 1e6)
        settled(app, published + 1)
        assert time.monotonic() - t0 < WAIT  # never a hang
        assert all(tr.status == "diverged" for tr in app.last.traces)
        assert all(tr.t[-1] < app.last.scenario.t_final for tr in app.last.traces)  # stopped early

        def shows_divergence(c) -> bool:
            m, s = c.element(metrics), c.element(status)
            return (m is not None and s is not None and (m.content or "").count("diverged at t = ") == 3
                    and "3 diverged" in (s.content or ""))

        client.wait_for(shows_divergence, timeout=WAIT, what="the divergence message")
        # A sane gain again: a normal result, the message is gone.
        client.set_value(app.gains_panel.sliders[("alpha2", 0)]._impl.uuid, 2.0)
        settled(app, app.published + 1)
        assert all(tr.ok for tr in app.last.traces)

        def normal(c) -> bool:
            m, s = c.element(metrics), c.element(status)
            return (m is not None and s is not None and "diverged" not in (m.content or "")
                    and "diverged" not in (s.content or "") and "pass" in (m.content or ""))

        client.wait_for(normal, timeout=WAIT, what="a normal result after the divergence")
        out, err = capfd.readouterr()
        assert "Traceback" not in out + err


@pytest.mark.parametrize("sets", [["alpha2=1e6", "dt=0.01"], ["alpha2=1e300", "t_final=0.01"],
                                  ["alpha2=1e6", "dt=0.01", "runs[0].label=two\nlines"]])
def test_diverging_cli_run_exits_1_with_one_line_per_run(sets) -> None:
    argv = ["run", "vdp-test1", "--json"]
    for s in sets:
        argv += ["--set", s]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, out, err = cli(*argv)
    assert code == 1
    lines = err.splitlines()
    assert len(lines) == 3 and all(re.match(r"ftsmc: .* diverged at t = [0-9.e+-]+ s: ", ln) for ln in lines)
    assert "Traceback" not in err
    # u reached ~1e300 before the kernel stopped: its energy overflowed, which numpy used to print as
    # a RuntimeWarning on stderr (found by the --set fuzzing below; fixed in ftsmc.core.metrics).
    assert [str(w.message) for w in caught] == []
    assert all(r["metrics"]["reaching_time"] == [None] for r in json.loads(out)["runs"])


# ---------------------------------------------------------------------------------------------
# CLI: random --set NAME=VALUE strings


NAMES = st.one_of(
    st.sampled_from(list(GAIN_NAMES) + [
        "x0", "controller", "observer", "dt", "t_final", "name", "title", "figures", "notes",
        "options.noise_std", "options.seed", "options.max_samples", "options.lambda_form",
        "options.disturbance_input", *(f"options.{f}" for f in AS_PRINTED_FLAGS), "options.nope",
        "plant.params.a", "plant.params.b", "plant.params.m2", "plant.kind", "plant.nominal.a", "plant.load_change",
        "plant.load_change.t", "disturbance", "disturbance.amp", "disturbance.scale", "disturbance.freq_hz",
        "disturbance[0][0].amp", "disturbance[0][9].kind", "desired", "desired.amp", "init.v", "init.D_hat",
        "runs[0].x0", "runs[1].label", "runs[2].observer", "runs[7].x0", "runs", "gains", "alpha0", "alpha5",
        "runs[-1].x0", "gains.alpha1", "options", "", " ", "=", "[0]", "a.b.c.d.e",
    ]),
    st.text(max_size=15),
)
VALUES = st.one_of(
    st.sampled_from([
        "1", "0", "-1", "2.5", "1e6", "-1e6", "1e308", "1e999", "-1e999", "nan", "NaN", "inf", "-inf", "Infinity",
        "true", "false", "none", "null", "1,2", "1,2,3", "1,2,3,4,5", ",", "1,,2", "[]", "{}", "[[]]", "[1, 2]",
        '[[{"kind": "sin", "amp": 1, "freq_hz": 0.5}]]', '[[{"kind": "boom"}]]', '{"a": 1}', "[" * 500,
        "nfntsmc", "fntsmc", "ntsmc", "pid", "ideal", "difference", "torque", "0x10", "1_000", "´", "\x00",
        "__import__('os').system('true')", "$(true)", "`true`", "'; true", "eval('1')",
    ]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**20), 10**20).map(str),
    st.text(max_size=20),
)
ASSIGNMENT = st.one_of(
    st.tuples(NAMES, VALUES).map(lambda nv: f"{nv[0]}={nv[1]}"),
    st.text(max_size=25),  # no '=' at all, or several
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(preset=st.sampled_from(["vdp-test1", "arm-test2"]), sets=st.lists(ASSIGNMENT, min_size=1, max_size=3))
def test_random_set_overrides_are_exit_0_or_2_with_one_line(preset: str, sets: list[str]) -> None:
    argv = ["run", preset]
    for s in sets:
        argv += ["--set", s]
    # Last, so that no drawn t_final makes an example slow; a drawn dt still meets the budget.
    argv += ["--set", "t_final=0.002", "--json"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, out, err = cli(*argv)
    # A warning would print two more lines on the real stderr (numpy's overflow warnings did).
    assert [str(w.message) for w in caught] == []
    assert "Traceback" not in out + err
    if code == 2:
        assert out == ""
        assert err.count("\n") == 1 and err.startswith("ftsmc: error: "), err
    elif code == 1:  # a valid override that makes the loop diverge: one line per run that did
        lines = err.splitlines()
        assert lines and all("diverged at t = " in ln for ln in lines), err
        json.loads(out)
    else:
        assert code == 0, err
        assert err == ""
        json.loads(out)


@pytest.mark.parametrize("argv, needle", [
    (["run", "/no/such/file.json"], "/no/such/file.json"),
    (["run", "no-such-preset"], "no-such-preset"),
    (["run", "vdp-test1", "--out", "."], "directory"),
    (["run", "vdp-test1", "--save-preset", "."], "directory"),
    (["run", "vdp-test1", "--out", "x.pkl"], ".pkl"),
    (["run", "vdp-test1", "--t-final", "nan"], "t_final"),
    (["run", "vdp-test1", "--t-final", "inf"], "t_final"),
    (["run", "vdp-test1", "--dt", "-1e-4"], "dt"),
    (["run", "vdp-test1", "--set", "t_final=1e9"], "steps"),
    (["bounds", "vdp-test1", "--set", "theta=2"], "gains.theta"),
    (["sweep", "vdp-test3", "--n", "1000000"], "--n"),
    (["sweep", "vdp-test3", "--n", "2", "--radius", "nan"], "--radius"),
    # Found by the fuzzing above: a line break in what the user typed used to split the message.
    (["run", "vdp-test1", "--set", "0\n0=1"], "0\\n0"),
    (["run", "vdp-test1", "--set", "alpha1=\n"], "alpha1"),
    (["run", "vdp-test1", "--out", "/no/such\ndir/x.csv"], "/no/such\\ndir"),
    (["run", "vdp-test1\r\nx"], "vdp-test1\\r\\nx"),
])
def test_more_bad_arguments_are_exit_2_with_one_line(argv, needle, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(*argv)
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("ftsmc: error:") and "Traceback" not in err
    assert needle in err
    assert not list(tmp_path.iterdir())


def test_a_preset_file_argument_goes_through_the_same_limits(tmp_path) -> None:
    big = tmp_path / "big.json"
    big.write_text(GOOD + " " * (MAX_FILE_BYTES + 1))
    code, _, err = cli("run", str(big))
    assert code == 2 and "too large" in err and err.count("\n") == 1
    binary = tmp_path / "bin.json"
    binary.write_bytes(os.urandom(2000))
    code, _, err = cli("run", str(binary))
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err


# ---------------------------------------------------------------------------------------------
# No user input is evaluated as code


SOURCE_DIRS = ("core", "app", "presets")
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__", "breakpoint", "input"}
FORBIDDEN_MODULES = {"pickle", "cPickle", "dill", "marshal", "shelve", "yaml", "cloudpickle", "joblib"}


def _sources(root: Path, dirs: tuple[str, ...]) -> list[Path]:
    files = [p for d in dirs for p in sorted((root / d).rglob("*.py"))]
    assert len(files) > 20
    return files


def _dotted(node: ast.AST) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return f"{_dotted(node.value)}.{node.attr}"
    return ""


def scan_sources(root: Path, dirs: tuple[str, ...]) -> list[str]:
    """Every call or import in the tree that could evaluate, unpickle or shell out."""
    problems = []
    for path in _sources(root, dirs):
        rel = path.relative_to(root)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(rel))
        for node in ast.walk(tree):
            where = f"{rel}:{getattr(node, 'lineno', '?')}"
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for n in names:
                    if n.split(".")[0] in FORBIDDEN_MODULES:
                        problems.append(f"{where}: imports {n}")
            if not isinstance(node, ast.Call):
                continue
            name = _dotted(node.func)
            if name in FORBIDDEN_CALLS or name.endswith((".eval", ".exec")) and not name.endswith("literal_eval"):
                problems.append(f"{where}: calls {name}")
            if name in ("os.system", "os.popen", "os.execv", "os.execvp", "os.spawnl", "pty.spawn"):
                problems.append(f"{where}: calls {name}")
            if name.endswith(("yaml.load", "pickle.load", "pickle.loads", "np.load", "numpy.load")):
                kw = {k.arg: k.value for k in node.keywords}
                if not ("allow_pickle" in kw and isinstance(kw["allow_pickle"], ast.Constant)
                        and kw["allow_pickle"].value is False):
                    problems.append(f"{where}: {name} without allow_pickle=False")
            for k in node.keywords:
                if k.arg == "shell" and not (isinstance(k.value, ast.Constant) and k.value.value is False):
                    problems.append(f"{where}: shell= in {name}")
                if k.arg == "allow_pickle" and not (isinstance(k.value, ast.Constant) and k.value.value is False):
                    problems.append(f"{where}: allow_pickle not False in {name}")
            if name.startswith("subprocess.") and node.args and isinstance(node.args[0], (ast.Constant, ast.JoinedStr)):
                problems.append(f"{where}: {name} with a command string")
    return problems


def test_no_evaluator_pickle_or_shell_in_the_source_tree() -> None:
    assert scan_sources(ROOT, SOURCE_DIRS) == []


def test_the_source_scan_finds_what_it_looks_for(tmp_path) -> None:
    """The scan above is not vacuous: each pattern it forbids is caught in a planted file."""
    planted = tmp_path / "core"
    planted.mkdir()
    for i in range(25):
        (planted / f"ok{i}.py").write_text("x = 1\n")
    (planted / "bad.py").write_text(
        "import pickle\nimport subprocess\nimport numpy as np\n"
        "eval(s)\nexec(s)\nsubprocess.run(c, shell=True)\nnp.load(p, allow_pickle=True)\nnp.load(p)\n"
        "__import__(m)\nsubprocess.call('ls')\nimport yaml\nyaml.load(s)\nos.system(c)\n")
    text = "\n".join(scan_sources(tmp_path, ("core",)))
    for needle in ("imports pickle", "calls eval", "calls exec", "shell=", "allow_pickle not False",
                   "np.load without allow_pickle=False", "calls __import__", "with a command string",
                   "imports yaml", "yaml.load without", "calls os.system"):
        assert needle in text, needle


def test_npz_traces_load_without_pickles(tmp_path) -> None:
    # A crafted .npz holding a pickled object array is refused by the loader, not unpickled.
    path = tmp_path / "evil.npz"
    np.savez(path, runs=np.array([{"a": 1}], dtype=object))
    with pytest.raises(files_mod.ExportError):
        export_mod.load_traces(path)


# ---------------------------------------------------------------------------------------------
# The web UI cannot read or write server files


@contextlib.contextmanager
def no_file_access():
    """Record every attempt to open, create, replace or remove a file, from any thread."""
    calls: list[str] = []
    real = {"open": builtins.open, "os.open": os.open, "os.replace": os.replace, "os.remove": os.remove,
            "os.unlink": os.unlink, "mkstemp": tempfile.mkstemp, "os.rename": os.rename}

    def spy(name):
        def f(*a, **k):
            calls.append(f"{name}{a[:1]!r}")
            return real[name](*a, **k)
        return f

    patches = [(builtins, "open"), (os, "open"), (os, "replace"), (os, "remove"), (os, "unlink"),
               (tempfile, "mkstemp"), (os, "rename")]
    keys = ["open", "os.open", "os.replace", "os.remove", "os.unlink", "mkstemp", "os.rename"]
    for (mod, attr), key in zip(patches, keys):
        setattr(mod, attr, spy(key))
    try:
        yield calls
    finally:
        for (mod, attr), key in zip(patches, keys):
            setattr(mod, attr, real[key])


def test_uploads_and_downloads_never_touch_the_filesystem(dash, tmp_path) -> None:
    with tab(dash) as (client, app):
        d = copy.deepcopy(PRESETS["vdp-test2"])
        d["name"] = "../../etc/passwd"  # a hostile name reaches neither a path nor the disk
        published = app.published
        # viser names a download's MIME type with the standard library, which reads the system's
        # /etc/mime.types once per process; load that table first so the spy sees only our handlers.
        mimetypes.init()
        with no_file_access() as calls:
            upload(client, app.export_panel.upload._impl.uuid, "../../../tmp/evil.json", json.dumps(d).encode())
            settled(app, published + 1)
            _check_rejected(client, app, "/etc/passwd", b"root:x:0:0")
            names = []
            for button in (app.export_panel.preset_button, app.export_panel.csv_button,
                           app.export_panel.npz_button, app.export_panel.json_button):
                mark = client.mark()
                client.set_value(button._impl.uuid, True)
                name, content = client.receive_download(mark, WAIT)
                names.append(name)
                assert content
        assert calls == []
        assert all("/" not in n and not n.startswith(".") for n in names), names
        assert names[0] == "etc-passwd.json"
        assert not Path("/tmp/evil.json").exists()


def test_upload_handler_and_downloads_have_no_file_calls_in_their_source() -> None:
    src = (ROOT / "app/dashboard/panels/files.py").read_text(encoding="utf-8")
    tree = ast.parse(src)
    used = {_dotted(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    file_calls = {n for n in used if n in ("open", "Path", "os.open", "os.replace", "shutil.copy")
                  or n.endswith(("write_text", "write_bytes", "read_text", "read_bytes", "write_traces",
                                 "load_scenario", "_atomic"))}
    assert file_calls == set()
    assert "parse_scenario_json" in used and "send_file_download" in {u.split(".")[-1] for u in used}


def test_the_server_binds_to_loopback_unless_told(dash) -> None:
    import inspect

    from ftsmc.app.dashboard import serve
    assert inspect.signature(Dashboard).parameters["host"].default == "127.0.0.1"
    assert inspect.signature(serve).parameters["host"].default == "127.0.0.1"
    assert build_parser().parse_args(["serve"]).host == "127.0.0.1"
    assert dash.server.get_host() == "127.0.0.1"
    # The kernel's table of listening sockets: our port is bound to 127.0.0.1 only.
    local = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        with open(table) as fh:
            for line in fh.readlines()[1:]:
                fields = line.split()
                addr, port = fields[1].rsplit(":", 1)
                if int(port, 16) == dash.port and fields[3] == "0A":  # LISTEN
                    local.append(addr)
    assert local and all(a in ("0100007F", "00000000000000000000000001000000") for a in local), local


def test_serve_passes_the_host_it_is_given(monkeypatch) -> None:
    seen = {}
    import ftsmc.app.dashboard as dashboard_pkg
    monkeypatch.setattr(dashboard_pkg, "serve",
                        lambda host, port, preset, allow_origins=(): seen.update(host=host, port=port))
    assert cli("serve", "--port", "8123")[0] == 0
    assert seen == {"host": "127.0.0.1", "port": 8123}


# ---------------------------------------------------------------------------------------------
# Atomic writes: an interrupted write leaves no half-written file and no temporary file


def test_cli_figures_and_sweep_write_only_through_the_atomic_writers() -> None:
    allowed = {"write_text_atomic", "write_bytes_atomic", "write_traces"}
    for rel in ("app/cli", "app/figures.py", "app/sweep.py"):
        # the command line is a package: its modules are checked as one (one writes through each writer)
        files = sorted((ROOT / rel).glob("*.py")) if (ROOT / rel).is_dir() else [ROOT / rel]
        tree = ast.Module(body=[n for f in files for n in ast.parse(f.read_text(encoding="utf-8")).body],
                          type_ignores=[])
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            name = _dotted(node.func)
            leaf = name.split(".")[-1]
            assert leaf not in ("write_text", "write_bytes", "savez", "savez_compressed", "save", "write_html",
                                "write_image", "to_csv", "dump"), f"{rel}:{node.lineno}: {name}"
            if leaf == "open" or name == "open":
                mode = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "mode"), None)
                assert not (isinstance(mode, ast.Constant) and set(str(mode.value)) & set("wax+")), f"{rel}:{node.lineno}"
        names = {_dotted(n.func).split(".")[-1] for n in ast.walk(tree) if isinstance(n, ast.Call)}
        if rel == "app/sweep.py":
            assert "open" not in names  # it builds the CSV and the figure in memory; cli.py writes them
        else:
            assert names & allowed, rel


def _temporaries(d: Path) -> list[Path]:
    return [p for p in d.rglob("*") if p.name.startswith(".") and p.name.endswith(".tmp")]


@pytest.mark.parametrize("ext", [".npz", ".csv", ".json"])
@pytest.mark.parametrize("fail_at", ["fsync", "replace", "interrupt"])
def test_interrupted_trace_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, ext, fail_at) -> None:
    out = tmp_path / f"traces{ext}"
    out.write_bytes(b"old content")
    written = []
    real_fsync = os.fsync

    def fsync(fd):
        written.append(os.fstat(fd).st_size)  # the temporary file holds (part of) the data by now
        if fail_at == "fsync":
            raise OSError(28, "No space left on device")
        if fail_at == "interrupt":
            raise KeyboardInterrupt
        return real_fsync(fd)

    def replace_fails(src, dst):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(files_mod.os, "fsync", fsync)
    if fail_at == "replace":
        monkeypatch.setattr(files_mod.os, "replace", replace_fails)
    code, _, err = cli("run", "vdp-test1", "--t-final", "0.05", "--out", str(out))
    assert written and written[0] > 0
    assert code == (130 if fail_at == "interrupt" else 2), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert out.read_bytes() == b"old content"
    assert _temporaries(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_interrupted_preset_figure_and_sweep_writes_leave_no_temporary(tmp_path, monkeypatch) -> None:
    def fsync(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files_mod.os, "fsync", fsync)
    code, _, err = cli("run", "vdp-test1", "--t-final", "0.05", "--save-preset", str(tmp_path / "p.json"))
    assert code == 2 and err.count("\n") == 1
    code, _, err = cli("figures", "--only", "1", "--no-png", "--t-final", "0.05", "--out", str(tmp_path / "figs"))
    assert code == 2 and err.count("\n") == 1, err
    code, _, err = cli("sweep", "vdp-test3", "--n", "2", "--t-final", "0.05", "--out", str(tmp_path / "sweep"))
    assert code == 2 and err.count("\n") == 1, err
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert files == [], files


def test_a_writer_that_fails_while_producing_its_data_creates_no_file(tmp_path, monkeypatch) -> None:
    def boom(traces):
        raise MemoryError("out of memory while encoding")

    monkeypatch.setattr(export_mod, "traces_to_csv", boom)
    out = tmp_path / "t.csv"
    with pytest.raises(MemoryError):
        export_mod.write_traces(out, simulate_all_short())
    assert list(tmp_path.iterdir()) == []


def simulate_all_short():
    from ftsmc.core import simulate_all
    sc = load_preset("vdp-test1")
    return simulate_all(replace(sc, t_final=0.05))


# ---------------------------------------------------------------------------------------------
# Determinism


def test_two_cli_runs_with_the_same_seed_write_identical_arrays(tmp_path) -> None:
    arrays = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        path = tmp_path / f"{name}.npz"
        code, _, err = cli("run", "arm-test2", "--t-final", "0.5", "--set", "options.noise_std=0.01",
                           "--set", f"options.seed={seed}", "--out", str(path))
        assert code == 0, err
        with np.load(path, allow_pickle=False) as z:
            arrays.append({k: z[k].copy() for k in z.files})
    a, b, c = arrays
    assert a.keys() == b.keys() and len(a) > 10
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k
    assert not np.array_equal(a["run0/x2"], c["run0/x2"])  # the seed matters


def test_dashboard_csv_download_is_identical_twice_and_after_resimulating(dash) -> None:
    with tab(dash) as (client, app):
        client.set_value(app.scenario_panel.widgets["noise"]._impl.uuid, 0.01)
        settled(app, app.published + 1)
        button = app.export_panel.csv_button._impl.uuid
        contents = []
        for _ in range(2):
            mark = client.mark()
            client.set_value(button, True)
            contents.append(client.receive_download(mark, WAIT)[1])
        # Move a gain away and back: the same state simulates again (chunked, cancellable) to the bit.
        slider = app.gains_panel.sliders[("alpha2", 0)]._impl.uuid
        old = app.model.gains["alpha2"][0]
        for v in (old + 1.0, old):
            client.set_value(slider, v)
            settled(app, app.published + 1)
        mark = client.mark()
        client.set_value(button, True)
        contents.append(client.receive_download(mark, WAIT)[1])
        assert len(contents[0]) > 10_000
        assert contents[0] == contents[1] == contents[2]


# ---------------------------------------------------------------------------------------------
# Found here: a cancelled run kept its buffers alive (fixed in ftsmc.core.simulate)


def test_a_cancelled_run_holds_no_buffers_while_its_exception_lives() -> None:
    """A Future keeps a run's Cancelled exception, and the exception's traceback keeps the run's
    frame. The dashboard abandons hundreds of runs in a slider storm; each used to pin its output
    buffers (and reference cycles kept them until a full garbage collection), which made the
    server's RSS grow by hundreds of MB during a storm."""
    sc = load_preset("arm-test2")
    sc = replace(sc, t_final=5.0, options=replace(sc.options, max_samples=20_000))  # 50 000 steps: chunks
    buffer_bytes = 20_000 * 17 * 2 * 8
    kept = []
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        for _ in range(5):
            try:
                simulate(sc, sc.runs[0], cancel=lambda: True)
            except Cancelled as exc:
                kept.append(exc)  # as a Future would
        held = tracemalloc.get_traced_memory()[0] - base
    finally:
        tracemalloc.stop()
    assert len(kept) == 5
    assert held < buffer_bytes / 4, held


# ---------------------------------------------------------------------------------------------
# Found here: slider callbacks queued without bound, and ran on after their tab had gone


@pytest.mark.serial  # the burst is timed to 1 s
def test_a_slider_burst_collapses_to_the_newest_value_without_queueing() -> None:
    """A slider message only stores its value; one task per panel applies the newest value per
    slider. (Each message used to run a whole edit on viser's shared pool: a tab sending faster
    than an edit took queued work without bound, and a new tab's GUI waited behind it, see
    test_load.py.)"""
    from ftsmc.app.dashboard.panels.gains import GainsPanel

    entered, release = threading.Event(), threading.Event()
    applied: list[tuple[str, int, float]] = []
    threads: set[str] = set()

    def on_gain(name: str, channel: int, value: float) -> None:
        applied.append((name, channel, value))
        threads.add(threading.current_thread().name)
        if len(applied) == 1:
            entered.set()
            assert release.wait(WAIT)

    def wait_for(predicate) -> None:
        end = time.monotonic() + WAIT
        while not predicate() and time.monotonic() < end:
            time.sleep(0.005)

    panel = GainsPanel(gui=None, on_gain=on_gain)  # the callback path needs no GUI
    panel._moved("alpha2", 0, 1.0)
    assert entered.wait(WAIT)
    t0 = time.perf_counter()
    for k in range(1000):
        panel._moved("alpha2", 0, 2.0 + k)  # returns at once: the first edit is still running
        panel._moved("beta2", 0, 0.5 + k)
    assert time.perf_counter() - t0 < 1.0
    assert applied == [("alpha2", 0, 1.0)]
    release.set()
    wait_for(lambda: len(applied) >= 3)
    assert sorted(applied[1:]) == [("alpha2", 0, 1001.0), ("beta2", 0, 999.5)]
    panel._moved("alpha2", 0, 7.0)  # idle again: applied at once
    wait_for(lambda: applied[-1] == ("alpha2", 0, 7.0))
    assert applied[-1] == ("alpha2", 0, 7.0) and len(applied) == 4
    assert all(name.startswith("ftsmc-edit") for name in threads)


def test_gain_sliders_never_queue_on_visers_callback_pool(dash) -> None:
    """Their callbacks are coroutines: viser awaits them on its event loop instead of the pool."""
    import inspect

    with tab(dash) as (client, app):
        for handle in app.gains_panel.sliders.values():
            assert all(inspect.iscoroutinefunction(cb) for cb in handle._impl.update_cb)


def test_a_tab_that_closes_while_its_gui_is_built_leaves_nothing_behind(dash) -> None:
    """The GUI is built on a thread of its own; a disconnect that arrives first is remembered."""
    with tab(dash) as (client, app):
        handle = app.client
        cid = handle.client_id
        with dash._lock:
            del dash.apps[cid]  # as if the build had not finished yet
        dash._disconnected(handle)
        assert cid in dash._gone
        late = threading.Thread(target=dash._build, args=(handle,))
        late.start()
        late.join(WAIT)
        assert cid not in dash.apps and cid not in dash._gone
        app.close()
        # Both apps of this tab are closed: no worker thread of it is left (the late one's would run on).
        end = time.monotonic() + WAIT
        while any(t.name == f"ftsmc-worker-{cid}" for t in threading.enumerate()) and time.monotonic() < end:
            time.sleep(0.01)
        assert not any(t.name == f"ftsmc-worker-{cid}" for t in threading.enumerate())


def test_callbacks_of_a_tab_that_went_away_change_nothing(dash) -> None:
    with tab(dash) as (client, app):
        pass  # the tab closes here
    end = time.monotonic() + WAIT
    while app.client.client_id in dash.apps and time.monotonic() < end:
        time.sleep(0.01)
    requests = app.requests
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        app._gain_moved("alpha2", 0, 5.0)  # as a callback still queued on the pool would
    assert app.requests == requests
    assert [str(w.message) for w in caught] == []  # viser warned "Queued ... on a closed connection"
