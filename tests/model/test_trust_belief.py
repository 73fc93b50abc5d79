"""Trust dynamics, human check probability, quantisation and the robot's belief."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from generator.model import belief
from generator.model import trust
from generator.model.human import check_table
from generator.model.params import SCENARIO_KINDS, TASKS
from generator.model.quantise import fmt, quantise_prob, quantise_row


# ---------------------------------------------------------------- trust matrices


def test_nrm_quit_row_4_by_hand(params):
    s = params.trust.scenarios["nrm_quit"]
    assert (s.alpha, s.beta, s.sigma) == (0.647246, 1.228636, 1.107577)
    mean = 0.647246 * 4 + 1.228636
    w = [math.exp(-((k - mean) ** 2) / (2 * 1.107577**2)) for k in range(1, 8)]
    hand = [v / sum(w) for v in w]
    # spot value worked out on paper: the mode is at h' = 4 (mean 3.818)
    assert max(range(7), key=lambda i: hand[i]) == 3
    assert hand[3] == pytest.approx(0.355796, abs=1e-6)
    row_float = trust.transition_matrix_float(s)[3]
    np.testing.assert_allclose(row_float, hand, rtol=0, atol=1e-12)
    row_exact = trust.transition_matrix(s, params.numerics.probability_denominator)[3]
    assert all(isinstance(v, Fraction) for v in row_exact)
    assert sum(row_exact) == 1
    np.testing.assert_allclose([float(v) for v in row_exact], hand, rtol=0, atol=1e-6)


def test_every_quantised_matrix_is_stochastic_and_close(params):
    den = params.numerics.probability_denominator
    mats = trust.all_matrices(params)
    assert sorted(mats) == sorted(f"{t}_{k}" for t in TASKS for k in SCENARIO_KINDS)
    for name, m in mats.items():
        s = params.trust.scenarios[name]
        ref = trust.transition_matrix_float(s)
        assert len(m) == 7
        for h, row in enumerate(m):
            assert sum(row) == 1, (name, h)
            assert all(v >= 0 and (v * den).denominator == 1 for v in row)
            np.testing.assert_allclose([float(v) for v in row], ref[h], rtol=0, atol=1.0 / den)


def test_gaussian_row_far_outside_the_scale_is_a_point_mass():
    # mean 50: all mass on 7 (no overflow / nan from the stabilised exponent)
    row = trust.gaussian_row(50.0, 0.7)
    np.testing.assert_allclose(row, [0, 0, 0, 0, 0, 0, 1], atol=1e-12)
    row = trust.gaussian_row(-50.0, 0.7)
    np.testing.assert_allclose(row, [1, 0, 0, 0, 0, 0, 0], atol=1e-12)


# ---------------------------------------------------------------- quantisation


def test_quantise_row_largest_remainder_by_hand():
    # 1/3 each at denominator 10: floors 3,3,3, one unit missing, ties go to the lowest index
    assert quantise_row([1 / 3, 1 / 3, 1 / 3], 10) == (Fraction(4, 10), Fraction(3, 10), Fraction(3, 10))
    # remainders .45, .35, .2 (x10: 1.45, 2.35, 6.2): floors 1,2,6 = 9, the unit goes to .45
    assert quantise_row([0.145, 0.235, 0.62], 10) == (Fraction(2, 10), Fraction(2, 10), Fraction(6, 10))
    with pytest.raises(ValueError):
        quantise_row([0.5, -0.5], 10)


def test_quantise_prob_and_fmt():
    assert quantise_prob(0.2994328, 1000000) == Fraction(299433, 1000000)
    assert quantise_prob(1.2, 100) == 1 and quantise_prob(-0.1, 100) == 0
    assert fmt(Fraction(299433, 1000000)) == "0.299433"
    assert fmt(Fraction(1, 3)) == "1/3"
    assert fmt(Fraction(20)) == "20"


# ---------------------------------------------------------------- human


def test_check_probability_worked_example_by_hand(params):
    # S(3.65 - 0.9 h) for cpx, S(2.65 - 0.9 h) for nrm
    tab = check_table(params)
    for h in range(1, 8):
        assert float(tab["cpx"][h - 1]) == pytest.approx(1 / (1 + math.exp(-(3.65 - 0.9 * h))), abs=1e-6)
        assert float(tab["nrm"][h - 1]) == pytest.approx(1 / (1 + math.exp(-(2.65 - 0.9 * h))), abs=1e-6)
    assert float(tab["cpx"][4]) == pytest.approx(0.30, abs=0.005)  # paper Sec. 5.2, h=5
    assert float(tab["cpx"][0]) == pytest.approx(0.94, abs=0.005)  # h=1


# ---------------------------------------------------------------- Bayes filter

TOY_T = np.array([[0.9, 0.1], [0.3, 0.7]])
TOY_Q = np.array([0.8, 0.2])


@pytest.mark.parametrize(
    "kind, expected",
    [
        # post ~ [0.5*0.8, 0.5*0.2] = [0.8, 0.2]; b' = [0.8*0.9+0.2*0.3, 0.8*0.1+0.2*0.7]
        ("check_success", [0.78, 0.22]),
        ("check_failure", [0.78, 0.22]),
        # likelihood 1-q = [0.2, 0.8]: post [0.2, 0.8]; b' = [0.18+0.24, 0.02+0.56]
        ("unchecked", [0.42, 0.58]),
        # a quit carries no information about trust: post = prior; b' = [0.45+0.15, 0.05+0.35]
        ("quit", [0.6, 0.4]),
    ],
)
def test_bayes_update_two_level_toy(kind, expected):
    out = belief.bayes_update(np.array([0.5, 0.5]), TOY_Q, kind, TOY_T)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


def test_bayes_update_batch_equals_single():
    batch = np.array([[0.5, 0.5], [0.25, 0.75]])
    out = belief.bayes_update(batch, TOY_Q, "check_success", TOY_T)
    # second row: post ~ [0.2, 0.15] = [4/7, 3/7]; b' = [4/7*0.9+3/7*0.3, 4/7*0.1+3/7*0.7]
    np.testing.assert_allclose(out[0], [0.78, 0.22], atol=1e-12)
    np.testing.assert_allclose(out[1], [(3.6 + 0.9) / 7, (0.4 + 2.1) / 7], atol=1e-12)
    with pytest.raises(ValueError):
        belief.likelihood(TOY_Q, "nonsense")


@pytest.mark.parametrize("m", np.round(np.arange(1.5, 6.51, 0.25), 2))
def test_canonical_belief_has_the_requested_mean(params, m):
    b = np.array(belief.canonical_belief(float(m), params.estimator.belief_sd))
    assert b.shape == (7,) and np.all(b >= 0)
    assert b.sum() == pytest.approx(1.0, abs=1e-12)
    assert float(b @ np.arange(1, 8)) == pytest.approx(m, abs=1e-9)


def test_canonical_belief_ends_are_point_masses(params):
    sd = params.estimator.belief_sd
    assert belief.canonical_belief(1.0, sd) == (1.0, 0, 0, 0, 0, 0, 0)
    assert belief.canonical_belief(7.0, sd) == (0, 0, 0, 0, 0, 0, 1.0)


def test_canonical_belief_at_the_centre_is_symmetric(params):
    # mean 4 needs no shift: the discretised N(4, sd^2), symmetric around 4
    b = np.array(belief.canonical_belief(4.0, 1.0))
    w = np.exp(-((np.arange(1, 8) - 4.0) ** 2) / 2.0)
    np.testing.assert_allclose(b, w / w.sum(), atol=1e-9)


def test_project_by_hand(tables_high):
    grid = tables_high.grid
    np.testing.assert_array_equal(grid, [1, 2, 3, 4, 5, 6, 7])  # resolution 1
    assert belief.project(3.0, grid, 1000) == {2: Fraction(1)}
    assert belief.project(3.25, grid, 1000) == {2: Fraction(3, 4), 3: Fraction(1, 4)}
    assert belief.project(0.2, grid, 1000) == {0: Fraction(1)}  # clipped to the grid
    assert belief.project(7.0, grid, 1000) == {6: Fraction(1)}
    assert belief.nearest_index(4.4, grid) == 3


def test_initial_estimate_is_the_mean_of_b0(tables_high):
    # b0 is symmetric around 4, so its mean is 4 -> grid index 3
    b0 = np.array(tables_high.b0, dtype=float)
    assert sum(tables_high.b0) == 1
    assert float(b0 @ np.arange(1, 8)) == pytest.approx(4.0, abs=1e-12)
    assert tables_high.initial_estimate == 3


@pytest.mark.parametrize("robot", ["high", "low"])
def test_estimator_rows_are_mean_preserving(params, robot, request):
    tables = request.getfixturevalue(f"tables_{robot}")
    den = params.numerics.rounding_denominator
    sd = params.estimator.belief_sd
    grid = tables.grid
    levels = np.arange(1, 8, dtype=float)
    checked = 0
    for task in TASKS:
        q = np.array([float(v) for v in tables.check_true[task]])
        for kind in SCENARIO_KINDS:
            T = np.array([[float(v) for v in row] for row in tables.trust[f"{task}_{kind}"]])
            lik = {"check_success": q, "check_failure": q, "unchecked": 1 - q, "quit": np.ones(7)}[kind]
            rows = tables.estimator[(task, kind)]
            assert len(rows) == len(grid)
            for e, row in enumerate(rows):
                assert sum(row.values()) == 1
                keys = sorted(row)
                assert len(keys) <= 2 and keys[-1] - keys[0] <= 1
                b = np.array(belief.canonical_belief(float(grid[e]), sd))
                post = b * lik / (b * lik).sum()
                mu = float((post @ T) @ levels)
                got = sum(float(grid[k]) * float(v) for k, v in row.items())
                assert got == pytest.approx(mu, abs=6.0 / den), (task, kind, e)
                checked += 1
    assert checked == 2 * 4 * 7
