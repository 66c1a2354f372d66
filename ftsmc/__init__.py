"""ftsmc: an interactive lab for fixed-time nonsingular fast terminal sliding mode control.

The installed package has three parts, each a folder of the repository:

- :mod:`ftsmc.core` — the paper's numerics (no UI imports);
- :mod:`ftsmc.presets` — the paper's scenarios as JSON data;
- :mod:`ftsmc.app` — the ``ftsmc`` command line and the browser dashboard.

The names below are the notebook face: load a preset, simulate it, read the metrics.
"""

from ftsmc.core import (
    Bounds, Scenario, ScenarioError, Trace, all_metrics, load_preset, load_scenario, parse_scenario_json,
    preset_names, scenario_from_dict, simulate, simulate_all, theorem2_bounds,
)

__all__ = [
    "Bounds", "Scenario", "ScenarioError", "Trace", "all_metrics", "load_preset", "load_scenario",
    "parse_scenario_json", "preset_names", "scenario_from_dict", "simulate", "simulate_all",
    "theorem2_bounds",
]
