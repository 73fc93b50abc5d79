"""Statistical model checking of the game (issue 26): the bounds, the sequential test's error
rates, and the requirements' formulas read on the game's paths."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binom

from generator.engines.game_query import game_query
from generator.engines.smc_stats import FAIL, PASS, PROBABILITY, REWARD, UNDECIDED, cp_lower, cp_upper, decide
from generator.errors import GameUnsupported, ParameterError
from generator.tolerances import SMC_ALPHA, SMC_BETA, SMC_LOOKS


def test_clopper_pearson_bounds_in_closed_form():
    # k = 0: P(0 successes) = (1 - p)^n = level at the upper bound; k = n: p^n = level
    n, level = 1000, 0.002
    assert cp_upper(0, n, level) == pytest.approx(1 - level ** (1 / n), rel=1e-9)
    assert cp_lower(n, n, level) == pytest.approx(level ** (1 / n), rel=1e-9)
    # and a middle value: the bound is where the binomial tail equals the level
    k = 300
    lo, hi = cp_lower(k, n, level), cp_upper(k, n, level)
    assert binom.sf(k - 1, n, lo) == pytest.approx(level, rel=1e-6)
    assert binom.cdf(k, n, hi) == pytest.approx(level, rel=1e-6)


def _bernoulli(p: float, seed: int):
    def draw(i: int, n: int) -> np.ndarray:
        return np.random.default_rng([seed, i]).random(n) < p

    return draw


def _uniform(lo: float, hi: float, seed: int):
    def draw(i: int, n: int) -> np.ndarray:
        return np.random.default_rng([seed, i]).uniform(lo, hi, n)

    return draw


@pytest.mark.parametrize("op", [">=", "<="])
def test_error_rates_on_the_bound_stay_within_alpha_and_beta(op):
    """The hardest case for each error: the true value exactly on the bound. P >= 0.3 with
    p = 0.3 holds, so any FAIL is an alpha error; P <= 0.3 with p = 0.3 holds too. Over 600
    seeds the FAIL count must stay within the binomial 99.9 % quantile of rate alpha (a plain
    one-look interval checked at all six looks would exceed it)."""
    runs = 600
    fails = sum(decide(_bernoulli(0.3, s), PROBABILITY, op, 0.3, 0, 1).status == FAIL for s in range(runs))
    assert fails <= binom.ppf(0.999, runs, SMC_ALPHA)


def test_beta_error_rate_just_past_the_bound():
    """E[U(0, 1)] = 0.5 < 0.5 + 1e-4: the requirement mean >= 0.5001 fails, so a PASS is a
    beta error; the rate stays within the binomial quantile of beta."""
    runs = 300
    passes = sum(decide(_uniform(0, 1, s), REWARD, ">=", 0.5001, 0, 1).status == PASS for s in range(runs))
    assert passes <= binom.ppf(0.999, runs, SMC_BETA)


def test_the_at_bound_count_is_sensitive_to_the_level():
    """The same at-bound experiment at a per-look level of 0.2 (what a 60 %-confidence
    interval checked at every look amounts to): the FAIL count rises far above the alpha
    quantile, so the test above can fail."""
    runs = 300
    fails = sum(
        decide(_bernoulli(0.3, s), PROBABILITY, ">=", 0.3, 0, 1, alpha=0.2 * len(SMC_LOOKS)).status == FAIL
        for s in range(runs)
    )
    assert fails > binom.ppf(0.999, runs, SMC_ALPHA)


def test_far_bounds_decide_at_the_first_look():
    d = decide(_uniform(2, 4, 1), REWARD, "<=", 5, 0, 10)  # mean 3, range [0, 10]
    assert (d.status, d.paths, d.looks) == (PASS, SMC_LOOKS[0], 1)
    assert d.bounds.lower <= 3 <= d.bounds.upper
    d = decide(_bernoulli(0.9, 2), PROBABILITY, "<", 0.5, 0, 1)
    assert (d.status, d.paths) == (FAIL, SMC_LOOKS[0])


def test_undecided_after_the_last_look():
    d = decide(_bernoulli(0.3, 3), PROBABILITY, ">=", 0.3, 0, 1)
    assert d.status in (UNDECIDED, PASS, FAIL)
    assert d.status != UNDECIDED or d.paths == SMC_LOOKS[-1]
    with pytest.raises(ParameterError):
        decide(_bernoulli(0.3, 3), PROBABILITY, "=", 0.3, 0, 1)


def test_requirements_read_on_the_game(tables_high):
    q = game_query('R{"c_rate"}>=0.9 [ F "end" ]', tables_high)
    assert (q.kind, q.metric, q.op, q.bound, q.lo, q.hi) == ("reward", "accuracy", ">=", 0.9, 0, 1)
    q = game_query('R{"fatigue"}<=5 [ F "end" ]', tables_high)
    assert (q.metric, q.lo, q.hi) == ("fatigue_mean", 0, tables_high.params.fatigue.levels)
    q = game_query('P>=0.8 [ F ("end" & (trust>=4 | fa<2)) ]', tables_high)
    assert q.kind == "probability"


@pytest.mark.parametrize(
    "text, why",
    [
        ("P>=0.5 [ G trust>=2 ]", "final state only"),
        ("P>=0.5 [ F trust>=6 ]", "not conjoined"),
        ('P>=0.5 [ F<=10 "end" ]', "final state only"),
        ('R{"nope"}<=3 [ F "end" ]', "no counterpart"),
        ('P>=0.5 [ F "end" & est>=2 ]', "'est'"),
        ('P>=0.5 [ F "end" & "high" ]', "label 'high'"),
        ('R{"time"}=? [ F "end" ]', "bounded"),
        ('P>=0.5 [ F "end" & ', "does not parse"),
    ],
)
def test_what_the_game_cannot_read_is_unsupported_with_the_reason(tables_high, text, why):
    with pytest.raises(GameUnsupported, match=why):
        game_query(text, tables_high)
