"""Run one closed loop chunk by chunk, changing the scenario between chunks (live mode).

:class:`LiveRun` keeps the kernel's resumable state; :meth:`LiveRun.advance` simulates the next
``n`` steps with whatever gains, options, disturbance and desired trajectory the current scenario
holds, so a gain moved mid-run is picked up at the next step without a restart. Kicks and load
changes act on the true plant only, as a real disturbance would.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .kernel import run_kernel
from .layout import CONTROLLER_IDS, N_SIGNALS, OK, SIGNALS, X_DQ, X_Q
from .plants import arm_mass, pack_params
from .scenario import Run, Scenario
from .simulate import divergence_message, initial_state, pack, pack_flags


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
        pk = pack(replace(sc, options=replace(sc.options, noise_std=0.0)))
        if self._true_m2 is not None:
            p = pack_params(sc.plant.params, m2=self._true_m2)
            pk = replace(pk, p_true=p, p_load=p, t_load=np.inf)
        self._pk = pk
        self._flags = pack_flags(sc, self.run)

    def set_true_m2(self, m2: float) -> None:
        """Change the simulated arm's second mass now (the controller's nominal model keeps its own)."""
        if self._sc.plant.kind != "arm":
            raise ValueError("the load change applies to the arm only")
        self._true_m2 = m2
        self._repack()

    def kick(self, joint: int, impulse: float) -> None:
        """Apply a torque impulse (N m s) to a joint: the velocity jumps by M(q)^-1 [impulse]."""
        nc = self._sc.channels
        if not 0 <= joint < nc:
            raise ValueError(f"joint must be 0..{nc - 1}, got {joint}")
        if self._sc.plant.kind == "vdp":
            self.X[X_DQ, 0] += impulse
            return
        m11, m12, m22 = arm_mass(self.X[X_Q, 1], self._pk.p_true)
        b = np.zeros(2)
        b[joint] = impulse
        det = m11 * m22 - m12 * m12
        self.X[X_DQ, 0] += (m22 * b[0] - m12 * b[1]) / det
        self.X[X_DQ, 1] += (m11 * b[1] - m12 * b[0]) / det

    def advance(self, n: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Simulate the next ``n`` steps; return their times and signals, one row per step."""
        if self.status != "ok":
            raise RuntimeError(self.message)
        sc, pk = self._sc, self._pk
        nc = sc.channels
        std = sc.options.noise_std
        noise = self._rng.normal(0.0, std, size=(n, nc)) if std > 0 else np.zeros((1, nc))
        out = np.zeros((n, N_SIGNALS, nc))
        tout = np.zeros(n)
        status, done, rows = run_kernel(
            pk.plant, CONTROLLER_IDS[self.run.controller], self._flags, pk.G, pk.K, pk.p_true, pk.p_load,
            pk.t_load, pk.p_nom, pk.dist, pk.des, self.X, self.k, sc.dt, n, True, 1, noise, out, tout,
        )
        self.k += done
        if status != OK:
            self.status = "diverged"
            self.message = divergence_message(self.run.label, status, (self.k + 1) * sc.dt)
        return tout[:rows], {name: out[:rows, i, :] for i, name in enumerate(SIGNALS)}

