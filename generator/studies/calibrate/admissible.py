"""Admissibility of a candidate parameter set: a candidate that fails any check gets an
infinite objective, with the reasons recorded (the sweep never runs for it).

* the parameter file's own validation (Params.replace: types, ranges, lambda*F_max < 1);
* every probability of the game in [0, 1]: robot success, the human's true and predicted
  check probabilities, the trust matrices, the fatigue level tables;
* trust matrices and fatigue tables row-stochastic (exact rows summing to 1);
* the paper's worked example (Sec. 5.2; tests/model/test_strategies.py): complex task,
  fatigue level 2, the single-round strategy executes with P = 0.71 at estimate 5 and 0 at
  estimate 1, the predicted check probabilities are 0.30 and 0.94;
* the fatigue curve monotone: the continuous work curve rises and the rest curve falls over
  the game's rounds, and the level chain's expected next level rises with work (never below
  the current level), falls with rest (never above), and is non-decreasing in the level;
  and work can tire a rested human at all (the level chain leaves level 0 under work with a
  positive probability: with a long t_half and a steep k_work the first rounds' increments
  round to nothing at the tables' 1/rounding_denominator, fatigue stays 0 in every strategy,
  and Table 4's relative differences are 0/0).
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any, Sequence

from generator.errors import HrcError
from generator.model import fatigue as fat
from generator.model.belief import nearest_index
from generator.model.game import build_tables
from generator.model.params import Params
from generator.model.strategies import single_round
from generator.tolerances import ROUNDING_GUARD, WORKED_EXAMPLE_CHECK_TOL, WORKED_EXAMPLE_EXEC_TOL

WORKED_EXAMPLE = {"robot": "high", "task": "cpx", "level": 2, "exec": {5: 0.71, 1: 0.0}, "check": {5: 0.30, 1: 0.94}}
"""Paper Sec. 5.2: estimate -> P(exec) and predicted P(check) at fatigue level 2."""


def apply(base: Params, overrides: Sequence[tuple[str, Any]]) -> Params:
    p = base
    for k, v in overrides:
        p = p.replace(k, v)
    return p


def _prob_ok(v: Fraction | float) -> bool:
    return 0 <= v <= 1


def _rows_ok(name: str, rows: Sequence[Any], out: list[str]) -> None:
    for i, row in enumerate(rows):
        vals = list(row.values()) if isinstance(row, dict) else list(row)
        if not all(_prob_ok(v) for v in vals):
            out.append(f"{name} row {i}: a probability outside [0, 1]")
            return
        if sum(vals) != 1:
            out.append(f"{name} row {i}: sums to {float(sum(vals))!r}, not 1")
            return


def check_admissible(params: Params) -> list[str]:
    """The reasons ``params`` is inadmissible (empty: admissible)."""
    out: list[str] = []
    we = WORKED_EXAMPLE
    tables = build_tables(params, we["robot"])
    if not all(_prob_ok(v) for v in tables.p_success.values()):
        out.append("robot success probability outside [0, 1]")
    for kind, table in (("true", tables.check_true), ("predicted", tables.check_pred)):
        for task, vals in table.items():
            if not all(_prob_ok(v) for v in vals):
                out.append(f"{kind} check probability ({task}) outside [0, 1]")
    for name, m in tables.trust.items():
        _rows_ok(f"trust matrix {name}", m, out)
    for mode, rows in tables.fatigue.items():
        _rows_ok(f"fatigue {mode} table", rows, out)
    # the worked example
    sr = single_round(tables)
    for est, want in we["exec"].items():
        i = nearest_index(float(est), tables.grid)
        got = float(sr.p_exec(we["task"], i, we["level"]))
        if abs(got - want) > WORKED_EXAMPLE_EXEC_TOL:
            out.append(
                f"worked example: P(exec | estimate {est}, fatigue {we['level']}) = {got:.2f}, the paper has {want:.2f}"
            )
    for est, want in we["check"].items():
        i = nearest_index(float(est), tables.grid)
        got = float(tables.check_pred[we["task"]][i])
        if abs(got - want) > WORKED_EXAMPLE_CHECK_TOL:
            out.append(f"worked example: predicted P(check | estimate {est}) = {got:.3f}, the paper has {want:.2f}")
    out += fatigue_monotone(params, tables.fatigue)
    return out


def fatigue_monotone(params: Params, tables: Any) -> list[str]:
    f = params.fatigue
    out: list[str] = []
    work = [fat.work_curve(f, 0.0, u) for u in range(params.rounds + 1)]
    rest = [fat.rest_curve(f, f.F_max, u) for u in range(params.rounds + 1)]
    if any(b < a - ROUNDING_GUARD for a, b in zip(work, work[1:])):
        out.append("fatigue work curve not monotone (rises and falls)")
    if any(b > a + ROUNDING_GUARD for a, b in zip(rest, rest[1:])):
        out.append("fatigue rest curve not monotone (falls and rises)")
    for mode, sign in (("work", 1), ("rest", -1)):
        if mode not in tables:
            continue
        nxt = [fat.expected_level(row) for row in tables[mode]]
        if any(sign * (n - lvl) < -ROUNDING_GUARD for lvl, n in enumerate(nxt)):
            out.append(f"fatigue {mode} table moves the level the wrong way")
        if any(b < a - ROUNDING_GUARD for a, b in zip(nxt, nxt[1:])):
            out.append(f"fatigue {mode} table: expected next level decreases with the level")
    if "work" in tables and tables["work"] and set(tables["work"][0]) == {0}:
        out.append(
            "fatigue never rises: one round of work from level 0 stays at level 0 (the first increment rounds to 0)"
        )
    return out


def admissibility(base: Params, overrides: Sequence[tuple[str, Any]]) -> tuple[Params | None, list[str]]:
    """The candidate's parameters and the reasons it is inadmissible (empty: admissible);
    a value the parameter file rejects is one reason (its one-line message)."""
    try:
        params = apply(base, overrides)
    except HrcError as exc:
        return None, [str(exc)]
    try:
        return params, check_admissible(params)
    except (HrcError, ValueError, ZeroDivisionError, OverflowError) as exc:
        return params, [f"{type(exc).__name__}: {exc}"]


__all__ = ["WORKED_EXAMPLE", "admissibility", "apply", "check_admissible", "fatigue_monotone", "math"]
