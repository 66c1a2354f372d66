"""ftsmc: an interactive lab for fixed-time nonsingular fast terminal sliding mode control.

The installed package has three parts, each a folder of the repository:

- :mod:`ftsmc.core` — the paper's numerics (no UI imports);
- :mod:`ftsmc.presets` — the paper's scenarios as JSON data;
- :mod:`ftsmc.app` — the ``ftsmc`` command line and the browser dashboard.

The names below are the notebook face (:mod:`ftsmc.api`): load a preset or a file, override any
gain or field by its ``--set`` name, simulate, then read the metrics and bounds, plot and save.

Examples
--------
>>> import ftsmc
>>> result = ftsmc.run("vdp-test1", t_final=2.0)     # NFNTSMC, FNTSMC and NTSMC on the circuit
>>> print(result.to_pandas()[["run", "reaching_time", "bound_reaching"]].round(3).to_string(index=False))
    run  reaching_time  bound_reaching
NFNTSMC          0.683           0.744
 FNTSMC          0.741           0.911
  NTSMC          0.872           1.167
>>> fig = result.plot("phase")                        # the dashboard's phase plane
"""

from ftsmc.api import Result, figure, load, override, run, save_preset, schema, write_png
from ftsmc.core import (
    Bounds,
    Scenario,
    ScenarioError,
    Trace,
    all_metrics,
    parse_scenario_json,
    preset_names,
    scenario_from_dict,
    simulate,
    simulate_all,
    theorem2_bounds,
)
from ftsmc.core.batch import BatchResult, run_batch
from ftsmc.core.bounds import scenario_bounds
from ftsmc.core.gainmap import Axis, MapResult, parse_axis, run_map
from ftsmc.core.overrides import apply_overrides
from ftsmc.core.plant_types import plant_kinds
from ftsmc.core.plugins import Gain, Param, PluginError, load_plugin, register_law, register_plant
from ftsmc.core.tune import ParetoResult, TuneResult, pareto, parse_constraint, parse_gain, tune
from ftsmc.core.worst import WorstResult, run_worst

__all__ = [
    "Axis", "BatchResult", "Bounds", "MapResult", "Result", "Scenario", "ScenarioError", "Trace", "all_metrics",
    "apply_overrides", "figure", "load", "override", "parse_axis", "parse_scenario_json", "preset_names", "run",
    "run_batch", "run_map", "save_preset",
    "scenario_bounds", "scenario_from_dict", "schema", "simulate", "simulate_all", "theorem2_bounds", "TuneResult",
    "tune", "ParetoResult", "pareto", "parse_constraint", "parse_gain", "WorstResult", "run_worst", "write_png",
    "Gain", "Param", "PluginError", "load_plugin", "plant_kinds", "register_law", "register_plant",
]
