"""Pictures and files of ``ftsmc tune --pareto``: the front as a plotly scatter and as a CSV."""

from __future__ import annotations

import html

import plotly.graph_objects as go

from ftsmc.core.batch import rows_csv
from ftsmc.core.tune import ParetoResult

from .gainmap import METRIC_LABELS

__all__ = ["front_csv", "front_figure"]


def _gains_text(gains: dict[str, float]) -> str:
    return "<br>".join(f"{html.escape(k)} = {v:.6g}" for k, v in gains.items())


def front_figure(res: ParetoResult, preset_name: str) -> go.Figure:
    """The front (first objective on x, second on y), every point's gains in its hover, the preset starred."""
    mx, my = res.objectives[0], res.objectives[1]
    fig = go.Figure()
    fig.add_trace(go.Scatter(
        x=[p.objectives[0] for p in res.front], y=[p.objectives[1] for p in res.front], mode="lines+markers",
        name=f"front ({len(res.front)} points)", line={"shape": "hv"},
        text=[f"point {i}: front{i}.json<br>{_gains_text(p.gains)}" for i, p in enumerate(res.front)],
        hovertemplate=f"{mx} = %{{x:.6g}}<br>{my} = %{{y:.6g}}<br>%{{text}}<extra></extra>",
    ))
    fig.add_trace(go.Scatter(
        x=[res.preset_objectives[0]], y=[res.preset_objectives[1]], mode="markers",
        marker={"symbol": "star", "size": 16, "color": "black"},
        name=f"{preset_name}'s own gains" + ("" if res.preset_feasible else " (breaks a constraint)"),
        hovertemplate=f"{mx} = %{{x:.6g}}<br>{my} = %{{y:.6g}}<extra>preset</extra>",
    ))
    fig.update_layout(title=f"{preset_name}: front of worst {mx} against worst {my} (NSGA-II, {res.evaluations} "
                            "candidates)", xaxis_title=METRIC_LABELS.get(mx, mx), yaxis_title=METRIC_LABELS.get(my, my),
                      template="plotly_white")
    return fig


def front_csv(res: ParetoResult) -> str:
    """One row per front point: its index, preset file name, gains and worst objective values (round-trip floats)."""
    rows = []
    for i, p in enumerate(res.front):
        row = {"point": i, "preset": f"front{i}.json"}
        row.update({k: float(v) for k, v in p.gains.items()})
        row.update({m: float(v) for m, v in zip(res.objectives, p.objectives)})
        rows.append(row)
    return rows_csv(rows)
