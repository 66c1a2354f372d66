"""Slider ranges for the gains, derived from :data:`ftsmc.core.scenario.GAIN_SPECS`.

The valid range of each gain is the paper's (open) interval; the slider ends sit one step inside
it, so every value a slider can produce is valid. An unbounded gain gets a display maximum that
covers the paper's values; a preset value beyond it widens the slider instead of being clipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftsmc.core.scenario import GAIN_SPECS, GainSpec

# Display step and, for gains without an upper bound, display maximum, by gain family.
_STEP = {
    "alpha": 0.1, "beta": 0.1, "psi": 0.05, "phi": 0.01, "theta": 0.01, "delta": 0.001,
    "delta0": 0.001, "v0": 0.01, "vd": 10.0, "eps0": 0.01, "eta0": 0.001, "eta1": 0.01,
    "lam": 1.0, "mu": 0.01, "smc_c": 0.1, "smc_k": 0.1, "smc_eps": 0.001,
}
_DISPLAY_MAX = {"alpha": 20.0, "beta": 20.0, "psi": 5.0, "v0": 5.0, "vd": 5000.0, "eps0": 2.0, "lam": 200.0,
                "smc_c": 20.0, "smc_k": 50.0, "smc_eps": 1.0}

#: The dashboard's gain groups: (title, equation, gain names), in the paper's order.
GAIN_GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Surface", "(15)-(16)", ("alpha1", "beta1", "psi1", "phi1", "theta", "delta")),
    ("Reaching law", "(37)", ("alpha2", "beta2", "psi2", "phi2")),
    ("Observer", "(18)", ("alpha3", "beta3", "psi3", "phi3", "alpha4", "beta4", "psi4", "phi4")),
    ("Adaptive gain", "(22)-(25)", ("v0", "vd", "eps0", "eta0", "eta1", "lam", "mu", "delta0")),
    ("Classical SMC (baseline)", "not in the paper", ("smc_c", "smc_k", "smc_eps")),
)


def family(name: str) -> str:
    """``alpha3`` -> ``alpha``; names without an index map to themselves."""
    for f in ("alpha", "beta", "psi", "phi"):
        if name.startswith(f) and name[len(f):].isdigit():
            return f
    return name


@dataclass(frozen=True)
class SliderRange:
    lo: float
    hi: float
    step: float

    def widened(self, value: float) -> "SliderRange":
        """The range stretched to hold ``value`` (a valid gain outside the display range)."""
        return SliderRange(min(self.lo, value), max(self.hi, value), self.step)


def slider_range(spec: GainSpec) -> SliderRange:
    step = _STEP[family(spec.name)]
    lo = spec.lo + step
    hi = _DISPLAY_MAX[family(spec.name)] if math.isinf(spec.hi) else spec.hi - step
    return SliderRange(round(lo, 10), round(hi, 10), step)


def hint(spec: GainSpec, channel: int | None = None) -> str:
    """Hover text: symbol, equation, meaning and the valid range."""
    joint = "" if channel is None else f" (joint {channel + 1})"
    return f"{spec.symbol}{joint}, eq. {spec.equation}: {spec.meaning}. Valid: {spec.allowed()}."


SPECS = {g.name: g for g in GAIN_SPECS}
RANGES = {g.name: slider_range(g) for g in GAIN_SPECS}
assert sorted(n for _, _, names in GAIN_GROUPS for n in names) == sorted(SPECS), "every gain in one group"
assert all(SPECS[n].contains(r.lo) and SPECS[n].contains(r.hi) for n, r in RANGES.items())
