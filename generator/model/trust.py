"""Hidden trust: the discretised linear-Gaussian dynamics on the Likert scale 1..7.

Row h of the matrix for scenario s is P(h' | h) proportional to
exp(-(h' - (alpha_s*h + beta_s))^2 / (2 sigma_s^2)), normalised over h' = 1..7 (this is
exactly how Sheng et al.'s published matrices are built, see MODEL-NOTES), then
quantised to exact multiples of 1/probability_denominator.
"""

from __future__ import annotations

__all__ = ["LEVELS", "all_matrices", "gaussian_row", "transition_matrix", "transition_matrix_float"]

from fractions import Fraction

import numpy as np

from generator.model.params import TRUST_LEVELS, Params, TrustScenario
from generator.model.quantise import quantise_row

LEVELS = np.array(TRUST_LEVELS, dtype=float)


def gaussian_row(mean: float, sigma: float, support: np.ndarray = LEVELS) -> np.ndarray:
    """exp(-(x - mean)^2 / (2 sigma^2)) over the support, normalised (float)."""
    logw = -((support - mean) ** 2) / (2.0 * sigma**2)
    w = np.exp(logw - logw.max())  # stable far outside 1..7
    return w / w.sum()


def transition_matrix_float(s: TrustScenario) -> np.ndarray:
    """Unquantised 7x7 matrix, rows = current trust 1..7."""
    return np.vstack([gaussian_row(s.alpha * h + s.beta, s.sigma) for h in LEVELS])


def transition_matrix(s: TrustScenario, denominator: int) -> tuple[tuple[Fraction, ...], ...]:
    """Exact 7x7 matrix whose rows sum to exactly 1."""
    return tuple(quantise_row(row, denominator) for row in transition_matrix_float(s))


def all_matrices(params: Params) -> dict[str, tuple[tuple[Fraction, ...], ...]]:
    den = params.numerics.probability_denominator
    return {name: transition_matrix(s, den) for name, s in params.trust.scenarios.items()}
