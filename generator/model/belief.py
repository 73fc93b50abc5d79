"""The robot's trust evaluation (paper eqs. 3-5) and its finite approximation.

Exact filter. At round t the robot holds a belief b over the hidden trust h_t. It sees
the task, its own action, the human's action and, after a check, the outcome. The
human's action is the only observation that depends on h_t (likelihood P(check|tau,h)
or 1 - P(check|tau,h); 1 when the robot quits, since re-execution is certain); the
outcome selects the trust scenario. So
    posterior(h)  ~ b(h) * L(a_h | tau, h)
    b'(h')        = sum_h posterior(h) * T_s(h, h')            (s = task x work x outcome)
and the robot's trust evaluation is h_pre = sum_h h * b'(h).

Finite estimator (what PRISM models carry). The estimate is a point of the grid
1, 1+1/r, ..., 7 (r = estimator.resolution). Estimate m stands for a *canonical belief*
b_m: the discretised Gaussian of width belief_sd whose mean is exactly m (the point
masses at 1 and at 7 for the ends). One round maps m to the exact Bayes update of b_m,
whose mean mu' is then split between the two neighbouring grid points with
probabilities that preserve mu' (quantised to 1/rounding_denominator). The
approximation is therefore: (i) the belief shape is reset to the canonical shape every
round, (ii) the rounding of mu' is randomised. Its error against the exact filter is
measured by simulate.py (mode "exact") and reported.
"""

from __future__ import annotations

__all__ = [
    "bayes_update",
    "canonical_belief",
    "estimate_grid",
    "estimator_table",
    "likelihood",
    "nearest_index",
    "posterior",
    "project",
]

from fractions import Fraction
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from generator.tolerances import ROUNDING_GUARD
from generator.model.params import SCENARIO_KINDS, TASKS, Params
from generator.model.quantise import split_between
from generator.model.trust import LEVELS, gaussian_row


def estimate_grid(params: Params) -> np.ndarray:
    r = params.estimator.resolution
    return 1.0 + np.arange(6 * r + 1) / r


@lru_cache(maxsize=4096)
def canonical_belief(mean: float, sd: float) -> tuple[float, ...]:
    """The discretised N(mu, sd^2) on 1..7 whose mean is exactly `mean`."""
    if mean <= 1.0 + ROUNDING_GUARD:
        return (1.0, 0, 0, 0, 0, 0, 0)
    if mean >= 7.0 - ROUNDING_GUARD:
        return (0, 0, 0, 0, 0, 0, 1.0)

    def gap(mu: float) -> float:
        return float(gaussian_row(mu, sd) @ LEVELS) - mean

    mu = brentq(gap, -60.0 * sd - 10, 68.0 + 60.0 * sd, xtol=1e-13, rtol=1e-15, maxiter=500)
    return tuple(float(v) for v in gaussian_row(mu, sd))


def likelihood(check_true: np.ndarray, kind: str) -> np.ndarray:
    """L(observed human action | h) for h = 1..7 (check_true = P(check|tau,h))."""
    if kind in ("check_success", "check_failure"):
        return check_true
    if kind == "unchecked":
        return 1.0 - check_true
    if kind == "quit":
        return np.ones_like(check_true)
    raise ValueError(f"unknown observation kind {kind!r}")


def posterior(belief: np.ndarray, lik: np.ndarray) -> np.ndarray:
    """The normalised b(h) * L(h) (the belief itself where that is 0); ``lik`` broadcasts
    against ``belief`` (one likelihood, or one per row of a batch)."""
    post = belief * lik
    norm = post.sum(axis=-1, keepdims=True)
    ok = norm > 0
    if ok.all():  # (the usual case: np.where over a batch costs more than the rest)
        return post / norm
    return np.where(ok, post / np.where(ok, norm, 1), belief)


def bayes_update(belief: np.ndarray, check_true: np.ndarray, kind: str, matrix: np.ndarray) -> np.ndarray:
    """Exact one-round filter step; works on a single belief (7,) or a batch (n, 7)."""
    return posterior(belief, likelihood(check_true, kind)) @ matrix


def estimator_table(
    params: Params, check_true: dict[str, np.ndarray], matrices: dict[str, np.ndarray]
) -> dict[tuple[str, str], tuple[dict[int, Fraction], ...]]:
    """(task, kind) -> for each estimate index e, the distribution of the next index."""
    grid = estimate_grid(params)
    den, sd = params.numerics.rounding_denominator, params.estimator.belief_sd
    table: dict[tuple[str, str], tuple[dict[int, Fraction], ...]] = {}
    for task in TASKS:
        for kind in SCENARIO_KINDS:
            rows = []
            for m in grid:
                b = np.array(canonical_belief(float(m), sd))
                nb = bayes_update(b, check_true[task], kind, matrices[f"{task}_{kind}"])
                rows.append(project(float(nb @ LEVELS), grid, den))
            table[(task, kind)] = tuple(rows)
    return table


def project(mu: float, grid: np.ndarray, den: int) -> dict[int, Fraction]:
    """Mean-preserving split of mu between its two neighbouring grid points."""
    mu = min(max(mu, float(grid[0])), float(grid[-1]))
    hi = int(np.searchsorted(grid, mu - ROUNDING_GUARD))
    if hi == 0:
        return {0: Fraction(1)}
    lo = hi - 1
    w = split_between(mu, float(grid[lo]), float(grid[hi]), den)
    out = {lo: 1 - w, hi: w}
    return {k: v for k, v in out.items() if v}


def nearest_index(h_pre: float, grid: np.ndarray) -> int:
    return int(np.argmin(np.abs(grid - h_pre)))
