"""The three robot strategies: the paper's worked example, hand-solved single-round
optima, an independent re-implementation of the ISTSG dynamic programme, and the
reductions between the models."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from generator.errors import ParameterError
from generator.model.game import build_tables
from generator.model.params import TASKS
from generator.model.strategies import istsg, multi_round, no_trust, single_round, single_round_point, strategy

from conftest import WORK_STATES


# ---------------------------------------------------------------- paper Sec. 5.2


def test_worked_example_strategy_table(tables_high):
    """Complex task, P_succ 0.8, E_P 0.9, fatigue level 2 (paper Sec. 5.2)."""
    assert tables_high.p_success["cpx"] == Fraction(4, 5)
    assert tables_high.params.accuracy_requirement == 0.9
    sr = single_round(tables_high)
    # estimate index 4 is trust 5, index 0 is trust 1 (resolution 1)
    assert tables_high.grid[4] == 5 and tables_high.grid[0] == 1
    assert float(sr.p_exec("cpx", 4, 2)) == pytest.approx(0.71, abs=0.01)
    assert sr.p_exec("cpx", 0, 2) == 0
    assert float(tables_high.check_pred["cpx"][4]) == pytest.approx(0.30, abs=0.005)
    assert float(tables_high.check_pred["cpx"][0]) == pytest.approx(0.94, abs=0.005)


def test_worked_example_point_solver(tables_high):
    x5, q5 = single_round_point(tables_high, "cpx", 5.0, 2)
    x1, q1 = single_round_point(tables_high, "cpx", 1.0, 2)
    assert x5 == pytest.approx(0.71, abs=0.01) and q5 == pytest.approx(0.30, abs=0.005)
    assert x1 == 0.0 and q1 == pytest.approx(0.94, abs=0.005)


def test_worked_example_by_hand():
    """MODEL-NOTES derivation, redone here from the paper's numbers only."""
    q5 = 1 / (1 + math.exp(-(3.65 - 0.9 * 5)))  # 0.299
    g = q5 + (1 - q5) * 0.8  # accuracy of exec: 0.860
    xmax = (1 - 0.9) / (1 - g)  # 0.714
    assert math.floor(xmax * 100 + 1e-9) / 100 == 0.71
    r_exec = q5 * 6 * (1 - 0.03 * 2) + (1 - q5) * 20  # check is work, fatigue 2
    r_quit = 16 * (1 - 0.03 * 2)
    assert r_exec > r_quit  # so exec as much as allowed


# ---------------------------------------------------------------- single round by hand


def _hand_single_round(tables) -> np.ndarray:
    """x* per (task, est, fat), derived in exact arithmetic from the linear programme

        max_x  x*R_exec + (1-x)*R_quit   s.t.  x*g_exec + (1-x)*1 >= E_P,  x on the grid,

    g_exec = q + (1-q)*P_succ (Table 2), so the constraint is x <= (1-E_P)/(1-g_exec);
    the objective is linear, so x* is the largest feasible grid point when
    R_exec > R_quit and 0 otherwise."""
    p = tables.params
    k = round(1 / p.strategy.grid_step)
    e_p = Fraction(repr(p.accuracy_requirement))
    lam = Fraction(repr(p.fatigue.lam))
    unit = Fraction(repr(p.fatigue.F_max)) / p.fatigue.levels
    out = np.zeros((2, tables.n_est, tables.n_fat), dtype=np.int64)
    for ti, task in enumerate(TASKS):
        r0 = p.time_rewards[task]
        ps = tables.p_success[task]
        for e in range(tables.n_est):
            q = tables.check_pred[task][e]
            g = q + (1 - q) * ps
            xmax = (1 - e_p) / (1 - g) if g < 1 else Fraction(10**9)
            kmax = min(k, math.floor(xmax * k))
            for f in range(tables.n_fat):
                pen = 1 - lam * f * unit
                r_exec = q * Fraction(repr(r0.exec_check)) * pen + (1 - q) * Fraction(repr(r0.exec_quit))
                r_quit = Fraction(repr(r0.quit_rexec)) * pen
                out[ti, e, f] = kmax if r_exec > r_quit else 0
    return out


@pytest.mark.parametrize("robot", ["high", "low"])
def test_single_round_equals_hand_solution_everywhere(params, robot):
    tables = build_tables(params, robot)
    sr = single_round(tables)
    hand = _hand_single_round(tables)
    diff = np.argwhere(sr.numerators != hand)
    assert diff.size == 0, f"differs at (task, est, fat) {diff[:5].tolist()}"
    # and the table is not trivial: both 0 and interior mixed strategies occur
    assert (hand == 0).any() and ((hand > 0) & (hand < 100)).any()


def test_single_round_meets_the_accuracy_requirement(tables_high):
    sr = single_round(tables_high)
    assert sr.accuracy is not None
    assert np.all(sr.accuracy >= tables_high.params.accuracy_requirement - 1e-12)


# ---------------------------------------------------------------- ISTSG


def _reference_istsg(tables, depth: int, mix: float) -> np.ndarray:
    """Independent loop implementation of the documented ISTSG dynamic programme."""
    p = tables.params
    st = p.strategy
    k = round(1 / st.grid_step)
    xs = np.arange(k + 1) / k
    lam, unit = p.fatigue.lam, p.fatigue.F_max / p.fatigue.levels
    acc = {col: float(getattr(p.accuracy_rewards, col)) for *_, col in WORK_STATES}
    mixd = {"nrm": mix, "cpx": 1 - mix}
    V = {(t, e, f): 0.0 for t in TASKS for e in range(tables.n_est) for f in range(tables.n_fat)}
    G = dict(V)
    idx = {}
    for d in range(depth + 1):
        weight = sum(st.lambda_P**i for i in range(d + 1))
        newV, newG = {}, {}
        for task in TASKS:
            ps = float(tables.p_success[task])
            for e in range(tables.n_est):
                q = float(tables.check_pred[task][e])
                for f in range(tables.n_fat):
                    Q = np.zeros_like(xs)
                    A = np.zeros_like(xs)
                    for ws, kind, works, tcol, acol in WORK_STATES:
                        pw = {
                            "check_success": xs * q * ps,
                            "check_failure": xs * q * (1 - ps),
                            "unchecked_success": xs * (1 - q) * ps,
                            "unchecked_failure": xs * (1 - q) * (1 - ps),
                            "quit": 1 - xs,
                        }[ws]
                        base = getattr(p.time_rewards[task], tcol)
                        r = base * (1 - lam * f * unit) if works else base
                        cv = cg = 0.0
                        if d:
                            erow = tables.estimator[(task, kind)][e]
                            frow = tables.fatigue["work" if works else "rest"][f]
                            for t2 in TASKS:
                                for e2, pe in erow.items():
                                    for f2, pf in frow.items():
                                        w = mixd[t2] * float(pe) * float(pf)
                                        cv += w * V[(t2, e2, f2)]
                                        cg += w * G[(t2, e2, f2)]
                        Q += pw * (r + st.lambda_R * cv)
                        A += pw * (acc[acol] + st.lambda_P * cg)
                    feas = A >= p.accuracy_requirement * weight - 1e-12
                    if feas.any():
                        best = Q[feas].max()
                        i = int(np.flatnonzero(feas & (Q >= best - 1e-9))[0])
                    else:
                        i = int(np.flatnonzero(A >= A.max() - 1e-9)[0])
                    idx[(task, e, f)] = i
                    newV[(task, e, f)], newG[(task, e, f)] = Q[i], A[i]
        V, G = newV, newG
    out = np.zeros((2, tables.n_est, tables.n_fat), dtype=np.int64)
    for (task, e, f), i in idx.items():
        out[TASKS.index(task), e, f] = i
    return out


@pytest.mark.parametrize("depth, mix", [(1, 0.5), (2, 0.3), (3, 0.9)])
def test_istsg_matches_independent_dp(tables_high, depth, mix):
    got = istsg(tables_high, depth=depth, task_mix=mix).numerators
    ref = _reference_istsg(tables_high, depth, mix)
    diff = np.argwhere(got != ref)
    assert diff.size == 0, f"differs at (task, est, fat) {diff[:5].tolist()}"


def test_multi_round_depth_0_is_single_round(tables_high):
    sr = single_round(tables_high)
    for mix in (0.1, 0.5, 0.9):
        d0 = istsg(tables_high, depth=0, task_mix=mix)
        np.testing.assert_array_equal(d0.numerators, sr.numerators)
        assert d0.model == "single-round"
    # and the hand solution, so the reduction is not just the same call twice
    np.testing.assert_array_equal(sr.numerators, _hand_single_round(tables_high))


def test_multi_round_differs_from_single_round(tables_high):
    sr = single_round(tables_high)
    for mix in tables_high.params.design_task_mixes:
        mr = multi_round(tables_high, mix)
        assert mr.model == "multi-round" and mr.task_mix == mix
        assert int((mr.numerators != sr.numerators).sum()) > 0, mix


def test_multi_round_without_discounting_is_single_round(params):
    """lambda_R = 0 drops the future reward and lambda_P = 0 the future accuracy, so each
    stage of the DP is the single-round programme."""
    p0 = params.replace("strategy.lambda_R", 0.0).replace("strategy.lambda_P", 0.0)
    tables = build_tables(p0, "high")
    sr = single_round(tables)
    for mix in (0.1, 0.5, 0.9):
        np.testing.assert_array_equal(multi_round(tables, mix).numerators, sr.numerators)


def test_multi_round_meets_the_averaged_requirement(tables_high):
    mr = multi_round(tables_high, 0.5)
    assert mr.accuracy is not None
    assert np.all(mr.accuracy >= tables_high.params.accuracy_requirement - 1e-12)


# ---------------------------------------------------------------- no-trust and the grid


def test_no_trust_executes_normal_and_quits_complex(tables_high):
    nt = no_trust(tables_high)
    ti_n, ti_c = TASKS.index("nrm"), TASKS.index("cpx")
    assert np.all(nt.as_float()[ti_n] == 1.0)
    assert np.all(nt.as_float()[ti_c] == 0.0)
    assert nt.numerators.shape == (2, tables_high.n_est, tables_high.n_fat)


@pytest.mark.parametrize("step, den", [(0.01, 100), (0.05, 20), (0.1, 10)])
def test_every_table_value_is_a_multiple_of_the_grid_step(params, step, den):
    tables = build_tables(params.replace("strategy.grid_step", step), "high")
    for table in (no_trust(tables), single_round(tables), multi_round(tables, 0.5)):
        assert table.denominator == den
        num = table.numerators
        assert num.dtype.kind == "i" and num.min() >= 0 and num.max() <= den
        for v in np.unique(num):
            fr = Fraction(int(v), den)
            assert (fr / Fraction(repr(step))).denominator == 1
    # the worked example on a coarser grid: floor(0.714 / step) * step
    x = float(single_round(tables).p_exec("cpx", 4, 2))
    assert x == pytest.approx(math.floor(0.7142 / step) * step, abs=1e-12)


def test_strategy_dispatch_and_errors(tables_high):
    assert strategy(tables_high, "no-trust").model == "no-trust"
    assert strategy(tables_high, "single-round").model == "single-round"
    assert strategy(tables_high, "multi-round", 0.5).model == "multi-round"
    with pytest.raises(ParameterError, match="task"):
        strategy(tables_high, "multi-round")
    with pytest.raises(ParameterError, match="unknown strategy model"):
        strategy(tables_high, "greedy")
    with pytest.raises(ParameterError, match="task mix"):
        istsg(tables_high, depth=2, task_mix=1.5)


def test_to_json_round_trips_the_table(tables_high):
    sr = single_round(tables_high)
    js = sr.to_json()
    assert js["grid_denominator"] == 100
    entry = next(
        r for r in js["entries"] if r["task"] == "cpx" and r["trust_estimate"] == 5.0 and r["fatigue_level"] == 2
    )
    assert entry["p_exec"] == 0.71 and entry["p_quit"] == 0.29
    assert len(js["entries"]) == 2 * tables_high.n_est * tables_high.n_fat
