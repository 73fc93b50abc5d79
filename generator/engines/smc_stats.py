"""Confidence bounds and the sequential decision of a bounded requirement from i.i.d. samples
of the game (statistical model checking, issue 26; docs/game-verdicts.md).

* Probabilities (a 0/1 sample per path): exact Clopper-Pearson one-sided bounds.
* Expected rewards (a sample in a known range [lo, hi] per path): the empirical Bernstein
  bound of Maurer and Pontil (2009, Thm. 4), scaled to the range: with probability >= 1 - d
  the mean is at most  m + sqrt(2 V ln(2/d) / n) + 7 (hi - lo) ln(2/d) / (3 (n - 1))
  (V the unbiased sample variance), and symmetrically at least m - the same. It holds for
  any distribution on [lo, hi] and is much narrower than Hoeffding's (hi - lo) sqrt(ln(1/d)
  / (2n)) when the variance is small against the range, as for round averages.

The decision looks at the cumulative path counts SMC_LOOKS, each look with its bounds at
levels SMC_ALPHA / K (the side that would FAIL the requirement) and SMC_BETA / K (the side
that would PASS it), K = the number of looks: by the union bound a FAIL of a requirement
that holds has probability <= SMC_ALPHA, a PASS of one that does not <= SMC_BETA, however
early the test stops.
"""

from __future__ import annotations

__all__ = [
    "Bounds",
    "CLOPPER_PEARSON",
    "Decision",
    "EMPIRICAL_BERNSTEIN",
    "FAIL",
    "PASS",
    "PROBABILITY",
    "REWARD",
    "UNDECIDED",
    "bounds",
    "cp_lower",
    "cp_upper",
    "decide",
    "eb_half_width",
]

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.stats import beta as beta_dist

from generator.errors import ParameterError
from generator.tolerances import SMC_ALPHA, SMC_BETA, SMC_LOOKS

PROBABILITY, REWARD = "probability", "reward"
PASS, FAIL, UNDECIDED = "PASS", "FAIL", "UNDECIDED"
CLOPPER_PEARSON = "Clopper-Pearson"
EMPIRICAL_BERNSTEIN = "empirical Bernstein"


def cp_lower(k: int, n: int, level: float) -> float:
    """P(p < bound) <= level for k successes in n Bernoulli(p) trials."""
    return 0.0 if k == 0 else float(beta_dist.ppf(level, k, n - k + 1))


def cp_upper(k: int, n: int, level: float) -> float:
    """P(p > bound) <= level."""
    return 1.0 if k == n else float(beta_dist.ppf(1 - level, k + 1, n - k))


def eb_half_width(samples: np.ndarray, span: float, level: float) -> float:
    """One side of the empirical Bernstein bound at ``level`` for samples of range ``span``."""
    n = len(samples)
    log = math.log(2 / level)
    var = float(samples.var(ddof=1)) if n > 1 else span**2
    return math.sqrt(2 * var * log / n) + 7 * span * log / (3 * (n - 1))


@dataclass(frozen=True)
class Bounds:
    estimate: float
    lower: float  # P(true < lower) <= lower_level
    upper: float  # P(true > upper) <= upper_level
    lower_level: float
    upper_level: float


def bounds(samples: np.ndarray, kind: str, lo: float, hi: float, lower_level: float, upper_level: float) -> Bounds:
    n = len(samples)
    if kind == PROBABILITY:
        k = int(np.count_nonzero(samples))
        return Bounds(k / n, cp_lower(k, n, lower_level), cp_upper(k, n, upper_level), lower_level, upper_level)
    m = float(samples.mean())
    span = hi - lo
    return Bounds(
        m,
        max(lo, m - eb_half_width(samples, span, lower_level)),
        min(hi, m + eb_half_width(samples, span, upper_level)),
        lower_level,
        upper_level,
    )


@dataclass(frozen=True)
class Decision:
    status: str  # PASS | FAIL | UNDECIDED
    paths: int
    bounds: Bounds
    method: str
    looks: int  # looks taken

    @property
    def confidence(self) -> float:
        """Of the interval [lower, upper] at the last look: 1 - alpha - beta over all looks."""
        return 1 - SMC_ALPHA - SMC_BETA


def decide(
    draw: Callable[[int, int], np.ndarray],
    kind: str,
    op: str,
    bound: float,
    lo: float,
    hi: float,
    looks: tuple[int, ...] = SMC_LOOKS,
    alpha: float = SMC_ALPHA,
    beta: float = SMC_BETA,
) -> Decision:
    """The sequential test of ``mean op bound``: ``draw(batch_index, n)`` gives n new i.i.d.
    samples (batch i always the same for a given seed); at each look the passing side's bound
    is at level beta/K and the failing side's at alpha/K."""
    if op not in (">=", ">", "<=", "<"):
        raise ParameterError(f"smc: a requirement's bound must be one of >= > <= <, got {op!r}")
    if not looks or any(b <= a for a, b in zip(looks, looks[1:])) or looks[0] < 2:
        raise ParameterError(f"smc: looks must be increasing path counts >= 2, got {looks}")
    K = len(looks)
    upward = op in (">=", ">")  # the requirement is a lower bound on the mean
    pass_level, fail_level = beta / K, alpha / K
    parts: list[np.ndarray] = []
    have = 0
    b: Bounds | None = None
    for i, n in enumerate(looks):
        parts.append(np.asarray(draw(i, n - have), dtype=float))
        have = n
        x = np.concatenate(parts)
        if upward:
            b = bounds(x, kind, lo, hi, pass_level, fail_level)
            passes = b.lower >= bound if op == ">=" else b.lower > bound
            fails = b.upper < bound if op == ">=" else b.upper <= bound
        else:
            b = bounds(x, kind, lo, hi, fail_level, pass_level)
            passes = b.upper <= bound if op == "<=" else b.upper < bound
            fails = b.lower > bound if op == "<=" else b.lower >= bound
        if passes or fails:
            return Decision(PASS if passes else FAIL, n, b, _method(kind), i + 1)
    assert b is not None
    return Decision(UNDECIDED, looks[-1], b, _method(kind), K)


def _method(kind: str) -> str:
    return CLOPPER_PEARSON if kind == PROBABILITY else EMPIRICAL_BERNSTEIN
