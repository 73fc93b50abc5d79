"""Fatigue: logistic growth while working, exponential recovery while resting (paper
eqs. 8-10, after Glock et al.), and its two finite representations (fatigue.model).

Continuous model (one round = one time unit, t0 = last switch between work and rest):
    F_work(t) = [S(k_w (t - t0 - t_half)) - S(-k_w t_half)] * (F_max - F(t0)) + F(t0)
    F_rest(t) = F(t0) * exp(-k_r (t - t0))
Both curves equal F(t0) at t = t0, so F is continuous at every switch.

Finite representation "spells" (the paper's curves; SpellChain below). The state is the
mode m (work/rest), the anchor F(t0) on the grid 0, d, 2d, ..., F_max (d = F_max/levels
/anchors_per_level) and the rounds u since the last switch, so F = F_m(F(t0), u) is
eq. 8 or 9 itself. u counts up to the cap U(m, anchor): the first u at which the curve is
within fatigue.saturation of its limit (F_max (1 - S(-k_w t_half)) + ... for work, 0 for
rest); beyond the cap the value is held at F_m(F(t0), U) (an error <= saturation, both
curves being monotone). Only the value at a switch is rounded: the new anchor F(t0) is
split between its two neighbouring grid points with probabilities preserving its mean.
Both curves are affine in F(t0), so for any work/rest pattern the expected fatigue of
the chain equals the continuous curve exactly (up to the cap and the 1e-6 quantisation
of the split weights and curve values); what remains is the spread the rounding adds,
which the robot sees through the level it reads.

Finite representation "levels" (the older level chain). Resting is memoryless, so one round of rest maps F to F*exp(-k_r) exactly.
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

__all__ = [
    "FatigueChain",
    "continuous_curve",
    "equivalent_time",
    "expected_level",
    "fatigue_chain",
    "level_chain",
    "level_of",
    "level_tables",
    "level_value",
    "levels_of",
    "rest_curve",
    "rest_step",
    "spell_caps",
    "spell_chain",
    "work_ceiling",
    "work_curve",
    "work_step",
]

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Sequence

import numpy as np

from generator.tolerances import ROUNDING_GUARD
from generator.model.params import Fatigue, Params
from generator.model.quantise import quantise_prob, split_between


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
    y = value / f.F_max + base  # = S(k_w (u - t_half))
    if y >= 1.0:  # rounding at the ceiling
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


def level_of(f: Fatigue, value: float | Fraction) -> int:
    """The fatigue level the robot reads: the nearest level, halves rounded up."""
    pos = Fraction(value) * f.levels / Fraction(repr(f.F_max))
    return min(f.levels, max(0, math.floor(pos + Fraction(1, 2))))


def levels_of(f: Fatigue, values: np.ndarray) -> np.ndarray:
    """level_of for an array of floats (same rule)."""
    return np.clip(np.floor(values * f.levels / f.F_max + 0.5), 0, f.levels).astype(int)


@dataclass(frozen=True)
class FatigueChain:
    """A finite fatigue representation as a Markov chain driven by work/rest rounds.

    state i has the fatigue value `value[i]` (fatigue units, exact decimal) and the level
    `level[i]` that the robot reads; `work[i]` / `rest[i]` is the distribution of the
    next state after a round of work / rest. `spells[i]` = (mode, anchor index, u) for
    the spell chain (mode 1 work, 0 rest), () for the level chain (state = level)."""

    model: str
    value: tuple[Fraction, ...]
    level: tuple[int, ...]
    work: tuple[dict[int, Fraction], ...]
    rest: tuple[dict[int, Fraction], ...]
    initial: int
    spells: tuple[tuple[int, int, int], ...] = ()
    anchor_step: Fraction = Fraction(0)
    caps: tuple[tuple[int, ...], tuple[int, ...]] = ((), ())  # U(rest, z), U(work, z)
    curves: tuple[tuple[Fraction, ...], tuple[Fraction, ...]] = ((), ())  # d(u), g(u)

    @property
    def n(self) -> int:
        return len(self.value)

    def dense(self, mode: str) -> np.ndarray:
        m = np.zeros((self.n, self.n))
        for i, row in enumerate(self.work if mode == "work" else self.rest):
            for j, pr in row.items():
                m[i, j] = float(pr)
        return m


def level_chain(params: Params) -> FatigueChain:
    """The level chain as a FatigueChain (state = level)."""
    f = params.fatigue
    t = level_tables(params)
    unit = Fraction(repr(f.F_max)) / f.levels
    return FatigueChain(
        "levels",
        tuple(unit * l for l in range(f.levels + 1)),
        tuple(range(f.levels + 1)),
        t["work"],
        t["rest"],
        f.initial_level,
    )


def spell_caps(f: Fatigue, anchors: Sequence[float]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """U(mode, anchor): the first u where the curve is within f.saturation of its limit
    (at least 1, so that every spell has the states u = 0 (start) .. U)."""
    ceiling = 1.0 - _s(-f.k_work * f.t_half)
    rest, work = [], []
    for a in anchors:
        u = 0
        while a * math.exp(-f.k_rest * u) > f.saturation:
            u += 1
        rest.append(max(1, u))
        lim = a + (f.F_max - a) * ceiling
        u = 0
        while lim - work_curve(f, a, u) > f.saturation:
            u += 1
        work.append(max(1, u))
    return tuple(rest), tuple(work)


def spell_chain(params: Params) -> FatigueChain:
    """The spell representation (module docstring): states (mode, anchor, u)."""
    f = params.fatigue
    den = params.numerics.probability_denominator
    fmax = Fraction(repr(f.F_max))
    n_anchor = f.levels * f.anchors_per_level + 1
    step = fmax / (n_anchor - 1)
    anchors = [step * z for z in range(n_anchor)]
    caps = spell_caps(f, [float(a) for a in anchors])
    top = max(max(caps[0]), max(caps[1]))
    # curve shapes on 1/den: d(u) = exp(-k_r u), g(u) = S(k_w (u - t_half)) - S(-k_w t_half)
    d = tuple(quantise_prob(math.exp(-f.k_rest * u), den) for u in range(top + 1))
    g = tuple(quantise_prob(work_curve(f, 0.0, u) / f.F_max, den) for u in range(top + 1))
    states: list[tuple[int, int, int]] = []
    index: dict[tuple[int, int, int], int] = {}
    for m in (0, 1):
        for z in range(n_anchor):
            for u in range(caps[m][z] + 1):
                index[(m, z, u)] = len(states)
                states.append((m, z, u))

    def value(m: int, z: int, u: int) -> Fraction:
        a = anchors[z]
        return a + (fmax - a) * g[u] if m else a * d[u]

    def switch(m: int, z: int, u: int) -> dict[int, Fraction]:
        """Start a spell of mode 1-m from the current value: split the anchor, u = 1."""
        v = value(m, z, u)
        lo = min(int(v / step), n_anchor - 1)
        hi = min(lo + 1, n_anchor - 1)
        w = split_between(float((v - anchors[lo]) / step), 0.0, 1.0, den) if hi > lo else 0
        out: dict[int, Fraction] = {}
        for zz, pr in ((lo, 1 - Fraction(w)), (hi, Fraction(w))):
            if pr:
                key = index[(1 - m, zz, min(1, caps[1 - m][zz]))]
                out[key] = out.get(key, Fraction(0)) + pr
        return out

    work_rows, rest_rows = [], []
    for m, z, u in states:
        stay = {index[(m, z, min(u + 1, caps[m][z]))]: Fraction(1)}
        work_rows.append(stay if m == 1 else switch(m, z, u))
        rest_rows.append(stay if m == 0 else switch(m, z, u))
    vals = tuple(value(*s) for s in states)
    z0 = f.initial_level * f.anchors_per_level
    return FatigueChain(
        "spells",
        vals,
        tuple(level_of(f, v) for v in vals),
        tuple(work_rows),
        tuple(rest_rows),
        index[(0, z0, 0)],
        tuple(states),
        step,
        caps,
        (d, g),
    )


def fatigue_chain(params: Params) -> FatigueChain:
    """The representation selected by fatigue.model."""
    return spell_chain(params) if params.fatigue.model == "spells" else level_chain(params)
