"""Fatigue: the paper's work/rest curves (eqs. 8-10) and the discretised level tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from generator.model import fatigue as fat


def S(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def test_paper_work_formula_by_hand(params):
    f = params.fatigue
    assert (f.F_max, f.k_work, f.t_half) == (10.0, 0.15, 20.0)
    # F_work(t) = [S(k(t-t0-t_half)) - S(-k t_half)] (F_max - F(t0)) + F(t0)
    # t - t0 = 10, F(t0) = 2: [S(-1.5) - S(-3)] * 8 + 2
    hand1 = (1 / (1 + math.exp(1.5)) - 1 / (1 + math.exp(3.0))) * (10.0 - 2.0) + 2.0
    assert hand1 == pytest.approx(3.0799972, abs=1e-6)
    assert fat.work_curve(f, 2.0, 10.0) == pytest.approx(hand1, abs=1e-12)
    # t - t0 = t_half = 20, F(t0) = 0: S(0) - S(-3) = 0.5 - 0.0474259 of F_max
    hand2 = (0.5 - 1 / (1 + math.exp(3.0))) * 10.0
    assert hand2 == pytest.approx(4.5257413, abs=1e-6)
    assert fat.work_curve(f, 0.0, 20.0) == pytest.approx(hand2, abs=1e-12)


def test_paper_rest_formula_by_hand(params):
    f = params.fatigue
    # F_rest(t) = F(t0) exp(-k_rest (t - t0)): 5 * exp(-0.3)
    assert fat.rest_curve(f, 5.0, 3.0) == pytest.approx(5.0 * math.exp(-0.1 * 3), abs=1e-12)
    assert fat.rest_curve(f, 5.0, 3.0) == pytest.approx(3.7040911, abs=1e-6)


@pytest.mark.parametrize("f0", [0.0, 1.3, 5.0, 9.9])
def test_curves_start_at_the_anchor(params, f0):
    f = params.fatigue
    assert fat.work_curve(f, f0, 0) == f0
    assert fat.rest_curve(f, f0, 0) == f0


@pytest.mark.parametrize("f0", [0.0, 3.0, 8.0])
def test_work_increases_and_rest_decreases(params, f0):
    f = params.fatigue
    us = np.arange(0, 80)
    w = np.array([fat.work_curve(f, f0, u) for u in us])
    r = np.array([fat.rest_curve(f, f0 + 1.0, u) for u in us])
    assert np.all(np.diff(w) > 0)
    assert np.all(np.diff(r) < 0)
    assert w[-1] < f.F_max and r[-1] > 0
    # the rested work curve tends to its ceiling F_max (1 - S(-k t_half))
    assert fat.work_ceiling(f) == pytest.approx(10.0 * (1 - S(-3.0)), abs=1e-12)
    assert fat.work_curve(f, 0.0, 1000.0) == pytest.approx(fat.work_ceiling(f), abs=1e-9)


PATTERNS = [
    [True] * 30 + [False] * 10 + [True] * 5 + [False] * 3,
    [True, False] * 12,
    [False] * 3 + [True] * 25 + [False] * 40 + [True] * 2,
]


@pytest.mark.parametrize("pattern", PATTERNS)
def test_continuous_curve_is_continuous_at_switches(params, pattern):
    f = params.fatigue
    out = fat.continuous_curve(f, pattern)
    assert len(out) == len(pattern) + 1 and out[0] == 0.0
    # the largest change one round can make on either curve
    max_work_step = f.F_max * (S(f.k_work / 2) - S(-f.k_work / 2))
    switches = 0
    for i, work in enumerate(pattern):
        before, after = out[i], out[i + 1]
        if work:
            assert after >= before
        else:
            assert after <= before
        if i == 0 or pattern[i - 1] != work:
            switches += 1
            # a new spell is anchored at the value just before the switch ...
            first = fat.work_curve(f, before, 1) if work else fat.rest_curve(f, before, 1)
            assert after == pytest.approx(first, abs=1e-12)
            # ... so the jump is one round's increment of the new curve, not a reset
            bound = (first - before) if work else (before - first)
            assert abs(after - before) <= bound + 1e-12
            assert abs(after - before) <= max(max_work_step, before * (1 - math.exp(-f.k_rest))) + 1e-12
    assert switches == sum(1 for i in range(len(pattern)) if i == 0 or pattern[i] != pattern[i - 1])


def test_continuous_curve_pure_work_is_the_rested_work_curve(params):
    f = params.fatigue
    out = fat.continuous_curve(f, [True] * 40)
    np.testing.assert_allclose(out, [fat.work_curve(f, 0.0, u) for u in range(41)], atol=1e-12)


def test_equivalent_time_inverts_the_rested_curve(params):
    f = params.fatigue
    for u in (0.5, 3.0, 20.0, 55.0):
        assert fat.equivalent_time(f, fat.work_curve(f, 0.0, u)) == pytest.approx(u, abs=1e-9)
    assert fat.equivalent_time(f, 0.0) == 0.0
    assert math.isinf(fat.equivalent_time(f, fat.work_ceiling(f) + 1e-9))
    # one round of work from rest is exactly the curve's first step
    hand = (S(0.15 * (1 - 20)) - S(-0.15 * 20)) * 10.0
    assert fat.work_step(f, 0.0) == pytest.approx(hand, abs=1e-12)
    assert hand == pytest.approx(0.0725544, abs=1e-6)


def test_level_tables_are_monotone_and_mean_preserving(params):
    f = params.fatigue
    den = params.numerics.rounding_denominator
    tabs = fat.level_tables(params)
    assert len(tabs["work"]) == len(tabs["rest"]) == f.levels + 1
    per_level = f.levels / f.F_max
    for mode, step in (("work", fat.work_step), ("rest", fat.rest_step)):
        for l, row in enumerate(tabs[mode]):
            assert sum(row.values()) == 1
            keys = sorted(row)
            assert keys[0] >= 0 and keys[-1] <= f.levels and keys[-1] - keys[0] <= 1
            exp_next = fat.expected_level(row)
            if mode == "work":
                assert exp_next >= l
            else:
                assert exp_next <= l
            target = step(f, fat.level_value(f, l)) * per_level
            assert exp_next == pytest.approx(target, abs=1.0 / den), (mode, l)
    # rest from level 0 stays at 0; level 1 rests to exp(-0.1) = 0.905 (split 0.095/0.905)
    assert tabs["rest"][0] == {0: 1}
    assert float(tabs["rest"][1][1]) == pytest.approx(math.exp(-0.1), abs=1.0 / den)


# --- the spell representation (fatigue.model = "spells") -------------------------------


def _expected_path(chain: fat.FatigueChain, pattern: list[bool]) -> np.ndarray:
    """E[F] along a fixed work/rest pattern, by pushing the chain's distribution."""
    v = np.array([float(x) for x in chain.value])
    W, R = chain.dense("work"), chain.dense("rest")
    d = np.zeros(chain.n)
    d[chain.initial] = 1.0
    out = [d @ v]
    for work in pattern:
        d = d @ (W if work else R)
        out.append(d @ v)
    return np.array(out)


SPELL_PATTERNS = PATTERNS + [[True, False] * 50, [True, True, False] * 33, ([True] * 5 + [False] * 5) * 10]


@pytest.mark.parametrize("apl", [1, 2])
@pytest.mark.parametrize("pattern", SPELL_PATTERNS)
def test_spells_follow_the_paper_curves_in_expectation(params, pattern, apl):
    """Both curves are affine in F(t0) and the switch split preserves the mean, so for a
    fixed pattern E[F] is the continuous curve, up to the 1e-6 quantisation of curve values
    and split weights (per switch) -- no spell here reaches the saturation cap."""
    p = params.replace("fatigue.model", "spells").replace("fatigue.anchors_per_level", apl)
    chain = fat.spell_chain(p)
    cont = fat.continuous_curve(p.fatigue, pattern)
    assert np.abs(_expected_path(chain, pattern) - cont).max() < 1e-4


def test_spells_saturation_cap_bounds_the_error(params):
    p = params.replace("fatigue.model", "spells")
    f = p.fatigue
    chain = fat.spell_chain(p)
    pattern = [True] * 100 + [False] * 100
    err = np.abs(_expected_path(chain, pattern) - fat.continuous_curve(f, pattern))
    assert err.max() <= f.saturation + 1e-4
    # by hand: the rested work spell stops counting at the first u with
    # 10 (1 - S(-3)) - 10 (S(0.15 (u - 20)) - S(-3)) <= 0.01, i.e. S(0.15 (u-20)) >= 0.999
    u = next(u for u in range(200) if S(0.15 * (u - 20)) >= 0.999)
    assert chain.caps[1][0] == u == 67


def test_the_level_chain_overestimates_intermittent_work(params):
    """The documented error of the old representation: work 2 / rest 1 for 99 rounds ends
    at 1.26 on the paper's curve (spells: the same), 5.20 on the level chain."""
    pattern = [True, True, False] * 33
    cont = fat.continuous_curve(params.fatigue, pattern)
    levels = _expected_path(fat.level_chain(params), pattern)
    assert cont[-1] == pytest.approx(1.2596, abs=1e-3)
    assert levels[-1] - cont[-1] > 3.5


def test_spell_chain_rows_and_levels(params):
    p = params.replace("fatigue.model", "spells")
    f = p.fatigue
    chain = fat.spell_chain(p)
    for rows in (chain.work, chain.rest):
        for row in rows:
            assert sum(row.values()) == 1 and all(v > 0 for v in row.values())
    for (m, z, u), v, lv in zip(chain.spells, chain.value, chain.level):
        assert 0 <= v <= f.F_max
        a = float(chain.anchor_step * z)
        curve = fat.work_curve(f, a, u) if m else fat.rest_curve(f, a, u)
        assert float(v) == pytest.approx(curve, abs=2e-5)
        assert lv == math.floor(float(v) + 0.5)  # unit = 1: nearest level
    # a switch starts the new spell at u = 1 from the current value (split between anchors)
    i = chain.spells.index((1, 0, 30))  # 30 rounds of work from rest
    row = chain.rest[i]
    assert {chain.spells[j][0] for j in row} == {0} and {chain.spells[j][2] for j in row} == {1}
    mean_anchor = sum(float(chain.anchor_step * chain.spells[j][1]) * float(w) for j, w in row.items())
    assert mean_anchor == pytest.approx(fat.work_curve(f, 0.0, 30), abs=1e-5)


def test_level_of_rounds_half_up(params):
    f = params.fatigue
    assert [fat.level_of(f, x) for x in (0, 0.49, 0.5, 2.5, 9.6, 10)] == [0, 0, 1, 3, 10, 10]
    assert list(fat.levels_of(f, np.array([0, 0.49, 0.5, 2.5, 9.6, 10.0]))) == [0, 0, 1, 3, 10, 10]
