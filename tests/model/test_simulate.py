"""The Monte Carlo simulator: reproducibility, deterministic corner cases, and agreement
of ("finite", "levels") with an exact forward propagation of the same finite game."""

from __future__ import annotations

import numpy as np
import pytest

from generator.errors import ParameterError
from generator.model.game import build_tables
from generator.model.simulate import METRICS, _nearest, _sample_by, _sample_rows, simulate
from generator.model.strategies import multi_round, no_trust, single_round


@pytest.fixture(scope="module")
def small(params):
    return build_tables(params.replace("game.rounds", 3), "high")


@pytest.mark.parametrize("belief, fatigue", [("finite", "levels"), ("exact", "continuous")])
def test_same_seed_same_numbers(small, belief, fatigue):
    table = multi_round(small, 0.5)
    a = simulate(small, table, task_mix=0.5, paths=300, seed=11, belief=belief, fatigue=fatigue)
    b = simulate(small, table, task_mix=0.5, paths=300, seed=11, belief=belief, fatigue=fatigue)
    assert a.to_json() == b.to_json()
    c = simulate(small, table, task_mix=0.5, paths=300, seed=12, belief=belief, fatigue=fatigue)
    assert c.estimates["efficiency"].mean != a.estimates["efficiency"].mean
    assert set(a.estimates) == set(METRICS)


def _always_quit(params, rounds=None):
    tables = build_tables(params if rounds is None else params.replace("game.rounds", rounds), "high")
    res = simulate(tables, no_trust(tables), task_mix=0.0, paths=200, seed=3)
    return tables, res


def test_always_quit_counts_are_exact(params):
    """p = 0: every task is complex, no-trust quits it, the human re-executes every round."""
    tables, res = _always_quit(params)
    N = params.rounds
    e = res.estimates
    assert e["rexec"].mean == N and e["rexec"].half_width == 0
    assert e["checks"].mean == 0 and e["checks"].half_width == 0
    assert e["errors"].mean == 0
    assert e["accuracy"].mean == pytest.approx(1.0, abs=1e-12)


def test_always_quit_accuracy_is_exactly_one(params):
    _, res = _always_quit(params)
    assert res.estimates["accuracy"].mean == 1.0


def test_always_quit_efficiency_by_hand(params):
    """One round, p=0, no-trust: a re-execution of a complex task by a rested human,
    reward 16 exactly (fatigue starts at level 0)."""
    _, res = _always_quit(params, rounds=1)
    assert res.estimates["efficiency"].mean == 16.0
    assert res.estimates["efficiency"].half_width == 0.0


@pytest.mark.parametrize("model, mix", [("single-round", 0.5), ("multi-round", 0.3)])
def test_finite_levels_ci_covers_forward_propagation(small, forward, model, mix):
    table = single_round(small) if model == "single-round" else multi_round(small, mix)
    ref = forward(small, table, mix, exact=False)
    assert ref["mass"] == pytest.approx(1.0, abs=1e-12)
    res = simulate(small, table, task_mix=mix, paths=20000, seed=5, confidence=0.999)
    pairs = {
        "efficiency": "time",
        "accuracy": "c_rate",
        "trust_end": "trust_end",
        "trust_mean": "trust_mean",
        "fatigue_end": "fatigue_end",
        "fatigue_mean": "fatigue_mean",
        "checks": "checks",
        "rexec": "rexec",
        "errors": "errors",
    }
    for metric, key in pairs.items():
        est = res.estimates[metric]
        assert est.confidence == 0.999
        if est.half_width == 0:
            # every path gave the same value (a rare event never happened), so the normal
            # CI is degenerate; the rule of three bounds the rare event's rate by 3/paths
            assert abs(est.mean - ref[key]) <= 3 / res.paths, (metric, est, ref[key])
        else:
            assert est.covers(ref[key], slack=1e-9), (metric, est, ref[key])
    # the CI is informative: efficiency is known to well under one reward unit
    assert res.estimates["efficiency"].half_width < 0.5


def test_trust_end_distribution_matches_propagation(small, forward):
    table = multi_round(small, 0.5)
    ref = forward(small, table, 0.5, exact=False)
    res = simulate(small, table, task_mix=0.5, paths=20000, seed=9)
    assert sum(res.trust_end_distribution) == pytest.approx(1.0, abs=1e-12)
    for got, want in zip(res.trust_end_distribution, ref["trust_end_dist"]):
        # binomial standard error at 20000 paths is <= 0.0036; allow 5 of them
        assert got == pytest.approx(want, abs=0.018)


def test_bad_arguments(small):
    table = no_trust(small)
    with pytest.raises(ParameterError, match="belief"):
        simulate(small, table, task_mix=0.5, paths=10, belief="perfect")
    with pytest.raises(ParameterError, match="fatigue"):
        simulate(small, table, task_mix=0.5, paths=10, fatigue="none")
    with pytest.raises(ParameterError, match="task mix"):
        simulate(small, table, task_mix=1.5, paths=10)
    with pytest.raises(ParameterError, match="paths"):
        simulate(small, table, task_mix=0.5, paths=1)


def test_always_quit_continuous_fatigue_follows_the_work_curve(params):
    """p = 0 and no-trust: the human works every round, so with fatigue="continuous"
    every path follows F_r = work_curve(0, r) and the estimates are deterministic:
    efficiency = sum_r 16 (1 - lambda F_r), fatigue in units of F_max/levels."""
    from generator.model.fatigue import work_curve

    tables = build_tables(params.replace("game.rounds", 30), "high")
    f = params.fatigue
    res = simulate(tables, no_trust(tables), task_mix=0.0, paths=50, seed=4, belief="exact", fatigue="continuous")
    F = [work_curve(f, 0.0, r) for r in range(31)]
    unit = f.F_max / f.levels
    e = res.estimates
    assert e["efficiency"].mean == pytest.approx(sum(16 * (1 - f.lam * F[r]) for r in range(30)), abs=1e-9)
    assert e["fatigue_end"].mean == pytest.approx(F[30] / unit, abs=1e-12)
    assert e["fatigue_mean"].mean == pytest.approx(sum(F[:30]) / unit / 30, abs=1e-12)
    assert e["efficiency"].half_width == pytest.approx(0.0, abs=1e-9)


def test_split_read_draws_the_two_neighbours_with_mean_preserving_weights(params):
    """One round, all tasks normal, initial belief with mean 3.7 (off the r = 1 grid), and a
    strategy that executes only at estimate 4. "exact" reads the nearest estimate (4):
    the robot always executes. "exact-split" reads 4 with probability 0.7 and 3 with 0.3
    (E[read] = 3.7), so P(quit) = 0.3 by hand: expected re-executions 0.3."""
    import numpy as np

    from generator.model.strategies import StrategyTable

    p = params.replace("game.rounds", 1).replace("trust.initial_belief", [0.0, 0.0, 0.3, 0.7, 0.0, 0.0, 0.0])
    tables = build_tables(p, "high")
    num = np.zeros((2, tables.n_est, tables.n_fat), dtype=np.int64)
    num[0, 3, :] = 10  # P(exec | nrm, estimate 4) = 1
    table = StrategyTable("test", "high", None, 10, num, tables.grid)
    nearest = simulate(tables, table, task_mix=1.0, paths=20000, seed=5, belief="exact")
    split = simulate(tables, table, task_mix=1.0, paths=20000, seed=5, belief="exact-split")
    assert nearest.estimates["rexec"].mean == 0.0
    e = split.estimates["rexec"]
    # binomial standard error sqrt(0.3 * 0.7 / 20000) = 0.0032; allow 5 of them
    assert e.mean == pytest.approx(0.3, abs=0.017)
    assert e.half_width == pytest.approx(1.96 * (0.21 / 20000) ** 0.5, rel=0.05)


def test_nearest_is_the_first_argmin_of_the_distance(params):
    """The grid read of the exact filter (simulate._nearest) is argmin |grid - h_pre|,
    the lower point on a tie, also outside the grid and on its points."""
    for r in (1, 2, 4):
        grid = build_tables(params.replace("estimator.resolution", r), "high").grid
        mids = (grid[:-1] + grid[1:]) / 2
        x = np.concatenate([grid, mids, [0.0, 0.5, 7.5, 9.0], np.random.default_rng(r).uniform(0, 8, 2000)])
        expected = np.abs(grid[None, :] - x[:, None]).argmin(axis=1)
        assert np.array_equal(_nearest(grid, x), expected)


def test_grouped_draws_are_the_draws_of_one_call_per_group():
    """simulate draws a round's numbers for all groups in one call and hands them out in
    group order: that is what one call per group draws (Generator.random continues), and
    _sample_by with those numbers is _sample_rows."""
    rng = np.random.default_rng(5)
    cum = np.cumsum(rng.dirichlet(np.ones(7), size=(3, 7)), axis=2)  # 3 tables of 7 rows
    rows = rng.integers(0, 21, 500)
    sizes = (120, 0, 300, 80)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    one = a.random(sum(sizes))
    per_group = np.concatenate([b.random(k) for k in sizes])
    assert np.array_equal(one, per_group)
    ref = _sample_rows(np.random.default_rng(3), cum.reshape(-1, 7)[rows])
    ours = _sample_by(np.random.default_rng(3).random(len(rows)), cum, rows)
    assert np.array_equal(ours, ref)
