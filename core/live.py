"""Run one closed loop chunk by chunk, changing the scenario between chunks (live mode).

:class:`LiveRun` keeps the kernel's resumable state; :meth:`LiveRun.advance` simulates the next
``n`` steps with whatever gains, options, disturbance and desired trajectory the current scenario
holds, so a gain moved mid-run is picked up at the next step without a restart. Kicks and load
changes act on the true plant only, as a real disturbance would.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .layout import CONTROLLER_IDS, N_SIGNALS, N_STATE, OK, SIGNALS, X_DQ, X_Q, X_U_TGT
from .model import Run, Scenario
from .plant_types import pack_params, plant_type
from .plants import arm_mass, solve2
from .simulate import divergence_message, draw_noise, initial_state, loop_counts, pack, pack_flags, step_kernel


class LiveRun:
    """One run advanced in chunks; not thread-safe (drive it from one thread)."""

    def __init__(self, sc: Scenario, run: Run) -> None:
        self.run = run
        self._true_m2: float | None = None
        self._sc = sc
        self._repack()
        self._rng = np.random.default_rng(sc.options.seed)
        self.X = initial_state(run, self._pk)
        self.k = 0  # steps taken
        self.status = "ok"
        self.message = ""

    @property
    def scenario(self) -> Scenario:
        return self._sc

    @property
    def t(self) -> float:
        return self.k * self._sc.dt

    def update(self, sc: Scenario) -> None:
        """Take new gains, options, signals or plant parameters from the next step on.

        The step size and the run's state are kept; a changed dt applies from the next chunk.
        """
        self._sc = sc
        self._repack()

    def _repack(self) -> None:
        # Noise is drawn per chunk in advance(), so the packed scenario carries none.
        sc = self._sc
        pk = pack(replace(sc, options=replace(sc.options, noise_std=0.0), loop=replace(sc.loop, pos_noise_std=0.0)))
        if self._true_m2 is not None:
            p = pack_params(sc.plant.params, m2=self._true_m2)
            pk = replace(pk, p_true=p, p_load=p, t_load=np.inf)
        self._pk = pk
        self._flags = pack_flags(sc, self.run)
        X = getattr(self, "X", None)
        if X is not None and X.shape[0] != N_STATE + pk.delay:
            # A new input delay: a fresh delay line, filled with the command the actuator follows now.
            new = np.zeros((N_STATE + pk.delay, 2))
            new[:N_STATE] = X[:N_STATE]
            new[N_STATE:] = X[X_U_TGT]
            self.X = new

    def set_true_m2(self, m2: float) -> None:
        """Change the simulated arm's second mass now (the controller's nominal model keeps its own)."""
        if plant_type(self._sc.plant.kind).load_param != "m2":
            raise ValueError("the load change applies to the arm only")
        self._true_m2 = m2
        self._repack()

    def kick(self, joint: int, impulse: float) -> None:
        """Apply a torque impulse (N m s) to a joint: the velocity jumps by M(q)^-1 [impulse]."""
        nc = self._sc.channels
        if not 0 <= joint < nc:
            raise ValueError(f"joint must be 0..{nc - 1}, got {joint}")
        t = plant_type(self._sc.plant.kind)
        if t.kind == "vdp":
            self.X[X_DQ, 0] += impulse
            return
        if t.dynamics is not None:
            # (1) is affine in u: the jump is B(q) times the impulse, the difference of two accelerations
            q, dq, p = self.X[X_Q], self.X[X_DQ], tuple(self._pk.p_true[: t.dynamics.n_params])
            imp = (impulse if joint == 0 else 0.0, impulse if joint == 1 else 0.0)
            a0 = t.dynamics.accel(q[0], q[1], dq[0], dq[1], 0.0, 0.0, p)
            a1 = t.dynamics.accel(q[0], q[1], dq[0], dq[1], imp[0], imp[1], p)
            for c in range(nc):
                self.X[X_DQ, c] += a1[c] - a0[c]
            return
        m11, m12, m22 = arm_mass(self.X[X_Q, 1], self._pk.p_true)
        dv1, dv2 = solve2(m11, m12, m22, impulse if joint == 0 else 0.0, impulse if joint == 1 else 0.0)
        self.X[X_DQ, 0] += dv1
        self.X[X_DQ, 1] += dv2

    def loop_counts(self) -> dict[str, object]:
        """Seconds of saturation and rate limiting so far, per channel."""
        return loop_counts(self._sc, self.X)

    def advance(self, n: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Simulate the next ``n`` steps; return their times and signals, one row per step."""
        if self.status != "ok":
            raise RuntimeError(self.message)
        sc, pk = self._sc, self._pk
        nc = sc.channels
        noise = draw_noise(self._rng, sc, n)
        out = np.zeros((N_SIGNALS, n, nc))
        tout = np.zeros(n)
        status, done, rows = step_kernel(pk, CONTROLLER_IDS[self.run.controller], self._flags, self.X, self.k,
                                         sc.dt, n, True, 1, noise, out, tout)
        self.k += done
        if status != OK:
            self.status = "diverged"
            self.message = divergence_message(self.run.label, status, (self.k + 1) * sc.dt)
        return tout[:rows], {name: out[i, :rows] for i, name in enumerate(SIGNALS)}

