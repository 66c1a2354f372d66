"""``ftsmc serve``'s start message tells the truth (issue 20, item 9): the cache check asks numba's
index the way numba will, so a warm start is recognised, says nothing about compiling, and every
start prints the time its warm-up really took."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ftsmc.app.dashboard import server
from ftsmc.core import load_preset, simulate
from ftsmc.core.jitcache import cache_dir, cache_files
from ftsmc.core.kernel import run_kernel


def _python(code: str, env: dict[str, str], cwd: Path | None = None, timeout: float = 300) -> str:
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=timeout,
                         cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def kernel_cache(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """A private NUMBA_CACHE_DIR holding only this session's compiled kernel (copied: no 30-90 s
    compile), so the check cannot lean on anything else a test happened to leave in the cache."""
    sc = load_preset("vdp-test1")
    simulate(sc, sc.runs[0])  # the kernel is in the shared cache now (compiled or loaded)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path_factory.mktemp("numba"))}
    target = Path(_python("from ftsmc.core.jitcache import cache_dir; from ftsmc.core.kernel import run_kernel; "
                          "print(cache_dir(run_kernel))", env).strip())
    target.mkdir(parents=True, exist_ok=True)
    copied = [shutil.copy2(f, target) for f in cache_files(run_kernel)]
    assert copied, f"no cached kernel in {cache_dir(run_kernel)}"
    _python("from ftsmc.app.dashboard.server import warm_up; warm_up()", env)  # as a first start would
    return env


def test_after_a_warm_up_the_check_says_cached(kernel_cache: dict[str, str]) -> None:
    check = ("from ftsmc.app.dashboard.server import kernel_cached, startup_message; "
             "c = kernel_cached(); print(c); print(startup_message(c))")
    cached, message = _python(check, kernel_cache).splitlines()
    assert cached == "True"
    assert "compil" not in message and "15 s" not in message and "cache" in message


def test_an_empty_cache_says_compiling_without_a_made_up_duration(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    check = ("from ftsmc.app.dashboard.server import kernel_cached, startup_message; "
             "c = kernel_cached(); print(c); print(startup_message(c))")
    cached, message = _python(check, env).splitlines()
    assert cached == "False"
    assert "compiling the simulation kernel" in message and "took" not in message and "15 s" not in message


def test_a_recorded_compile_time_is_what_the_next_compile_announces(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(server, "last_compile_seconds", lambda d: 96.4)
    assert "took 96 s last time on this machine" in server.startup_message(False)
    monkeypatch.setattr(server, "last_compile_seconds", lambda d: None)
    assert "took" not in server.startup_message(False)
    assert "compil" not in server.startup_message(True)
    assert server.warm_up_message(True, 1.62) == "ftsmc: warm-up done in 1.6 s"
    assert "compiled" in server.warm_up_message(False, 96.4) and "96.4 s" in server.warm_up_message(False, 96.4)


USER = """
import sys
from numba import njit
import dep
from ftsmc.core.jitcache import key_cache_on_sources

@njit(cache=True)
def f(x):
    return dep.g(x)

key_cache_on_sources(f, sys.modules[__name__], dep)
"""


def _dep(folder: Path, factor: float) -> None:
    (folder / "dep.py").write_text(textwrap.dedent(f"""
        from numba import njit

        @njit(cache=True, inline="always")
        def g(x):
            return {factor} * x
    """))


def test_cache_holds_follows_the_sources_and_records_the_compile_time(tmp_path: Path) -> None:
    (tmp_path / "user.py").write_text(USER)
    _dep(tmp_path, 3.0)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(tmp_path)}
    ask = ("import user; from ftsmc.core.jitcache import cache_holds, last_compile_seconds as l; "
           "print(cache_holds(user.f), l(user.f))")
    assert _python(ask, env, tmp_path).split() == ["False", "None"]
    _python("import user; from ftsmc.core.jitcache import record_compile_seconds as r; user.f(2.0); "
            "r(user.f, 12.5)", env, tmp_path)
    assert _python(ask, env, tmp_path).split() == ["True", "12.5"]
    st = (tmp_path / "user.py").stat()
    _dep(tmp_path, 5.0)  # an edit of an inlined module: numba's own key (user.py's stamp) is unchanged
    os.utime(tmp_path / "user.py", ns=(st.st_atime_ns, st.st_mtime_ns))
    assert _python(ask, env, tmp_path).split() == ["False", "12.5"]  # stale; the last duration stays known


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.serial  # a start-up, timed
def test_a_cached_start_prints_no_compile_claim_and_the_real_time(kernel_cache: dict[str, str]) -> None:
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "ftsmc", "serve", "--port", str(port)], env=kernel_cache,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = proc.stdout.readline()
        assert first.startswith("ftsmc: loading the simulation kernel from numba's cache"), first
        assert "compil" not in first and " s " not in first and "about" not in first, first
        end = time.monotonic() + 60
        line = ""
        while "ftsmc dashboard:" not in line and time.monotonic() < end:  # the URL first (issue 24)
            line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}" in line and "compil" not in line, line
        done = proc.stdout.readline()
        assert done.startswith("ftsmc: warm-up done in ") and done.rstrip().endswith(" s"), done
        seconds = float(done.split(" in ")[1].split()[0])
        assert 0 < seconds < 60
    finally:
        proc.terminate()
        proc.wait(timeout=30)
