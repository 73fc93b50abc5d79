"""Where the finite model's error comes from (issue 16): the paper's game with one ingredient
of the finite model put back at a time, beside the finite model's own error.

The game (model_error.exact_game: exact Bayes filter, nearest-estimate read, continuous
curves) is simulated again with exactly one change: the strategy's estimate drawn between
the two grid points around h_pre with the projection's mean-preserving weights
("read_split", simulate's belief mode exact-split), the finite estimator ("estimator"), or
the finite fatigue chain ("fatigue_grid"). Written by `hrc verify --convergence` through
representations.write_error_sources; same settings and cache as the approximation table.
"""

from __future__ import annotations

__all__ = ["ERROR_SOURCES", "SIMPLEX_DENOMINATORS", "belief_grid_table", "error_sources_summary", "error_sources_table"]

from typing import Any, Sequence

import numpy as np
import pandas as pd

from generator.model import simplex as sx
from generator.model.game import build_tables
from generator.model.params import SCENARIO_KINDS, TASKS, Params
from generator.model.strategies import strategy
from generator.pipeline.model_error import METRICS, ErrorSettings, bound, exact_game, finite_model, simulated

# Each source is the game with ONE ingredient of the finite model put back (simulated):
# (label, belief mode, fatigue mode; None = the candidate's own fatigue representation).
ERROR_SOURCES: tuple[tuple[str, str, str | None], ...] = (
    ("read_split", "exact-split", "continuous"),  # exact filter, strategy read at a random
    # neighbour (the projection's rounding)
    ("estimator", "finite", "continuous"),  # the finite estimator (shape + rounding)
    ("fatigue_grid", "exact", None),  # the finite fatigue representation
)


def error_sources_table(
    params: Params,
    *,
    robots: Sequence[str] | None = None,
    mixes: Sequence[float] | None = None,
    strategies: Sequence[str] = ("single-round", "multi-round"),
    settings: ErrorSettings = ErrorSettings(),
) -> pd.DataFrame:
    """Per point and metric of the trust-aware robots: the finite model's error against the
    game (exact), and the error of the game with one ingredient of the finite model put back
    (ERROR_SOURCES, each simulated). A source's difference is between two simulations, so it
    is judged against the looser of the fixed tolerance and the two half-widths combined
    (sqrt(ci_game^2 + ci_source^2)); ``*_within`` says whether it stays inside."""
    rows: list[dict[str, Any]] = []
    rep = params.fatigue.model
    for robot in robots or list(params.robots):
        tabs = build_tables(params, robot)
        for mix in mixes or params.design_task_mixes:
            for model in strategies:
                table = strategy(tabs, model, mix)
                game = exact_game(tabs, table, mix, settings)
                fin = finite_model(tabs, table, mix, settings)
                parts = {
                    label: simulated(tabs, table, mix, settings, belief, fatigue or rep)
                    for label, belief, fatigue in ERROR_SOURCES
                }
                for metric in METRICS:
                    g, ci = game[metric]
                    b = bound(metric, g, ci)
                    row: dict[str, Any] = {
                        "robot": robot,
                        "strategy": model,
                        "p": mix,
                        "metric": metric,
                        "game": g,
                        "ci95": ci,
                        "bound": b,
                        "model_diff": fin[metric] - g,
                        "model_within": abs(fin[metric] - g) <= b + 1e-12,
                    }
                    for label, part in parts.items():
                        v = part[metric][0]
                        row[f"{label}_diff"] = v - g
                        row[f"{label}_within"] = _within(metric, game[metric], part[metric])
                    rows.append(row)
    return pd.DataFrame(rows)


def _within(metric: str, game: Sequence[float], part: Sequence[float]) -> bool:
    """A simulated column against the game ([mean, ci95] each): within the looser of the fixed
    tolerance and the two 95 % half-widths combined."""
    g, ci = game
    v, ci_s = part
    return abs(v - g) <= bound(metric, g, float(np.hypot(ci, ci_s))) + 1e-12


def error_sources_summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per column of error_sources_table and metric: rows within, largest |difference|."""
    out = []
    for col in ["model"] + [label for label, _, _ in ERROR_SOURCES]:
        for metric, g in df.groupby("metric", sort=False):
            out.append(
                {
                    "error": col,
                    "metric": metric,
                    "rows": len(g),
                    "within": int(g[f"{col}_within"].sum()),
                    "max_abs_diff": float(g[f"{col}_diff"].abs().max()),
                }
            )
        out.append(
            {
                "error": col,
                "metric": "all",
                "rows": len(df),
                "within": int(df[f"{col}_within"].sum()),
                "max_abs_diff": float("nan"),
            }
        )
    return pd.DataFrame(out)


SIMPLEX_DENOMINATORS = (10, 20, 40, 80)  # the belief grids of belief_grid_table (1/D)


def belief_grid_table(
    params: Params,
    *,
    denominators: Sequence[int] = SIMPLEX_DENOMINATORS,
    robots: Sequence[str] | None = None,
    mixes: Sequence[float] | None = None,
    strategies: Sequence[str] = ("single-round", "multi-round"),
    settings: ErrorSettings = ErrorSettings(),
) -> pd.DataFrame:
    """How large a finite belief must be for the estimator to follow the game: one row per
    belief representation of the trust-aware points, the canonical estimator of the models
    ("estimate", params' resolution) and the whole belief quantised on the simplex grid 1/D
    (model/simplex.py), each put back alone into the game (fatigue continuous, simulated)
    and judged like error_sources_table's columns; ``beliefs`` = the finite beliefs it
    needs: the estimates, or the grid beliefs any strategy reaches in params.rounds rounds
    (simplex.reachable, exact count)."""
    reps: list[tuple[str, str, int | None]] = [("estimate", "finite", None)]
    reps += [(f"simplex D={d}", "simplex", d) for d in denominators]
    diffs: dict[str, list[tuple[str, float, bool]]] = {label: [] for label, _, _ in reps}
    count: dict[str, int] = {}
    for robot in robots or list(params.robots):
        tabs = build_tables(params, robot)
        if not count:  # the human's checks, the trust dynamics, b0: none is the robot's
            updates = {
                f"{t}_{kind}": (np.array(tabs.check_true[t], dtype=float), kind, tabs.trust_np[f"{t}_{kind}"])
                for t in TASKS
                for kind in SCENARIO_KINDS
            }
            count = {
                label: tabs.n_est if d is None else sx.reachable([float(v) for v in tabs.b0], d, updates, params.rounds)
                for label, _, d in reps
            }
        for mix in mixes or params.design_task_mixes:
            for model in strategies:
                table = strategy(tabs, model, mix)
                game = exact_game(tabs, table, mix, settings)
                for label, belief, d in reps:
                    part = simulated(tabs, table, mix, settings, belief, "continuous", d)
                    for metric in METRICS:
                        diff = part[metric][0] - game[metric][0]
                        diffs[label].append((metric, diff, _within(metric, game[metric], part[metric])))
    out = []
    for label, _, d in reps:
        rows = diffs[label]
        row: dict[str, Any] = {
            "belief": label,
            "beliefs": count[label],
            "within": f"{sum(ok for _, _, ok in rows)}/{len(rows)}",
        }
        for metric in METRICS:
            row[f"{metric}_max_abs_diff"] = max(abs(x) for m, x, _ in rows if m == metric)
        out.append(row)
    return pd.DataFrame(out)
