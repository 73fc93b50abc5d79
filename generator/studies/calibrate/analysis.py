"""What the evaluations show: the conflict analysis (best objective per constraint set),
which parameters matter (rank correlation over the search, one step at the optimum), and
the 30 cells default vs calibrated vs paper.

Conflict analysis. Every scored evaluation says which cells agree in sign. For a constraint
set S of cells ("these cells agree"), the best evaluation satisfying S is the one with the
lowest objective among those where every cell of S agrees. The *contested* cells are those
that disagree in the default or in the best evaluation; for each contested cell and each
pair of them the table gives how many evaluations satisfy the set, the best sign count and
magnitude among them and which cells still disagree there. A pair that no evaluation
satisfies although each cell agrees in some evaluation is a conflict *seen by the search*
(not a proof: the budget samples the box, it does not exhaust it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Sequence

from scipy.stats import spearmanr

from generator.studies.calibrate.objective import Cell, cell_name, log_ratio
from generator.studies.calibrate.search import Evaluation


@dataclass(frozen=True)
class ConstraintRow:
    constraint: tuple[Cell, ...]  # cells required to agree
    satisfied_by: int  # evaluations where they all agree
    best_signs: int | None
    best_magnitude: float | None
    best_index: int | None
    still_disagree: tuple[Cell, ...]
    never_with: tuple[Cell, ...] = ()  # cells that disagree in every satisfying evaluation
    closest: tuple[float, int] | None = None  # one cell: its value nearest the paper's side
    # over all evaluations, and which one

    @property
    def label(self) -> str:
        return " & ".join(cell_name(c) for c in self.constraint) or "(none)"


def agreement(ev: Evaluation) -> dict[Cell, bool]:
    assert ev.score is not None
    return {s.cell: s.agrees for s in ev.score.cells}


def contested_cells(evals: Sequence[Evaluation], best: Evaluation) -> list[Cell]:
    default = next(e for e in evals if e.phase == "default")
    cells = [s.cell for s in best.score.cells] if best.score else []
    bad = set()
    for e in (default, best):
        if e.ok:
            bad |= {c for c, a in agreement(e).items() if not a}
    return [c for c in cells if c in bad]


def _closest(evals: Sequence[Evaluation], cell: Cell) -> tuple[float, int] | None:
    """The cell's value furthest towards the paper's sign over the scored evaluations."""
    vals = [(s.ours, e.index) for e in evals if e.ok for s in e.score.cells if s.cell == cell and math.isfinite(s.ours)]
    if not vals:
        return None
    sign = 1.0 if next(s.paper for e in evals if e.ok for s in e.score.cells if s.cell == cell) > 0 else -1.0
    return max(vals, key=lambda v: (sign * v[0], -v[1]))


def constraint_row(evals: Sequence[Evaluation], constraint: tuple[Cell, ...]) -> ConstraintRow:
    closest = _closest(evals, constraint[0]) if len(constraint) == 1 else None
    ok = [e for e in evals if e.ok and all(agreement(e)[c] for c in constraint)]
    if not ok:
        return ConstraintRow(constraint, 0, None, None, None, (), (), closest)
    b = min(ok, key=lambda e: (e.objective, e.index))
    assert b.score is not None
    cells = list(agreement(b))
    never = tuple(c for c in cells if all(not agreement(e)[c] for e in ok))
    return ConstraintRow(
        constraint,
        len(ok),
        b.score.signs,
        b.score.magnitude,
        b.index,
        tuple(c for c, a in agreement(b).items() if not a),
        never,
        closest,
    )


def conflicts(evals: Sequence[Evaluation], best: Evaluation) -> list[ConstraintRow]:
    """Best objective per constraint set: none, each contested cell, each pair of them,
    and all of them together."""
    cont = contested_cells(evals, best)
    sets: list[tuple[Cell, ...]] = [()] + [(c,) for c in cont]
    sets += list(itertools.combinations(cont, 2))
    if len(cont) > 2:
        sets.append(tuple(cont))
    return [constraint_row(evals, s) for s in sets]


@dataclass(frozen=True)
class Influence:
    parameter: str
    rho_signs: float  # Spearman rank correlation with the sign count (search evals)
    rho_magnitude: float  # ... with the magnitude term
    step: float | None  # the one-step move at the optimum (parameter units)
    d_signs: int | None  # change of the sign count for that step
    d_magnitude: float | None  # change of the magnitude term
    flips: tuple[str, ...]  # cells whose agreement changes


def influences(
    evals: Sequence[Evaluation], keys: Sequence[str], best: Evaluation, defaults: dict[str, float]
) -> list[Influence]:
    scored = [e for e in evals if e.ok and e.phase in ("screen", "local")]
    out = []
    for k in keys:
        xs = [float(dict(e.values).get(k, defaults[k])) for e in scored]
        rs = rm = math.nan
        if len(scored) >= 3 and len(set(xs)) > 1:
            sg = [e.score.signs for e in scored]
            mg = [min(e.score.magnitude, 1e6) for e in scored]
            rs = float(spearmanr(xs, sg).statistic) if len(set(sg)) > 1 else 0.0
            rm = float(spearmanr(xs, mg).statistic) if len(set(mg)) > 1 else 0.0
        step = ds = dm = None
        flips: tuple[str, ...] = ()
        sens = [e for e in evals if e.phase == "sensitivity" and _differs_only_in(e.values, best.values, k, defaults)]
        if sens and best.ok:
            e = sens[0]
            step = float(dict(e.values)[k]) - float(dict(best.values).get(k, defaults[k]))
            if e.ok:
                ds = e.score.signs - best.score.signs
                dm = e.score.magnitude - best.score.magnitude
                a, b = agreement(best), agreement(e)
                flips = tuple(cell_name(c) for c in a if a[c] != b[c])
        out.append(Influence(k, rs, rm, step, ds, dm, flips))
    return out


def _differs_only_in(values: tuple, base: tuple, key: str, defaults: dict[str, float]) -> bool:
    v, b = dict(defaults) | dict(values), dict(defaults) | dict(base)
    return v.get(key) != b.get(key) and all(v[k] == b[k] for k in v if k != key)


def cells_table(default: Evaluation, best: Evaluation, eps: float) -> list[dict[str, object]]:
    """The target cells: paper, default and calibrated values, signs, |log ratio| (the
    objective's near-zero floor eps)."""
    assert default.score is not None and best.score is not None
    eps_rows = []
    for d, c in zip(default.score.cells, best.score.cells):
        m, o, mix = d.cell
        eps_rows.append(
            {
                "metric": m,
                "vs": o,
                "task_mix": f"{mix:g}/{1 - mix:.1g}",
                "paper_%": d.paper,
                "default_%": d.ours,
                "calibrated_%": c.ours,
                "default_sign": d.agrees,
                "calibrated_sign": c.agrees,
                "default_abs_log": abs(log_ratio(d.ours, d.paper, eps)),
                "calibrated_abs_log": abs(log_ratio(c.ours, c.paper, eps)),
            }
        )
    return eps_rows


__all__ = [
    "ConstraintRow",
    "Influence",
    "agreement",
    "cells_table",
    "conflicts",
    "constraint_row",
    "contested_cells",
    "influences",
]
