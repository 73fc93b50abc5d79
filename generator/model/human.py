"""Human policy (paper eq. 11): P(check | tau, exec, h) = S(f(tau, h)) * P0_tau.

f(tau, h) = c_tau - k*h (a trust-weighted function, higher trust -> fewer checks).
When the robot quits, the human re-executes with probability 1.
"""

from __future__ import annotations

__all__ = ["check_probability", "check_table", "sigmoid"]

from fractions import Fraction

import numpy as np

from generator.model.params import TASKS, TRUST_LEVELS, Params
from generator.model.quantise import quantise_prob


def sigmoid(x: np.ndarray | float) -> np.ndarray | float:
    # exp(-x) overflows to inf for x below about -709, and 1 / (1 + inf) is the limit 0
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-np.asarray(x, dtype=float)))


def check_probability(params: Params, task: str, h: np.ndarray | float) -> np.ndarray | float:
    """Unquantised P(check | task, exec, h) for any (real-valued) trust h."""
    hu = params.human
    return sigmoid(hu.c[task] - hu.k * np.asarray(h, dtype=float)) * hu.P0[task]


def check_table(params: Params) -> dict[str, tuple[Fraction, ...]]:
    """Exact P(check) per task for true trust 1..7 (what the hidden human does)."""
    den = params.numerics.probability_denominator
    return {t: tuple(quantise_prob(float(check_probability(params, t, h)), den) for h in TRUST_LEVELS) for t in TASKS}
