"""Beyond the paper: how good is ISTSG, and how robust is it? One module per study.

* :mod:`.gap` -- the optimality gap: the paper's strategies against the full-information
  (MDP, multi-objective) and observation-based (POMDP belief bounds) optima;
* :mod:`.robustness` -- strategy tables designed for p0 under a shifted task mix: a dense
  float sweep and exact rational functions of p (parametric engine);
* :mod:`.exact` -- exact evaluation and level sets of those rational functions;
* :mod:`.common` -- the engine, models, paper-sweep records and DTMC point checks they share;
* :mod:`.writers` -- results/beyond/ (CSV, Markdown, JSON, PNG + SVG).

The estimator study (finite estimator vs the exact filter) and the statistical check are in
:mod:`generator.studies.approximation`; all model checking goes through
:class:`generator.engines.storm.StormEngine`.
"""

from __future__ import annotations

from generator.studies.beyond.common import dtmc_point
from generator.studies.beyond.exact import RationalFunction
from generator.studies.beyond.gap import (
    GAP_MIXES,
    GAP_POMDP_ENGINE,
    POMDP_TIMEOUT,
    derived_gap_columns,
    mdp_optimum,
    optimality_gap,
    pomdp_bound,
    pomdp_bound_isolated,
)
from generator.studies.beyond.robustness import (
    PARAMETRIC_ROUNDS,
    SWEEP_PS,
    accuracy_ranges,
    parametric_functions,
    parametric_robustness,
    robustness,
)
from generator.studies.beyond.writers import render_beyond, write_beyond

__all__ = [
    "GAP_MIXES",
    "GAP_POMDP_ENGINE",
    "PARAMETRIC_ROUNDS",
    "POMDP_TIMEOUT",
    "SWEEP_PS",
    "RationalFunction",
    "accuracy_ranges",
    "derived_gap_columns",
    "dtmc_point",
    "mdp_optimum",
    "optimality_gap",
    "parametric_functions",
    "parametric_robustness",
    "pomdp_bound",
    "pomdp_bound_isolated",
    "render_beyond",
    "robustness",
    "write_beyond",
]
