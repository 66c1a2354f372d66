"""Slider ranges for the gains, derived from :data:`ftsmc.core.model.GAIN_SPECS`.

The valid range of each gain is the paper's (open) interval; the slider ends sit one step inside
it, so every value a slider can produce is valid. An unbounded gain gets a display maximum that
covers the paper's values; a preset value beyond it widens the slider instead of being clipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ftsmc.core import laws
from ftsmc.core.model import GAIN_SPEC_BY_NAME, GAIN_SPECS, GainSpec, gain_spec

# Display step and, for gains without an upper bound, display maximum, by gain family.
_STEP = {
    "alpha": 0.1, "beta": 0.1, "psi": 0.05, "phi": 0.01, "theta": 0.01, "delta": 0.001,
    "delta0": 0.001, "v0": 0.01, "vd": 10.0, "eps0": 0.01, "eta0": 0.001, "eta1": 0.01,
    "lam": 1.0, "mu": 0.01, "smc_c": 0.1, "smc_k": 0.1, "smc_eps": 0.001,
    "sta_k1": 0.1, "sta_k2": 0.1,
}
_DISPLAY_MAX = {"alpha": 20.0, "beta": 20.0, "psi": 5.0, "v0": 5.0, "vd": 5000.0, "eps0": 2.0, "lam": 200.0,
                "smc_c": 20.0, "smc_k": 50.0, "smc_eps": 1.0, "sta_k1": 30.0, "sta_k2": 100.0}

#: The dashboard's gain groups: (title, equation, gain names), in the paper's order.
GAIN_GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Surface", "(15)-(16)", ("alpha1", "beta1", "psi1", "phi1", "theta", "delta")),
    ("Reaching law", "(37)", ("alpha2", "beta2", "psi2", "phi2")),
    ("Observer", "(18)", ("alpha3", "beta3", "psi3", "phi3", "alpha4", "beta4", "psi4", "phi4")),
    ("Adaptive gain", "(22)-(25)", ("v0", "vd", "eps0", "eta0", "eta1", "lam", "mu", "delta0")),
    ("Classical SMC (baseline)", "not in the paper", ("smc_c", "smc_k", "smc_eps")),
    ("Super-twisting (STA)", "not in the paper", ("sta_k1", "sta_k2")),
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

    def widened(self, value: float) -> SliderRange:
        """The range stretched to hold ``value`` (a valid gain outside the display range)."""
        return SliderRange(min(self.lo, value), max(self.hi, value), self.step)


def slider_range(spec: GainSpec) -> SliderRange:
    """The slider of a built-in gain (its family's step and display maximum) or of a plug-in law's
    own (a step of about a hundredth of its default's decade, up to ten times the default)."""
    f = family(spec.name)
    if f in _STEP:
        step, top = _STEP[f], _DISPLAY_MAX.get(f, math.inf)
    else:
        scale = abs(spec.default or 1.0) or 1.0
        step = 10.0 ** (math.floor(math.log10(scale)) - 2)
        top = max(10.0 * scale, spec.lo + 100.0 * step)
    lo = spec.lo + step
    hi = top if math.isinf(spec.hi) else spec.hi - step
    return SliderRange(round(lo, 10), round(hi, 10), step)


def gain_groups() -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """:data:`GAIN_GROUPS`, then one group per plug-in law with the gains it declared itself."""
    builtin = {n for _, _, names in GAIN_GROUPS for n in names}
    out = list(GAIN_GROUPS)
    for x in laws.all_laws():
        own = tuple(n for n in x.gains if n not in builtin)
        if not x.builtin and own:
            out.append((f"{x.label} (plug-in law)", "", own))
            builtin.update(own)
    return tuple(out)


def spec_of(name: str) -> GainSpec:
    """The spec of a built-in or plug-in gain."""
    spec = gain_spec(name)
    if spec is None:
        raise KeyError(name)
    return spec


def range_of(name: str) -> SliderRange:
    """The slider range of a built-in or plug-in gain."""
    got = RANGES.get(name)
    return got if got is not None else slider_range(spec_of(name))


#: What raising each gain does, and what it costs (the slider hints and the Learn tab's gain table).
EFFECTS: dict[str, str] = {
    "alpha1": "raise: faster sliding (x1 decays faster on s = 0, T_s (45) shrinks); "
              "cost: a steeper surface, larger u and more noise in u",
    "beta1": "raise: stronger pull near the origin (the fractional / patch term); "
             "cost: larger u near x1 = 0, where the patch slope already amplifies noise",
    "psi1": "raise: stronger far-field pull, the sliding bound's 1/(psi-1) term shrinks; "
            "cost: u grows like |x1|^psi from far initial states",
    "phi1": "lower: more 'terminal' (faster finish near 0); cost: a steeper patch inside delta; close to 1 it is almost linear",
    "alpha2": "raise: faster reaching from far (|s| > 1), T_r (42) shrinks; cost: peak |u| grows with s(0)^psi2",
    "beta2": "raise: faster finish of the reaching phase near s = 0; cost: a stiffer law that, sampled, overshoots s = 0",
    "psi2": "any psi2 > 1 already makes the reaching time independent of s(0) (fixed time); raising it only shrinks "
            "the bound's 1/((alpha2+beta2)(psi2-1)) term; cost: u grows like |s(0)|^psi2 from far initial states",
    "phi2": "lower: s reaches 0 faster at the end; cost: a steeper law near s = 0, more sensitive to the sampling time",
    "alpha3": "raise: the observer's velocity copy converges faster; cost: more noise passes into D-hat",
    "beta3": "raise: faster finish of the velocity-copy error; cost: noise sensitivity",
    "psi3": "the velocity-copy law's far exponent: larger pulls a big error in faster",
    "phi3": "the velocity-copy law's near exponent: smaller finishes faster, more sensitive to noise",
    "alpha4": "raise: D-hat follows D faster (a large initial error D-hat(0) - D dies sooner); cost: noise in D-hat and u",
    "beta4": "raise: faster finish of the estimate; cost: noise in D-hat",
    "psi4": "the estimate law's far exponent: larger corrects a big estimate error faster",
    "phi4": "the estimate law's near exponent: smaller finishes faster, more sensitive to noise",
    "theta": "the patch's power: closer to 1 a steeper patch (faster inside delta), closer to 2 a smoother one",
    "delta": "smaller: the final region R shrinks and the terminal law acts closer to 0; "
             "cost: the patch gets steeper, u more sensitive to noise",
    "delta0": "wider: the fal filter is linear over more of its range (smoother chi); "
              "cost: slower tracking of the switching average",
    "v0": "raise: v grows faster when |chi| exceeds it; cost: v overshoots, more switching in the observer",
    "vd": "raise: the second adaptation layer reacts faster (Proposition 1's (27)); cost: larger v, more switching",
    "eps0": "wider: the second layer ignores small excess (less switching); cost: v may lag a fast |D-dot|",
    "eta0": "closer to 1: v sits just above |chi|; smaller: a larger, safer margin with more switching",
    "eta1": "raise: a larger floor for v (robust to a fast D-dot); cost: more switching of the observer",
    "lam": "raise: the fal filter tracks the switching average faster; cost: it passes more of the switching into v",
    "mu": "the fal filter's exponent: smaller acts harder on small errors",
}


def hint(spec: GainSpec, channel: int | None = None) -> str:
    """Hover text: symbol, equation, meaning, effect and trade-off, and the valid range."""
    joint = "" if channel is None else f" (joint {channel + 1})"
    effect = EFFECTS.get(spec.name)
    more = f" Effect: {effect}." if effect else ""
    return f"{spec.symbol}{joint}, eq. {spec.equation}: {spec.meaning}.{more} Valid: {spec.allowed()}."


SPECS = GAIN_SPEC_BY_NAME
RANGES = {g.name: slider_range(g) for g in GAIN_SPECS}
assert sorted(n for _, _, names in GAIN_GROUPS for n in names) == sorted(SPECS), "every gain in one group"
assert set(EFFECTS) <= set(SPECS) and all(n in EFFECTS or n.startswith(("smc_", "sta_")) for n in SPECS), \
    "every gain of the paper has its effect written down (the classical SMC and STA gains carry it in their meaning)"
assert all(SPECS[n].contains(r.lo) and SPECS[n].contains(r.hi) for n, r in RANGES.items())
