"""Fatigue: logistic growth while working, exponential recovery while resting (paper
eqs. 8-10, after Glock et al.), discretised into levels 0..L.

Continuous model (one round = one time unit, t0 = last switch between work and rest):
    F_work(t) = [S(k_w (t - t0 - t_half)) - S(-k_w t_half)] * (F_max - F(t0)) + F(t0)
    F_rest(t) = F(t0) * exp(-k_r (t - t0))
Both curves equal F(t0) at t = t0, so F is continuous at every switch.

Finite model. Resting is memoryless, so one round of rest maps F to F*exp(-k_r) exactly.
Working is not: the increment depends on how long the current work spell has lasted.
The level table uses the *equivalent-time* approximation: a worker at fatigue F is
placed at the time u* at which a spell started rested would reach F, and one round of
work moves them to that curve's value at u*+1 (exact for a spell that started from
F(t0)=0, an approximation after partial recovery). The next value is then split between
the two neighbouring levels with probabilities that preserve its mean (so small
increments are not lost to rounding). The exact-belief simulator (simulate.py) tracks
the continuous curve with anchors, which measures this approximation.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from generator.tolerances import ROUNDING_GUARD
from generator.model.params import Fatigue, Params
from generator.model.quantise import split_between


def _s(x: float) -> float:
    """The logistic function, without overflow for any finite x."""
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    z = math.exp(x)
    return z / (1.0 + z)


def work_curve(f: Fatigue, f0: float, u: float) -> float:
    """F after u rounds of continuous work starting at fatigue f0 (paper eq. 8)."""
    g = _s(f.k_work * (u - f.t_half)) - _s(-f.k_work * f.t_half)
    return g * (f.F_max - f0) + f0


def rest_curve(f: Fatigue, f0: float, u: float) -> float:
    """F after u rounds of rest starting at fatigue f0 (paper eq. 9)."""
    return f0 * math.exp(-f.k_rest * u)


def work_ceiling(f: Fatigue) -> float:
    """sup of the rested work curve: F_max * (1 - S(-k_w t_half))."""
    return f.F_max * (1.0 - _s(-f.k_work * f.t_half))


def equivalent_time(f: Fatigue, value: float) -> float:
    """u >= 0 with work_curve(f, 0, u) = value (inf at or above the ceiling)."""
    if value <= 0:
        return 0.0
    top = work_ceiling(f)
    if value >= top:
        return math.inf
    base = _s(-f.k_work * f.t_half)
    y = value / f.F_max + base          # = S(k_w (u - t_half))
    if y >= 1.0:                        # rounding at the ceiling
        return math.inf
    return f.t_half + math.log(y / (1.0 - y)) / f.k_work


def work_step(f: Fatigue, value: float) -> float:
    """Fatigue after one more round of work (equivalent-time approximation)."""
    u = equivalent_time(f, value)
    if math.isinf(u):
        return value
    return max(value, work_curve(f, 0.0, u + 1.0))


def rest_step(f: Fatigue, value: float) -> float:
    return rest_curve(f, value, 1.0)


def level_value(f: Fatigue, level: int) -> float:
    return level * f.F_max / f.levels


def _split(f: Fatigue, value: float, den: int) -> dict[int, Fraction]:
    pos = value * f.levels / f.F_max
    lo = min(int(math.floor(pos + ROUNDING_GUARD)), f.levels)
    hi = min(lo + 1, f.levels)
    w = split_between(pos, lo, hi, den) if hi > lo else Fraction(0)
    out = {lo: 1 - w}
    if w:
        out[hi] = w
    return {k: v for k, v in out.items() if v}


def level_tables(params: Params) -> dict[str, tuple[dict[int, Fraction], ...]]:
    """{'work': [dist over next level for each level], 'rest': [...]}, exact rows."""
    f, den = params.fatigue, params.numerics.rounding_denominator
    levels = range(f.levels + 1)
    return {
        "work": tuple(_split(f, work_step(f, level_value(f, l)), den) for l in levels),
        "rest": tuple(_split(f, rest_step(f, level_value(f, l)), den) for l in levels),
    }


def expected_level(dist: dict[int, Fraction]) -> float:
    return float(sum(k * v for k, v in dist.items()))


def continuous_curve(f: Fatigue, pattern: list[bool]) -> np.ndarray:
    """Exact continuous fatigue along a work (True) / rest (False) pattern, F(0)=0."""
    out = [0.0]
    anchor, u, mode = 0.0, 0, None
    for work in pattern:
        if work != mode:
            anchor, u, mode = out[-1], 0, work
        u += 1
        out.append(work_curve(f, anchor, u) if work else rest_curve(f, anchor, u))
    return np.array(out)
