"""Figures: the model's building blocks (paper Figs. 6-8) and the sweep results (Figs. 11-14).

Every ``figN_*`` function writes ``figN_<name>.png`` (dpi 120) and ``figN_<name>.svg`` into
``out_dir`` (created if missing) and returns the two paths. Output is byte-identical
between runs: figures are drawn on stand-alone :class:`matplotlib.figure.Figure` objects
(no pyplot state), under matplotlib's default style with a fixed ``svg.hashsalt``, and
saved without dates or software stamps.

The plotted series come from small pure helpers (``fatigue_series``, ``trust_series``,
``intervention_series``, ``result_table``) so that tests can check the numbers without
reading pixels.

Figs. 6-8 are in ``model.py``, Figs. 11-14 in ``results.py``, results across one swept
parameter in ``parameter.py``, what they share in
``common.py``. Result figures take a :class:`pandas.DataFrame` with one row per (robot, strategy, p) and
columns ``robot``, ``strategy``, ``p`` (P(nrm)) and the metrics ``trust_end``,
``efficiency``, ``fatigue_end``, ``accuracy``. Task mixes are shown as "[p, 1-p]" in the
paper's order (0.9 -> 0.1).
"""

from __future__ import annotations

from generator.pipeline.figures.common import (
    DEFAULT_FATIGUE_PATTERN,
    METRICS,
    ROBOT_STYLES,
    STRATEGY_COLOURS,
    TASK_COLOURS,
    TASK_NAMES,
)
from generator.pipeline.figures.model import (
    build_fig6,
    build_fig7,
    build_fig8,
    expand_pattern,
    fatigue_series,
    fig6_fatigue,
    fig7_trust_matrices,
    fig8_intervention,
    intervention_series,
    model_figures,
    trust_series,
)
from generator.pipeline.figures.parameter import (
    PARAMETER_METRICS,
    build_parameter_figure,
    parameter_figure,
    parameter_series,
)
from generator.pipeline.figures.results import (
    build_fig11,
    build_fig12,
    build_fig13,
    build_fig14,
    fig11_trust,
    fig12_efficiency,
    fig13_fatigue,
    fig14_accuracy,
    mix_label,
    pick_robot,
    result_figures,
    result_table,
)

__all__ = [
    "fig6_fatigue",
    "fig7_trust_matrices",
    "fig8_intervention",
    "model_figures",
    "fig11_trust",
    "fig12_efficiency",
    "fig13_fatigue",
    "fig14_accuracy",
    "result_figures",
    "fatigue_series",
    "trust_series",
    "intervention_series",
    "result_table",
    "pick_robot",
    "mix_label",
    "expand_pattern",
    "build_fig6",
    "build_fig7",
    "build_fig8",
    "build_fig11",
    "build_fig12",
    "build_fig13",
    "build_fig14",
    "METRICS",
    "DEFAULT_FATIGUE_PATTERN",
    "ROBOT_STYLES",
    "STRATEGY_COLOURS",
    "TASK_COLOURS",
    "TASK_NAMES",
    "parameter_series",
    "build_parameter_figure",
    "parameter_figure",
    "PARAMETER_METRICS",
]
