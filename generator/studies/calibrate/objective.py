"""What "close to the paper" means: the objective of the calibration.

A cell is one number of the paper's Tables 3-5 (metric, compared strategy, task mix): the
relative difference, in percent, of the multi-round model's value against no-trust or
single-round (pipeline/collate.py's PAPER and paper_comparison). For ours o and the paper's p:

* ``near_zero`` eps (percentage points): |o| < eps has no trustworthy sign; it never counts
  as agreeing. Magnitudes are floored at eps before taking logarithms, so a zero is finite.
* a cell **agrees** when |o| >= eps and sign(o) = sign(p); its term is
  ln(max(|o|, eps) / max(|p|, eps))^2 (the squared log-ratio: a factor 2 off costs 0.48 on
  either side);
* a cell that does not agree costs ``disagree_penalty`` (default 5.3 = ln(10)^2: as bad as a
  factor 10 off) plus ln(1 + |o| / max(|p|, eps))^2, which grows the further ours lies on
  the wrong side, so the search is pulled towards zero and across it;
* magnitude (``[objective] magnitude``): "mean_square" = the weighted mean of the terms
  (per-table weights); "median" = the reported magnitude error below itself (unweighted),
  and in both cases
      objective = (cells - signs) * big + min(magnitude, big - 1)
  so one more sign agreement always beats any magnitude (lexicographic; big = 1000).

The reported magnitude error is the median over the cells of |ln(max(|o|, eps) /
max(|p|, eps))|, whatever the signs (the issue's "median |log(ours/paper)|"). The mean
square weighs a few far-off cells most; the median ignores how far off the worst third is.
"""

from __future__ import annotations

__all__ = [
    "Cell",
    "CellScore",
    "Score",
    "cell_name",
    "log_ratio",
    "ours_from_comparison",
    "paper_value",
    "score",
    "score_cell",
]

import math
import statistics
from dataclasses import dataclass
from typing import Mapping, Sequence

import pandas as pd

from generator.pipeline.collate import PAPER, PAPER_MIXES
from generator.studies.calibrate.config import Objective

Cell = tuple[str, str, float]  # (metric, vs, mix)


def cell_name(cell: Cell) -> str:
    m, o, mix = cell
    return f"{m}/{o}/{mix:g}"


@dataclass(frozen=True)
class CellScore:
    cell: Cell
    ours: float
    paper: float
    agrees: bool
    term: float


@dataclass(frozen=True)
class Score:
    cells: tuple[CellScore, ...]
    signs: int
    magnitude: float
    objective: float
    median_abs_log: float

    @property
    def n(self) -> int:
        return len(self.cells)


def paper_value(cell: Cell) -> float:
    m, o, mix = cell
    return PAPER[(m, o)][PAPER_MIXES.index(mix)]


def ours_from_comparison(cmp: pd.DataFrame) -> dict[Cell, float]:
    """The cells of a :func:`generator.pipeline.collate.paper_comparison` frame."""
    out: dict[Cell, float] = {}
    for _, row in cmp[cmp["sign_agrees"].notna()].iterrows():
        mix = float(str(row["task_mix"]).split("/")[0])
        out[(row["metric"], row["vs"], mix)] = float(row["ours_%"])
    return out


def log_ratio(ours: float, paper: float, eps: float) -> float:
    return math.log(max(abs(ours), eps) / max(abs(paper), eps))


def score_cell(cell: Cell, ours: float, obj: Objective) -> CellScore:
    p = paper_value(cell)
    eps = obj.near_zero
    if not math.isfinite(ours):
        return CellScore(cell, ours, p, False, math.inf)
    agrees = abs(ours) >= eps and (ours > 0) == (p > 0)
    if agrees:
        term = log_ratio(ours, p, eps) ** 2
    else:
        term = obj.disagree_penalty + math.log1p(abs(ours) / max(abs(p), eps)) ** 2
    return CellScore(cell, ours, p, agrees, term)


def score(ours: Mapping[Cell, float], cells: Sequence[Cell], obj: Objective) -> Score:
    """The objective of one parameter set (see the module text); a missing cell is inf."""
    scored = tuple(score_cell(c, ours.get(c, math.nan), obj) for c in cells)
    signs = sum(s.agrees for s in scored)
    w = [obj.weights.get(s.cell[0], 1.0) for s in scored]
    total_w = sum(w)
    magnitude = sum(wi * s.term for wi, s in zip(w, scored)) / total_w if total_w else math.inf
    if not math.isfinite(magnitude):
        return Score(scored, signs, math.inf, math.inf, math.inf)
    med = statistics.median(abs(log_ratio(s.ours, s.paper, obj.near_zero)) for s in scored)
    if obj.magnitude == "median":
        magnitude = med
    objective = (len(cells) - signs) * obj.big + min(magnitude, obj.big - 1)
    return Score(scored, signs, magnitude, objective, med)
