"""Run scenarios: pack a :class:`~ftsmc.core.model.Scenario` for the kernel and wrap the result.

``simulate(scenario, run)`` returns one :class:`~ftsmc.core.trace.Trace`; ``simulate_all`` runs every
run of a scenario, in parallel threads (the kernel releases the GIL).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .functions import fal_den, omega0_coeffs, omega_coeffs
from .kernel import kernel_for
from .layout import (
    ACT_LAG,
    ACT_QUANTUM,
    ACT_RATE_MAX,
    ACT_U_MAX,
    CONTROLLER_IDS,
    DELTA,
    DELTA0,
    ETA1,
    FAL_DEN,
    FLAG_ACTUATOR,
    FLAG_CORIOLIS_PRINTED,
    FLAG_DELAY,
    FLAG_DIST_ACCEL,
    FLAG_FEEDFORWARD_PRINTED,
    FLAG_GRAVITY_PRINTED,
    FLAG_LAMBDA_DIFF,
    FLAG_NOISE,
    FLAG_NS,
    FLAG_OBS_COMMANDED,
    FLAG_OBSERVER,
    FLAG_OMEGA_DOT_PRINTED,
    FLAG_POS_NOISE,
    FLAG_REACHING_PRINTED,
    FLAG_SENSOR,
    FLAG_VEL_DIFF,
    MU,
    N_ACT,
    N_COEFFS,
    N_FLAGS,
    N_GAINS,
    N_SIGNALS,
    N_STATE,
    NONFINITE,
    OK,
    PHI1,
    SIG_D_DOT,
    SIGMA,
    SIGMA0,
    SIGNALS,
    STATE_LIMIT,
    TERM_IDS,
    THETA,
    VARPI,
    VARPI0,
    X_CHI,
    X_D_HAT,
    X_DQ,
    X_N_RATE,
    X_N_SAT,
    X_PHI,
    X_Q,
    X_V,
    X_V1,
)
from .metrics import MetricSettings, StepMetrics, limits, new_accumulator
from .model import GAIN_NAMES, Run, Scenario, Signal, gain_row, gain_rows, gain_specs
from .plant_types import pack_params, plant_type
from .trace import Trace


def pack_gains(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Gain matrix G[gain, channel] and the derived patch coefficients K[coeff, channel]."""
    nc = sc.channels
    G = np.zeros((gain_rows(), nc))
    G[:N_GAINS] = np.array([sc.gains[name] for name in GAIN_NAMES], dtype=np.float64).reshape(N_GAINS, nc)
    for spec in gain_specs()[N_GAINS:]:  # a plug-in law's gains (core/plugin_laws.py), at their rows
        G[gain_row(spec.name)] = sc.gains.get(spec.name, (spec.default,) * nc)
    K = np.zeros((N_COEFFS, nc))
    for c in range(nc):
        K[VARPI, c], K[SIGMA, c] = omega_coeffs(G[PHI1, c], G[DELTA, c], G[THETA, c])
        K[VARPI0, c], K[SIGMA0, c] = omega0_coeffs(G[PHI1, c], G[DELTA, c])
        K[FAL_DEN, c] = fal_den(G[MU, c], G[DELTA0, c])
    return G, K


def pack_signal(sig: Signal, nc: int) -> np.ndarray:
    """Terms as rows (kind, amp, rate or 2 pi f, phase), padded to the longest channel."""
    width = max([len(ch) for ch in sig] + [1])
    out = np.zeros((nc, width, 4))
    for c, ch in enumerate(sig):
        for k, term in enumerate(ch):
            rate = term.rate if term.kind == "exp" else 2.0 * math.pi * term.freq_hz
            out[c, k] = (TERM_IDS[term.kind], term.amp, rate, term.phase)
    return out


def pack_flags(sc: Scenario, run: Run) -> np.ndarray:
    """Switches and integer settings of the kernel (rows F_* of ftsmc.core.layout)."""
    o, lp = sc.options, sc.loop
    flags = np.zeros(N_FLAGS, dtype=np.int64)
    flags[FLAG_OBSERVER] = run.observer
    flags[FLAG_LAMBDA_DIFF] = o.lambda_form == "difference"
    flags[FLAG_REACHING_PRINTED] = o.reaching_as_printed
    flags[FLAG_OMEGA_DOT_PRINTED] = o.omega_dot_as_printed
    flags[FLAG_FEEDFORWARD_PRINTED] = o.feedforward_as_printed
    flags[FLAG_CORIOLIS_PRINTED] = o.coriolis_as_printed
    flags[FLAG_GRAVITY_PRINTED] = o.gravity_as_printed
    flags[FLAG_DIST_ACCEL] = o.disturbance_input == "acceleration"
    flags[FLAG_NOISE] = o.noise_std > 0.0
    flags[FLAG_NS] = lp.steps_per_sample(sc.dt)
    flags[FLAG_DELAY] = lp.delay
    flags[FLAG_ACTUATOR] = lp.actuator
    flags[FLAG_SENSOR] = lp.sensor
    flags[FLAG_POS_NOISE] = lp.pos_noise_std > 0.0
    flags[FLAG_VEL_DIFF] = lp.vel_from_diff
    flags[FLAG_OBS_COMMANDED] = lp.observer_input == "commanded"
    return flags


def pack_actuator(sc: Scenario) -> np.ndarray:
    """Actuator and encoder parameters A[row, channel] (rows A_* of ftsmc.core.layout)."""
    lp = sc.loop
    A = np.zeros((N_ACT, 2))
    A[ACT_U_MAX] = math.inf
    A[ACT_RATE_MAX] = math.inf
    A[ACT_LAG] = 1.0
    for c in range(sc.channels):
        if lp.u_max is not None:
            A[ACT_U_MAX, c] = lp.u_max[c]
        if lp.rate_max is not None:
            A[ACT_RATE_MAX, c] = lp.rate_max[c]
    if lp.tau_a > 0.0:
        A[ACT_LAG] = -math.expm1(-sc.dt / lp.tau_a)  # exact for an input held over the step
    A[ACT_QUANTUM] = lp.quantum
    return A


def draw_noise(rng: np.random.Generator, sc: Scenario, n: int) -> np.ndarray:
    """Noise of ``n`` steps, noise[step, kind, channel]: kind 0 the velocity, kind 1 the position.

    The velocity noise is drawn first, so a run with it alone sees the same numbers as before the
    position noise existed; a run with neither gets a one-row array of zeros.
    """
    nc = sc.channels
    vel, pos = sc.options.noise_std, sc.loop.pos_noise_std
    if vel <= 0.0 and pos <= 0.0:
        return np.zeros((1, 2, nc))
    out = np.zeros((n, 2, nc))
    if vel > 0.0:
        out[:, 0, :] = rng.normal(0.0, vel, size=(n, nc))
    if pos > 0.0:
        out[:, 1, :] = rng.normal(0.0, pos, size=(n, nc))
    return out


def measurement_noise(sc: Scenario) -> np.ndarray:
    """White noise on the measurements, one row per step; the same seed gives the same noise."""
    return draw_noise(np.random.default_rng(sc.options.seed), sc, sc.n_steps + 1)


def stride_for(sc: Scenario) -> int:
    """Record every stride-th step (and the last) so that a run keeps at most ``options.max_samples`` samples."""
    return max(1, math.ceil(sc.n_steps / max(1, sc.options.max_samples - 2)))


@dataclass(frozen=True)
class Packed:
    """Everything the kernel needs that does not depend on the run."""

    plant: int
    #: The plant's kind (core/plant_types.py), which picks the kernel (:func:`~ftsmc.core.kernel.kernel_for`).
    kind: str
    G: np.ndarray
    K: np.ndarray
    p_true: np.ndarray
    p_load: np.ndarray
    t_load: float
    p_nom: np.ndarray
    dist: np.ndarray
    des: np.ndarray
    A: np.ndarray
    init: np.ndarray
    noise: np.ndarray
    stride: int
    delay: int


def pack(sc: Scenario) -> Packed:
    """The run-independent arrays of ``sc`` for :func:`~ftsmc.core.kernel.run_kernel`, with nc =
    ``sc.channels`` (1 for the circuit, 2 for the arm) and rows named in :mod:`ftsmc.core.layout`:

    - ``G`` (N_GAINS, nc) gains and ``K`` (N_COEFFS, nc) derived coefficients, :func:`pack_gains`;
    - ``p_true``, ``p_load``, ``p_nom`` (N_PLANT_PARAMS,) the simulated plant before and after the
      load change at ``t_load`` (inf: none) and the controller's model, rows P_*;
    - ``dist``, ``des`` (nc, terms, 4) the disturbance and the desired trajectory, :func:`pack_signal`;
    - ``A`` (N_ACT, 2) actuator and encoder parameters, rows ACT_*, :func:`pack_actuator`;
    - ``init`` (4, nc) the observer's and adaptive law's initial D_hat, v, v1, chi;
    - ``noise`` (n_steps + 1, 2, nc), or (1, 2, nc) of zeros without noise, :func:`draw_noise`;
    - ``stride`` (record every stride-th step) and ``delay`` (input delay rows of the state).
    """
    G, K = pack_gains(sc)
    nc = sc.channels
    load = sc.plant.load_change
    pt = plant_type(sc.plant.kind)
    p_true = pack_params(sc.plant.params)
    v_init = G[ETA1] if sc.init.v is None else np.full(nc, sc.init.v)
    init = np.vstack([np.full(nc, sc.init.D_hat), v_init, np.full(nc, sc.init.v1), np.full(nc, sc.init.chi)])
    return Packed(
        plant=pt.kernel_id,
        kind=pt.kind,
        G=G,
        K=K,
        p_true=p_true,
        p_load=pack_params(sc.plant.params, **{pt.load_param or "": load.m2}) if load else p_true,
        t_load=load.t if load else math.inf,
        p_nom=pack_params(sc.plant.nominal),
        dist=pack_signal(sc.disturbance, nc),
        des=pack_signal(sc.desired, nc),
        A=pack_actuator(sc),
        init=init,
        noise=measurement_noise(sc),
        stride=stride_for(sc),
        delay=sc.loop.delay,
    )


def initial_state(run: Run, pk: Packed) -> np.ndarray:
    """The kernel's resumable state X[row, channel] at t = 0 (rows X_Q ... of ftsmc.core.layout, then
    the input delay line). The actuator starts at rest: u = 0 until the first command arrives."""
    nc = pk.G.shape[1]
    X = np.zeros((N_STATE + pk.delay, 2))
    X[X_Q, :nc] = run.x0[:nc]
    X[X_DQ, :nc] = run.x0[nc:]
    X[X_PHI, :nc] = run.x0[nc:]  # e(0) = 0: the observer starts on the measured velocity
    X[X_D_HAT, :nc] = pk.init[0] if run.observer else 0.0
    X[X_V, :nc] = pk.init[1]
    X[X_V1, :nc] = pk.init[2]
    X[X_CHI, :nc] = pk.init[3]
    return X


def divergence_message(label: str, status: int, t_fail: float) -> str:
    why = "a value became non-finite" if status == NONFINITE else f"|state| exceeded {STATE_LIMIT:g}"
    return f"{label} diverged at t = {t_fail:.6g} s: {why}"


class Cancelled(Exception):
    """Raised by :func:`simulate` when its ``cancel`` callback asks it to stop."""


#: Steps per kernel call when a run can be cancelled: about 3 ms of arm simulation, so a newer
#: request waits at most that long for the stale run to stop (the calls cost under 1 % more).
CANCEL_CHUNK = 5_000


def step_kernel(
    pk: Packed, ctrl: int, flags: np.ndarray, X: np.ndarray, k0: int, dt: float, n: int, advance_last: bool,
    stride: int, noise: np.ndarray, out: np.ndarray, tout: np.ndarray, row0: int = 0, acc: np.ndarray | None = None,
    lim: np.ndarray | None = None,
) -> tuple[int, int, int]:
    """:func:`~ftsmc.core.kernel.run_kernel` on a packed scenario: the one place that spells out its call.

    Without ``acc`` (and ``lim``) no metrics are folded.
    """
    if acc is None or lim is None:
        acc = lim = _NO_METRICS
    return kernel_for(plant_type(pk.kind), ctrl)(
        pk.plant, ctrl, flags, pk.G, pk.K, pk.p_true, pk.p_load, pk.t_load, pk.p_nom, pk.dist, pk.des, pk.A,
        X, k0, dt, n, advance_last, stride, noise, out, tout, row0, acc, lim,
    )


_NO_METRICS = np.zeros((0, 0))


def make_trace(
    sc: Scenario, run: Run, t: np.ndarray, signals: dict[str, np.ndarray], *, status: str = "ok",
    message: str = "", meta: dict[str, object] | None = None, step_metrics: StepMetrics | None = None,
) -> Trace:
    """The :class:`Trace` of one run of ``sc`` (whole runs here, live windows in the dashboard)."""
    return Trace(
        label=run.label, controller=run.controller, observer=run.observer, x0=run.x0, t=t, signals=signals,
        gains=dict(sc.gains), dt=sc.dt, status=status, message=message,
        meta={"plant": sc.plant.kind, "ts": sc.ts, **(meta or {})}, step_metrics=step_metrics,
    )


def simulate(
    sc: Scenario, run: Run, packed: Packed | None = None, *, cancel: Callable[[], bool] | None = None
) -> Trace:
    """Simulate one run of a scenario.

    With ``cancel``, the run goes in chunks of :data:`CANCEL_CHUNK` steps (same result to the
    bit: the kernel's state is resumable) and raises :class:`Cancelled` as soon as ``cancel()``
    returns true between two chunks.

    Parameters
    ----------
    sc : Scenario
        The plant, gains, signals and timing.
    run : Run
        One of ``sc.runs`` (or any run with the same channels): controller, observer, x0.
    packed : Packed, optional
        ``pack(sc)``, to share one packing between runs of the same scenario.
    cancel : callable, optional
        Polled between chunks; true stops the run.

    Returns
    -------
    Trace
        The recorded signals; a diverged run is a trace with ``status == "diverged"``, not an error.

    Raises
    ------
    Cancelled
        When ``cancel()`` returned true.

    Examples
    --------
    >>> import ftsmc
    >>> sc = ftsmc.load("vdp-test1", t_final=1.0)
    >>> tr = ftsmc.simulate(sc, sc.runs[0])
    >>> tr.label, tr.status, tr["s"].shape
    ('NFNTSMC', 'ok', (10001, 1))
    """
    pk = packed or pack(sc)
    nc = sc.channels
    n_eval = sc.n_steps + 1
    n_rows = sc.n_steps // pk.stride + 1 + (sc.n_steps % pk.stride != 0)  # the final sample always
    out = np.zeros((N_SIGNALS, n_rows, nc))
    tout = np.zeros(n_rows)
    X = initial_state(run, pk)
    flags = pack_flags(sc, run)
    # The kernel folds every step into the metrics (whatever max_samples is) and records every
    # stride-th step, and the final one, into the trace.
    chunk = n_eval if cancel is None else CANCEL_CHUNK
    settings = MetricSettings()
    acc = new_accumulator(nc)
    lim = limits(settings, sc.gains, nc, sc.t_final)
    done = rows = 0
    status = OK
    while done < n_eval:
        n = min(chunk, n_eval - done)
        last = done + n == n_eval
        noise = pk.noise[done:] if pk.noise.shape[0] > 1 else pk.noise
        status, evals, r = step_kernel(pk, CONTROLLER_IDS[run.controller], flags, X, done, sc.dt, n, not last,
                                       pk.stride, noise, out, tout, rows, acc, lim)
        done += evals
        rows += r
        if status != OK:
            break
        if not last and cancel is not None and cancel():
            # The exception's traceback keeps this frame alive for as long as anyone holds the
            # exception (a Future does); drop the run's buffers first, so that a cancelled run
            # pins no memory until the garbage collector happens to run.
            del out, tout, X, noise
            raise Cancelled(run.label)
    k_end = done
    out = out[:, :rows]
    if rows > 1:
        out[SIG_D_DOT, 0] = out[SIG_D_DOT, 1]  # no backward difference exists at t = 0
    signals = {name: out[i] for i, name in enumerate(SIGNALS)}
    t_fail = None if status == OK else (k_end + 1) * sc.dt  # the first bad state
    return make_trace(
        sc, run, tout[:rows], signals, status="ok" if status == OK else "diverged",
        message="" if t_fail is None else divergence_message(run.label, status, t_fail),
        meta={"stride": pk.stride, "steps": int(k_end), "t_fail": t_fail, "status_code": int(status),
              **loop_counts(sc, X)},
        step_metrics=StepMetrics.from_accumulator(acc, lim, settings),
    )


def loop_counts(sc: Scenario, X: np.ndarray) -> dict[str, object]:
    """Time per channel during which the saturation / the rate limit cut the actuator's output (s)."""
    nc = sc.channels
    return {"t_saturated": tuple(float(x) * sc.dt for x in X[X_N_SAT, :nc]),
            "t_rate_limited": tuple(float(x) * sc.dt for x in X[X_N_RATE, :nc])}


def simulate_all(sc: Scenario, runs: tuple[Run, ...] | None = None, *, workers: int | None = None) -> list[Trace]:
    """Simulate several runs (default: all of the scenario's) in parallel threads, in order.

    Parameters
    ----------
    sc : Scenario
        What to simulate.
    runs : tuple of Run, optional
        Default: ``sc.runs``.
    workers : int, optional
        Threads (default: one per run, at most one per core; the kernel releases the GIL).

    Returns
    -------
    list of Trace
        One per run, in the order given; each equal to :func:`simulate` of that run, bit for bit.

    Examples
    --------
    >>> import ftsmc
    >>> traces = ftsmc.simulate_all(ftsmc.load("vdp-test1", t_final=0.5))
    >>> [(tr.label, tr.status) for tr in traces]
    [('NFNTSMC', 'ok'), ('FNTSMC', 'ok'), ('NTSMC', 'ok')]
    """
    runs = sc.runs if runs is None else runs
    pk = pack(sc)
    workers = workers or min(len(runs), os.cpu_count() or 1)
    if workers <= 1 or len(runs) <= 1:
        return [simulate(sc, r, pk) for r in runs]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda r: simulate(sc, r, pk), runs))
