"""The belief quantised on the simplex (issue 16's estimator diagnostic): the Freudenthal
split against hand-derived cases, its mean preservation, and the reachable-set count."""

from __future__ import annotations

import numpy as np
import pytest

from generator.errors import ParameterError
from generator.model import simplex as sx
from generator.model.game import build_tables
from generator.model.simulate import simulate
from generator.model.strategies import no_trust

CORNERS = [tuple(int(i == j) for j in range(7)) for i in range(7)]


def test_denominator_one_splits_into_corners_with_the_belief_as_weights():
    """D = 1: the grid is the seven point masses; by the construction (tail sums y, all
    fractional, taken in decreasing order) vertex k is corner k with weight b_k."""
    b = np.array([0.1, 0.0, 0.2, 0.3, 0.15, 0.05, 0.2])
    got = sx.split(b, 1)
    want = {CORNERS[i]: b[i] for i in range(7) if b[i] > 0}
    assert set(got) == set(want)
    for key, w in want.items():
        assert got[key] == pytest.approx(w, abs=1e-15)


def test_a_grid_belief_is_its_own_split():
    b = np.array([0, 1, 3, 4, 1, 1, 0]) / 10
    assert sx.split(b, 10) == {(0, 1, 3, 4, 1, 1, 0): pytest.approx(1.0, abs=1e-12)}


def test_two_point_split_by_hand():
    """b = (0.25, 0.75, 0...) at D = 2: between (1, 1) and (0, 2) halves (2 * 0.25 = 0.5)."""
    got = sx.split(np.array([0.25, 0.75, 0, 0, 0, 0, 0]), 2)
    assert got == {(1, 1, 0, 0, 0, 0, 0): pytest.approx(0.5), (0, 2, 0, 0, 0, 0, 0): pytest.approx(0.5)}


@pytest.mark.parametrize("D", [1, 3, 10, 40])
def test_split_is_on_the_grid_and_preserves_the_belief(D):
    b = np.random.default_rng(5).dirichlet(np.ones(7) * 0.7, size=500)
    counts, weights = sx.vertices(b, D)
    used = counts[weights > 0]
    assert (used >= 0).all() and (used.sum(axis=1) == D).all()
    assert (weights >= -1e-15).all()
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    mean = (counts * weights[:, :, None]).sum(axis=1) / D
    np.testing.assert_allclose(mean, b, rtol=0, atol=1e-12)


def test_sampled_beliefs_average_to_the_belief():
    b = np.tile([0.004, 0.054, 0.242, 0.400, 0.242, 0.054, 0.004], (40000, 1))
    s = sx.sample(np.random.default_rng(1), b, 20)
    assert ((s * 20) % 1 == 0).all()
    # each coordinate is a draw from at most two values 1/20 apart: sd <= 0.025
    np.testing.assert_allclose(s.mean(axis=0), b[0], rtol=0, atol=5 * 0.025 / 200)


def test_reachable_by_hand():
    """Identity trust matrix and an uninformative observation: nothing moves (1 belief);
    at D = 1 a full-support row reaches all seven corners in one round."""
    eye = np.eye(7)
    ones = np.full(7, 0.5)
    start = [0, 0, 0, 1.0, 0, 0, 0]
    assert sx.reachable(start, 4, {"still": (ones, "quit", eye)}, rounds=100) == 1
    spread = np.full((7, 7), 1 / 7)
    assert sx.reachable(start, 1, {"mix": (ones, "quit", spread)}, rounds=1) == 7
    # rounds = 0 counts the split of the initial belief only
    assert sx.reachable([0.5, 0.5, 0, 0, 0, 0, 0], 1, {"mix": (ones, "quit", spread)}, rounds=0) == 2


def test_simplex_mode_needs_its_denominator(params):
    tables = build_tables(params.replace("game.rounds", 2), "high")
    table = no_trust(tables)
    with pytest.raises(ParameterError, match="simplex_denominator"):
        simulate(tables, table, task_mix=0.5, paths=10, belief="simplex")
    with pytest.raises(ParameterError, match="simplex_denominator"):
        simulate(tables, table, task_mix=0.5, paths=10, belief="exact", simplex_denominator=5)
    with pytest.raises(ParameterError, match="positive integer"):
        simulate(tables, table, task_mix=0.5, paths=10, belief="simplex", simplex_denominator=0)


def test_simplex_mode_leaves_a_robot_that_ignores_the_belief_alone(params):
    """no-trust never reads the estimate, so only the random stream differs from "exact":
    every metric within 4 combined 95 % half-widths (about 5.8 standard errors)."""
    tables = build_tables(params.replace("game.rounds", 30), "high")
    table = no_trust(tables)
    a = simulate(tables, table, task_mix=0.5, paths=3000, seed=2, belief="exact", fatigue="continuous")
    b = simulate(
        tables, table, task_mix=0.5, paths=3000, seed=2, belief="simplex", fatigue="continuous", simplex_denominator=10
    )
    for m in ("efficiency", "trust_end", "fatigue_end"):
        ea, eb = a.estimates[m], b.estimates[m]
        assert abs(ea.mean - eb.mean) <= 4 * np.hypot(ea.half_width, eb.half_width) + 1e-12, m


def test_a_belief_a_rounding_past_one_never_leaves_the_grid():
    """b_1 = 0 and a sum of 1 + 1 ulp put the tail sum y_2 above D (10.000000000000002):
    no vertex of positive weight, and no draw, may have a negative count or a count sum
    other than D."""
    b = np.array([0, 1, 2, 1, 2, 1, 3]) / 10
    assert _cum_above(b, 10)
    counts, weights = sx.vertices(b[None, :], 10)
    used = counts[weights > 0]
    assert len(used) and (used >= 0).all() and (used.sum(axis=1) == 10).all()
    draws = sx.sample(np.random.default_rng(0), np.tile(b, (2000, 1)), 10)
    np.testing.assert_array_equal(draws, np.tile(b, (2000, 1)))  # a grid belief is itself


def _cum_above(b, D):
    return (np.cumsum(b[::-1])[::-1] * D)[1] > D


def test_simplex_denominator_types(params):
    tables = build_tables(params.replace("game.rounds", 2), "high")
    table = no_trust(tables)
    with pytest.raises(ParameterError, match="positive integer"):
        simulate(tables, table, task_mix=0.5, paths=10, belief="simplex", simplex_denominator=True)
    r = simulate(tables, table, task_mix=0.5, paths=10, belief="simplex", simplex_denominator=np.int64(4))
    assert r.belief == "simplex"
