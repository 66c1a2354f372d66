"""Outputs the CLI refuses or cleans up (issue 20, items 15, 20, 21, 22).

15: an output that is one of the command's inputs (the same file by device and inode: the same
name, ``./name``, a hard link, a symlink) is refused before the work, for every command that
writes. 20: the temporaries a SIGKILL leaves are removed by the next write into that folder, and
only ours. 21: a dangling symlink and a step budget get messages that say what is wrong, with
exact numbers. 22: a read-only file (or directory) is refused as a shell's ``>`` would refuse it.
"""

from __future__ import annotations

import io
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftsmc.app.cli import build_parser, main
from ftsmc.app.cli import common as cli_mod
from ftsmc.core import files
from ftsmc.core.batch import BatchError, batch_steps, prepare, run_batch
from ftsmc.core.export import scenario_to_json
from ftsmc.core.gainmap import check_axis, map_steps, parse_axis, run_map
from ftsmc.core.model import MAX_STEPS
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.presets import load_preset, preset_names
from ftsmc.core.scenario import ScenarioError, scenario_from_dict, scenario_to_dict

SHORT = ["--t-final", "0.05"]
AXES = ["--x", "alpha2=1:2:2", "--y", "beta2=1:2:2"]


def cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main([str(a) for a in argv], stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def one_line_error(err: str) -> None:
    assert err.count("\n") == 1 and err.startswith("ftsmc: error: ") and "Traceback" not in err, err


def snapshot(d: Path) -> dict[str, tuple[bytes, int, int]]:
    """Every entry of ``d`` (recursively) with its bytes, mode and mtime: 'nothing changed' is equality."""
    out = {}
    for p in sorted(d.rglob("*")):
        st = os.lstat(p)
        data = p.read_bytes() if stat.S_ISREG(st.st_mode) else os.readlink(p).encode() if p.is_symlink() else b""
        out[str(p.relative_to(d))] = (data, stat.S_IMODE(st.st_mode), st.st_mtime_ns)
    return out


@pytest.fixture
def preset(tmp_path) -> Path:
    """A preset file of vdp-test1 cut to 0.05 s (its name stays vdp-test1)."""
    p = tmp_path / "in.json"
    d = scenario_to_dict(apply_overrides(load_preset("vdp-test1"), ["t_final=0.05"]))
    p.write_text(scenario_to_json(scenario_from_dict(d)))
    return p


# ---------------------------------------------------------------------------------------------
# Item 15: an output onto an input


@pytest.mark.parametrize("spelling", ["same", "dot", "absolute", "hard link", "symlink"])
@pytest.mark.parametrize("flag", ["--out", "--save-preset"])
def test_run_refuses_an_output_that_is_its_input(tmp_path, preset, monkeypatch, spelling, flag) -> None:
    monkeypatch.chdir(tmp_path)
    target = {"same": "in.json", "dot": "./in.json", "absolute": str(preset)}.get(spelling)
    if spelling == "hard link":
        os.link(preset, tmp_path / "hard.json")
        target = "hard.json"
    elif spelling == "symlink":
        (tmp_path / "sym.json").symlink_to("in.json")
        target = "sym.json"
    before = snapshot(tmp_path)
    code, out, err = cli("run", "in.json", flag, target)
    assert code == 2 and "the same file as the input in.json" in err, err
    one_line_error(err)
    assert out == "" and snapshot(tmp_path) == before


def test_run_refuses_two_outputs_onto_one_file(tmp_path, preset) -> None:
    out = tmp_path / "both.json"
    code, _, err = cli("run", preset, "--out", out, "--save-preset", tmp_path / "." / "both.json")
    assert code == 2 and "are the same file" in err
    one_line_error(err)
    assert not out.exists()


def test_a_shipped_preset_is_an_input_too(tmp_path) -> None:
    args = build_parser().parse_args(["run", "vdp-test1"])
    (path,) = cli_mod._input_files(args)
    assert path.is_file() and path.name == "vdp-test1.json"
    figures = cli_mod._input_files(build_parser().parse_args(["figures"]))
    assert sorted(p.stem for p in figures) == preset_names() and all(p.is_file() for p in figures)


def _folder_case(tmp_path: Path, preset: Path, command: str) -> tuple[list[str], str]:
    """The argv of ``command`` writing into tmp_path/d, and the output name there that will be the input."""
    if command == "sweep":
        return ["sweep", "SRC", "--n", "2", "--out", "d"], "sweep-vdp-test1.csv"
    if command == "map":
        return ["map", "SRC", *AXES, "--metric", "iae", "--out", "d"], "map-vdp-test1-iae.html"
    if command == "dt-study":
        return ["dt-study", "SRC", "--ts", "1e-4:1e-3:2", "--out", "d"], "dt-study-vdp-test1.html"
    return ["tune", "SRC", "--pareto", "settling_time,max_abs_u", "--budget", "20", "--out", "d"], "front0.json"


@pytest.mark.serial  # "before the work" is timed (under 20 s)
@pytest.mark.parametrize("command", ["sweep", "map", "dt-study", "pareto"])
def test_folder_commands_refuse_an_input_among_their_outputs_before_the_work(tmp_path, preset, monkeypatch,
                                                                             command) -> None:
    monkeypatch.chdir(tmp_path)
    argv, name = _folder_case(tmp_path, preset, command)
    d = tmp_path / "d"
    d.mkdir()
    src = d / name  # the preset file itself sits where an output goes (any name loads if it exists)
    os.replace(preset, src)
    before = snapshot(tmp_path)
    t0 = time.perf_counter()
    code, out, err = cli(*[str(src) if a == "SRC" else a for a in argv])
    assert code == 2 and "the same file as the input" in err and name in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before
    assert time.perf_counter() - t0 < 20  # refused before the work, not after it


@pytest.mark.parametrize("command", ["tune", "worst"])
def test_tune_and_worst_refuse_their_preset_as_the_output(tmp_path, preset, command) -> None:
    link = tmp_path / "link.json"
    link.symlink_to(preset)
    argv = (["tune", preset, "--minimize", "settling_time", "--budget", "20"] if command == "tune"
            else ["worst", preset, "--budget", "10"])
    before = snapshot(tmp_path)
    code, _, err = cli(*argv, "--out", link)
    assert code == 2 and "the same file as the input" in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before


def test_figures_refuse_a_figure_file_that_is_an_input(tmp_path, monkeypatch) -> None:
    # The figures read the shipped presets; a stand-in here, so that a broken check cannot hurt them.
    stand_in = tmp_path / "preset.json"
    stand_in.write_text("{}")
    monkeypatch.setattr(cli_mod, "_input_files", lambda args: [stand_in])
    d = tmp_path / "figs"
    d.mkdir()
    (d / "fig01.html").symlink_to(stand_in)
    before = snapshot(tmp_path)
    code, _, err = cli("figures", "--only", "1", "--no-png", "--out", d)
    assert code == 2 and "fig01.html: the same file as the input" in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before


def test_the_writer_itself_refuses_a_protected_input(tmp_path) -> None:
    src = tmp_path / "src.json"
    src.write_text("keep")
    with files.protect_inputs([src]):
        with pytest.raises(files.ExportError, match="the same file as the input"):
            files.write_files_atomic({tmp_path / "new.csv": b"x", src: b"gone"})
    assert src.read_text() == "keep" and not (tmp_path / "new.csv").exists()
    files.write_bytes_atomic(src, b"now allowed")  # outside the command, an ordinary file
    assert src.read_text() == "now allowed"


# ---------------------------------------------------------------------------------------------
# Item 20: what a SIGKILL leaves


_KILL_AT_RENAME = """
import os, signal, sys
real_replace = os.replace

def replace(src, dst):  # every temporary of the write complete, none renamed (numba's cache is left alone)
    if ".ftsmc-" in os.fspath(src):
        os.kill(os.getpid(), signal.SIGKILL)
    return real_replace(src, dst)

os.replace = replace
from ftsmc.app.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _temporaries(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.startswith(".") and p.name.endswith(".tmp"))


@pytest.mark.parametrize("argv, prefix", [
    (["map", "vdp-test1", "--t-final", "0.05", *AXES, "--metric", "iae", "--metric", "max_abs_u", "--out", "D"],
     ".map-vdp-test1"),
    (["run", "vdp-test1", "--t-final", "0.05", "--out", "D/traces.npz"], ".traces.npz"),
])
def test_temporaries_a_sigkill_left_go_with_the_next_write_and_only_ours(tmp_path, argv, prefix) -> None:
    d = tmp_path / "D"
    d.mkdir()
    (d / "map-vdp-test1.csv").write_text("an earlier map")
    argv = [a.replace("D", str(d)) if a.startswith("D") else a for a in argv]
    r = subprocess.run([sys.executable, "-c", _KILL_AT_RENAME, *argv], capture_output=True, text=True, timeout=300)
    assert r.returncode == -signal.SIGKILL, r.stderr
    left = _temporaries(d)
    assert left and all(n.startswith(prefix) for n in left), left
    # no 0600 leftover: the temporary had the file's mode from its first byte
    assert {stat.S_IMODE(os.stat(d / n).st_mode) for n in left} == {0o666 & ~_umask()}
    # not ours, or ours but alive: they stay
    foreign = [".notes.tmp", ".map-vdp-test1.csv.tmp", "map-x.csv.ftsmc-1-abcdefgh.tmp"]
    for name in foreign:
        (d / name).write_text("someone else's")
    live = d / f".other.csv.ftsmc-{os.getpid()}-abcdefgh.tmp"  # this process, writing now
    live.write_text("in progress")
    reused = d / f".old.csv.ftsmc-{os.getpid()}-zzzzzzzz.tmp"  # this pid, but written before this process began
    reused.write_text("stale")
    an_hour_ago = _process_start() - 3600
    os.utime(reused, (an_hour_ago, an_hour_ago))
    code, _, err = cli("run", "vdp-test1", *SHORT, "--out", d / "x.csv")
    assert code == 0, err
    assert _temporaries(d) == sorted([".notes.tmp", ".map-vdp-test1.csv.tmp", live.name])
    assert (d / "map-x.csv.ftsmc-1-abcdefgh.tmp").exists()  # not hidden: not a name we make
    assert (d / "map-vdp-test1.csv").read_text() == "an earlier map"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _process_start() -> float:
    info = files._process(os.getpid())
    assert info is not None
    return info[1]


def test_old_style_temporaries_go_unless_a_process_holds_them(tmp_path) -> None:
    stale = tmp_path / ".map-vdp-test1.csv.k2j3h4l5.tmp"  # the name the issue found (before the pid was in it)
    held = tmp_path / ".map-vdp-test1-iae.html.q9w8e7r6.tmp"
    stale.write_bytes(b"x" * 1000)
    stale.chmod(0o600)
    held.write_bytes(b"y")
    with open(held, "rb"):
        removed = files.remove_stale_temporaries(tmp_path)
        assert removed == [stale.name] and held.exists() and not stale.exists()
    assert files.remove_stale_temporaries(tmp_path) == [held.name]


def test_a_killed_writer_that_is_not_yet_reaped_counts_as_gone(tmp_path) -> None:
    child = subprocess.Popen([sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"])
    try:
        deadline = time.time() + 30
        while (files._process(child.pid) or ("?",))[0] != "Z" and time.time() < deadline:
            time.sleep(0.05)  # a zombie until waited for: os.kill(pid, 0) still succeeds
        assert files._process(child.pid)[0] == "Z"
        tmp = tmp_path / f".a.csv.ftsmc-{child.pid}-abcdefgh.tmp"
        tmp.write_text("left")
        assert files.remove_stale_temporaries(tmp_path) == [tmp.name]
    finally:
        child.wait()


def test_a_temporary_of_a_running_writer_stays(tmp_path) -> None:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        time.sleep(0.2)
        tmp = tmp_path / f".a.csv.ftsmc-{child.pid}-abcdefgh.tmp"
        tmp.write_text("being written")
        assert files.remove_stale_temporaries(tmp_path) == [] and tmp.exists()
    finally:
        child.kill()
        child.wait()
    assert files.remove_stale_temporaries(tmp_path) == [tmp.name]


# ---------------------------------------------------------------------------------------------
# Item 21: messages that say what is wrong


@pytest.mark.parametrize("argv", [["sweep", "vdp-test1", "--n", "2", "--t-final", "0.1"],
                                  ["map", "vdp-test1", *SHORT, *AXES, "--metric", "iae"],
                                  ["figures", "--only", "1", "--no-png"]])
@pytest.mark.parametrize("below", [False, True])
def test_an_output_folder_at_a_dangling_symlink_is_explained(tmp_path, argv, below) -> None:
    link = tmp_path / "maps"
    link.symlink_to(tmp_path / "nowhere")
    before = snapshot(tmp_path)
    code, _, err = cli(*argv, "--out", link / "sub" if below else link)
    assert code == 2 and "File exists" not in err, err
    assert f"{link} is a symbolic link to {tmp_path / 'nowhere'}, which does not exist" in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before
    loop = tmp_path / "loop"
    loop.symlink_to("loop")
    code, _, err = cli(*argv, "--out", loop)
    assert code == 2 and f"{loop} is a symbolic link to loop, which loops" in err, err
    one_line_error(err)


def test_an_output_file_at_a_broken_or_looping_symlink_is_explained(tmp_path) -> None:
    far = tmp_path / "far.csv"
    far.symlink_to("/nonexistent-dir/x.csv")
    code, _, err = cli("run", "vdp-test1", *SHORT, "--out", far)
    assert code == 2 and "a symbolic link to /nonexistent-dir/x.csv, whose directory /nonexistent-dir does not exist" in err
    one_line_error(err)
    loop = tmp_path / "loop.csv"
    loop.symlink_to("loop.csv")
    code, _, err = cli("run", "vdp-test1", *SHORT, "--out", loop)
    assert code == 2 and "a symbolic link that loops" in err, err
    one_line_error(err)
    # a dangling link whose directory exists is followed, as a shell's > would: the target is created
    near = tmp_path / "near.csv"
    near.symlink_to("made.csv")
    code, _, err = cli("run", "vdp-test1", *SHORT, "--out", near)
    assert code == 0 and (tmp_path / "made.csv").read_text().startswith("run,t,") and near.is_symlink()


def test_the_map_budget_message_shows_the_exact_excess() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.05"])
    x, y = parse_axis("alpha2=1:2:3"), parse_axis("beta2=1:2:3")
    steps = map_steps(sc, check_axis(sc, x, "--x"), check_axis(sc, y, "--y"))
    with pytest.raises(BatchError) as exc:
        run_map(sc, x, y, max_steps=steps - 1)
    assert f"{steps:,} > {steps - 1:,} (1 over the budget)" in str(exc.value), exc.value
    assert steps > 1000  # thousands separators are in play


def test_the_batch_budget_message_shows_the_exact_excess() -> None:
    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=0.05"])
    variants = [["alpha2=2"], ["alpha2=3"]]
    steps = batch_steps(prepare(sc, variants, None)[1], 1)
    with pytest.raises(BatchError) as exc:
        run_batch(sc, variants, runs=[0], max_steps=steps - 1)
    assert f"{steps:,} > {steps - 1:,} (1 over the budget)" in str(exc.value), exc.value


def test_the_per_run_and_sample_budgets_show_the_exact_excess() -> None:
    d = scenario_to_dict(load_preset("vdp-test1"))
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(dict(d, t_final=5.000001, dt=1e-6))  # ":.0f" printed 5000001 next to "at most 5000000"
    assert f"5.000001/1e-06 = 5,000,001 > {MAX_STEPS:,} (1 over the budget)" in str(exc.value), exc.value
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(dict(d, t_final=1.0, dt=5e-324))  # more steps than a float holds
    assert f"= inf > {MAX_STEPS:,}" in str(exc.value), exc.value
    # a run of exactly the budget is one, whatever the division's last bit says: 2.43/4.86e-07 =
    # 5,000,000.000000001 was refused as "5000000 steps is over the budget; expected at most 5000000"
    for t_final, dt in ((2.43, 4.86e-07), (5.0000001, 1e-6)):
        assert scenario_from_dict(dict(d, t_final=t_final, dt=dt, options=dict(d["options"], max_samples=1000))
                                  ).n_steps == MAX_STEPS
    code, _, err = cli("run", "vdp-test1", "--t-final", "30", "--set", "options.max_samples=200000")
    assert code == 2 and "200,000 samples x 3 runs = 600,000 > 400,000 (200,000 over the budget)" in err, err


def test_sweep_and_dt_study_budgets_show_the_exact_excess(tmp_path) -> None:
    # 100,000 runs x 20,001 steps (t_final 2, dt 1e-4, counted as the batch counts: steps + 1)
    code, _, err = cli("sweep", "vdp-test1", "--n", "100000", "--t-final", "2", "--out", tmp_path / "s")
    assert code == 2 and "100,000 runs x 20,001 steps = 2,000,100,000 > 2,000,000,000 (100,000 over the budget)" in err
    one_line_error(err)
    from ftsmc.core.tsstudy import STUDY_STEP_BUDGET, ts_study

    sc = apply_overrides(load_preset("vdp-test1"), ["t_final=100", "dt=1e-4"])
    import numpy as np

    with pytest.raises(ScenarioError) as exc:
        ts_study(sc, np.full(101, 1e-3))
    assert f"101 runs x 1,000,000 steps = 101,000,000 > {STUDY_STEP_BUDGET:,} (1,000,000 over the budget)" \
        in str(exc.value), exc.value


# ---------------------------------------------------------------------------------------------
# Item 22: read-only outputs


@pytest.mark.parametrize("mode", [0o444, 0o400, 0o555])
@pytest.mark.parametrize("flag", ["--out", "--save-preset"])
def test_a_read_only_file_is_refused_as_a_shell_redirect_would(tmp_path, mode, flag) -> None:
    target = tmp_path / "ro.json"
    target.write_text("keep me")
    target.chmod(mode)
    before = snapshot(tmp_path)
    code, out, err = cli("run", "vdp-test1", *SHORT, flag, target)
    assert code == 2 and "Permission denied" in err and f"mode {mode:04o}" in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before
    target.chmod(0o644)  # writable again: replaced, and keeps its mode
    code, _, err = cli("run", "vdp-test1", *SHORT, flag, target)
    assert code == 0 and target.read_text() != "keep me" and stat.S_IMODE(target.stat().st_mode) == 0o644


@pytest.mark.parametrize("command", ["tune", "worst"])
def test_tune_and_worst_refuse_a_read_only_preset_before_the_work(tmp_path, command) -> None:
    target = tmp_path / "ro.json"
    target.write_text("keep me")
    target.chmod(0o444)
    argv = (["tune", "vdp-test1", *SHORT, "--minimize", "settling_time", "--budget", "20"] if command == "tune"
            else ["worst", "vdp-test3", *SHORT, "--budget", "10"])
    code, _, err = cli(*argv, "--out", target)
    assert code == 2 and "Permission denied" in err, err
    one_line_error(err)
    assert target.read_text() == "keep me"


def test_a_read_only_output_in_a_folder_refuses_the_whole_map(tmp_path) -> None:
    d = tmp_path / "maps"
    d.mkdir()
    (d / "map-vdp-test1.csv").write_text("old csv")
    ro = d / "map-vdp-test1-iae.html"
    ro.write_text("old html")
    ro.chmod(0o444)
    before = snapshot(tmp_path)
    code, _, err = cli("map", "vdp-test1", *SHORT, *AXES, "--metric", "iae", "--out", d)
    assert code == 2 and "map-vdp-test1-iae.html: Permission denied" in err, err
    one_line_error(err)
    assert snapshot(tmp_path) == before  # not even the CSV


def test_a_read_only_directory_takes_no_new_file(tmp_path) -> None:
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    try:
        code, _, err = cli("run", "vdp-test1", *SHORT, "--out", d / "t.csv")
        assert code == 2 and "Permission denied" in err and "directory" in err, err
        one_line_error(err)
        code, _, err = cli("sweep", "vdp-test1", "--n", "2", "--t-final", "0.1", "--out", d / "sub")
        assert code == 2 and "Permission denied" in err, err
        assert list(d.iterdir()) == []
    finally:
        d.chmod(0o755)


def test_the_write_bit_rule_for_root_and_others(tmp_path) -> None:
    f = tmp_path / "f"
    f.write_text("")
    for mode, owner_may in ((0o644, True), (0o444, False), (0o464, False), (0o200, True)):
        f.chmod(mode)
        assert files.may_write(f, os.stat(f)) is owner_may, oct(mode)


def test_odd_names_of_ours_are_handled(tmp_path) -> None:
    huge = tmp_path / ".a.csv.ftsmc-99999999999999999999-abcdefgh.tmp"  # no pid is that large
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    newline = tmp_path / f".a\nb.csv.ftsmc-{int(gone.stdout)}-abcdefgh.tmp"  # its writer has exited
    for p in (huge, newline):
        p.write_text("left")
    assert sorted(files.remove_stale_temporaries(tmp_path)) == sorted([huge.name, newline.name])


def test_the_compile_time_note_uses_the_one_atomic_writer(tmp_path) -> None:
    from types import SimpleNamespace

    from ftsmc.core.jitcache import last_compile_seconds, record_compile_seconds

    index = tmp_path / "kernel.nbi"
    fake = SimpleNamespace(_cache=SimpleNamespace(_cache_file=SimpleNamespace(_index_path=str(index))))
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    left = tmp_path / f".kernel.ftsmc-seconds.ftsmc-{int(gone.stdout)}-abcdefgh.tmp"  # a killed start's
    left.write_text("1.0\n")
    record_compile_seconds(fake, 12.5)
    assert last_compile_seconds(fake) == 12.5
    assert _temporaries(tmp_path) == []


def test_a_failed_rename_names_the_file_not_the_temporary(tmp_path, monkeypatch) -> None:
    real_replace = os.replace

    def vanished(src, dst):  # another machine's cleanup took the temporary
        if ".ftsmc-" not in os.fspath(src):
            return real_replace(src, dst)
        os.unlink(src)
        raise FileNotFoundError(2, "No such file or directory", src)

    monkeypatch.setattr(files.os, "replace", vanished)
    target = tmp_path / "t.csv"
    code, _, err = cli("run", "vdp-test1", *SHORT, "--out", target)
    assert code == 2 and f"{target}: No such file" in err and ".tmp" not in err, err
    one_line_error(err)
