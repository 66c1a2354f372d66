"""Theorem 2's time bounds for the current gains, per channel and controller (no simulation needed)."""

from __future__ import annotations

from dataclasses import dataclass

import math

from ftsmc.core.bounds import has_theorem2_bounds, theorem2_bounds
from ftsmc.core.scenario import Scenario

_BOUND_GAINS = ("alpha1", "beta1", "psi1", "phi1", "alpha2", "beta2", "psi2", "phi2")


@dataclass(frozen=True)
class ChannelBounds:
    controller: str
    reaching: float  # T_r (42)
    sliding: float  # T_s (45)

    @property
    def applies(self) -> bool:
        """False for the classical SMC baseline: no fixed-time bound exists, the values are NaN."""
        return has_theorem2_bounds(self.controller)

    @property
    def total(self) -> float:  # T (47)
        return self.reaching + self.sliding


def headline_controller(sc: Scenario) -> str:
    """The controller whose bound the charts mark: the paper's NFNTSMC when it runs, else the first run's."""
    ctrls = [r.controller for r in sc.runs]
    return "nfntsmc" if "nfntsmc" in ctrls or not ctrls else ctrls[0]


def channel_bounds(sc: Scenario, channel: int, controller: str | None = None) -> ChannelBounds:
    ctrl = controller or headline_controller(sc)
    if not has_theorem2_bounds(ctrl):
        return ChannelBounds(ctrl, math.nan, math.nan)
    b = theorem2_bounds(
        **{k: sc.gain(k, channel) for k in _BOUND_GAINS},
        controller=ctrl,
        as_printed=sc.options.bounds_as_printed,
        reaching_as_printed=sc.options.reaching_as_printed,
    )
    return ChannelBounds(ctrl, b.reaching, b.sliding)
