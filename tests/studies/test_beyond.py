"""generator/studies/beyond/ (issue 7): multi-objective optimum, POMDP belief bounds, parametric
robustness -- each against a value derived independently of Storm (by hand, by an LP, or by
the forward propagation in conftest.py). Fast: toy models and a 2-round horizon only."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("stormpy")
from scipy.optimize import linprog  # noqa: E402

from generator.engines.storm import StormEngine  # noqa: E402
from generator.studies import beyond  # noqa: E402
from generator.studies.beyond import writers  # noqa: E402
from generator.model.game import build_tables  # noqa: E402
from generator.render.prism import render_model  # noqa: E402
from generator.model.strategies import multi_round, no_trust, single_round  # noqa: E402

CORPUS = Path(__file__).resolve().parents[1] / "corpus_beyond"
TOY_MDP = CORPUS / "toy_multi.nm"
TOY_POMDP = CORPUS / "toy_tiger.pomdp"
TIGER_PROP = 'R{"prize"}max=? [ F "done" ]'
# Hand derivation in toy_tiger.pomdp: listen three times, open the majority door.
TIGER_OPT = 10 * (0.85**3 + 3 * 0.85**2 * 0.15)  # 9.3925


# ---------------------------------------------------------------- 1. multi-objective MDP


def _toy_lp(threshold: float) -> float:
    """max gain s.t. acc >= threshold over the occupation measures y(s, a) of toy_multi.nm
    (written independently of the PRISM file's semantics in Storm):
    y = (fast@0, safe@0, ok@1, fix@2, skip@2);  flow: y0f + y0s = 1, y1 = 0.8 y0f,
    y2f + y2k = 0.2 y0f;  gain = 10 y0f + 4 y0s + 1 y2f + 3 y2k;  acc = y0s + y1 + y2f."""
    c = [-10, -4, 0, -1, -3]
    a_eq = [[1, 1, 0, 0, 0], [-0.8, 0, 1, 0, 0], [-0.2, 0, 0, 1, 1]]
    b_eq = [1, 0, 0]
    a_ub = [[0, -1, -1, -1, 0]]
    res = linprog(c, A_ub=a_ub, b_ub=[-threshold], A_eq=a_eq, b_eq=b_eq, bounds=[(0, None)] * 5)
    assert res.status == 0
    return -res.fun


@pytest.mark.parametrize("threshold, by_hand", [(0.9, 10.4), (0.85, 10.5), (0.95, 10.3), (0.8, 10.6)])
def test_multi_objective_optimum_on_toy_mdp(threshold, by_hand):
    # by hand: skip w.p. q at s=2, acc = 1 - 0.2q >= t  ->  q = min(1, 5(1-t)), gain = 10.2 + 0.4q
    assert _toy_lp(threshold) == pytest.approx(by_hand, abs=1e-9)
    m = beyond.mdp_optimum(TOY_MDP, reward="gain", constraint_reward="acc", threshold=threshold)
    assert m["unconstrained"] == pytest.approx(10.6, abs=1e-12)
    assert m["unconstrained_constraint_value"] == pytest.approx(0.8, abs=1e-12)
    assert m["constraint_max"] == pytest.approx(1.0, abs=1e-12)
    # Storm's Pareto approximation, absolute precision 1e-6
    assert m["constrained"] == pytest.approx(by_hand, abs=2e-6)
    assert m["constrained"] <= m["unconstrained"] + 1e-9


def test_multi_objective_needs_randomisation():
    # the best deterministic scheduler meeting acc >= 0.9 is fast+fix (10.2): the optimum 10.4 mixes
    m = beyond.mdp_optimum(TOY_MDP, reward="gain", constraint_reward="acc", threshold=0.9)
    assert m["constrained"] > 10.2 + 0.1


# ---------------------------------------------------------------- 2. POMDP bounds


def test_pomdp_bounds_bracket_tiger_optimum():
    lo = beyond.pomdp_bound(TOY_POMDP, None, TIGER_PROP, "unfolding")
    up = beyond.pomdp_bound(TOY_POMDP, None, TIGER_PROP, "discretization", engine=StormEngine(pomdp_resolution=2))
    assert (lo["bound"], up["bound"]) == ("lower", "upper")
    assert lo["completed"]  # small belief space: unfolding is exact
    assert lo["value"] == pytest.approx(TIGER_OPT, abs=1e-9)
    assert lo["value"] - 1e-9 <= TIGER_OPT <= up["value"] + 1e-9
    assert up["value"] < 10  # better than the door-visible value here
    finer = beyond.pomdp_bound(TOY_POMDP, None, TIGER_PROP, "discretization", engine=StormEngine(pomdp_resolution=6))
    assert TIGER_OPT - 1e-9 <= finer["value"] <= up["value"] + 1e-9


def test_pomdp_truncated_unfolding_is_still_a_lower_bound():
    lo = beyond.pomdp_bound(TOY_POMDP, None, TIGER_PROP, "unfolding", engine=StormEngine(pomdp_max_beliefs=3))
    assert not lo["completed"]
    assert lo["value"] <= TIGER_OPT + 1e-9


def test_pomdp_bound_in_child_process_matches():
    r = beyond.pomdp_bound_isolated(TOY_POMDP, None, TIGER_PROP, "unfolding", timeout=60)
    assert r["error"] is None and r["value"] == pytest.approx(TIGER_OPT, abs=1e-9)
    bad = beyond.pomdp_bound_isolated(TOY_POMDP, None, 'R{"nope"}max=? [ F "done" ]', "unfolding", timeout=60)
    assert bad.get("value") is None and bad["error"]


# ---------------------------------------------------------------- 3. parametric robustness


@pytest.fixture(scope="module")
def tiny(tmp_path_factory, params):
    p2 = params.replace("game.rounds", 2)
    tables = build_tables(p2, "high")
    m = render_model(tables, "dtmc", 0.5, tmp_path_factory.mktemp("beyond"))
    m.path.write_text(m.text)
    return tables, m.path


@pytest.mark.parametrize("x", [0, 1, 2])
def test_parametric_function_equals_point_checks(tiny, forward, x):
    tables, path = tiny
    table = {0: no_trust, 1: single_round, 2: lambda t: multi_round(t, 0.5)}[x](tables)
    exact, info = beyond.parametric_functions(path, x)
    for p in ("0", "0.1", "0.35", "0.5", "0.9", "1"):
        ref = forward(tables, table, p)  # independent exact propagation
        assert exact["efficiency"](p) == ref["time"]
        assert exact["accuracy"](p) == ref["c_rate"]
        if p in ("0.1", "0.5", "0.9"):
            fl = beyond.dtmc_point(path, {"x": x, "p": float(p)})
            assert abs(float(exact["efficiency"](p)) - fl["efficiency"]) < 1e-9
            assert abs(float(exact["accuracy"](p)) - fl["accuracy"]) < 1e-9


def test_parametric_robustness_report(params):
    r = beyond.parametric_robustness(params, rounds=2, xs=(2,), check_ps=(0.3, 0.7), curve_points=11)
    e = r["strategies"]["2"]
    assert r["strategy_tables_match_full_model"]
    assert r["rounds"] == 2 and len(r["model_sha256"]) == 64 and r["engine"].startswith("stormpy")
    assert e["max_abs_diff"] < 1e-9 and len(e["point_checks"]) == 4
    assert len(e["curve"]["p"]) == 11


def test_rational_function_text_and_level_set():
    f = beyond.RationalFunction("(-1 * (4*p^2+(-4)*p+(-3)))")  # 3 + 4p - 4p^2, max 4 at p=1/2
    assert f(Fraction(1, 2)) == 4 and f(Fraction(0)) == 3 and f("1/3") == Fraction(35, 9)
    ef = beyond.RationalFunction("(-1 * (4*p^2+(-4)*p+(-3)))/(4)")  # (3 + 4p - 4p^2)/4
    assert ef.degree == (2, 0) and beyond.RationalFunction("(p^3+1)/(2*p+(-1)*p^2)").degree == (3, 2)
    # >= 15/16  <=>  4p^2 - 4p + 3/4 <= 0  <=>  p in [1/4, 3/4]
    ((a, b),) = ef.level_set(Fraction(15, 16), grid=10)
    assert a == pytest.approx(0.25, abs=1e-9) and b == pytest.approx(0.75, abs=1e-9)
    assert ef.level_set(2) == [] and ef.level_set(0) == [(0.0, 1.0)]
    with pytest.raises(ValueError):
        beyond.RationalFunction("p**q")


def test_accuracy_ranges_interpolates():
    df = pd.DataFrame(
        {
            "x": [2] * 5,
            "strategy": ["multi-round"] * 5,
            "p": [0, 0.25, 0.5, 0.75, 1],
            "accuracy": [0.95, 0.91, 0.85, 0.91, 0.95],
        }
    )
    r = beyond.accuracy_ranges(df, 0.9).iloc[0]
    assert r["grid_points_meeting"] == "0, 0.25, 0.75, 1"
    # crossings: 0.25 + 0.01/0.06*0.25 and 0.75 - 0.01/0.06*0.25
    assert r["range_interpolated"] == "[0.000, 0.292] u [0.708, 1.000]"


def test_figures_from_small_frames(tmp_path):
    gap = pd.DataFrame(
        {
            "rounds": [5, 5],
            "p": [0.3, 0.7],
            "nt_eff": [1, 2],
            "sr_eff": [1.1, 2.1],
            "istsg_eff": [1.2, 2.2],
            "mdp_unconstrained": [1.5, 2.5],
            "mdp_constrained": [1.4, 2.4],
            "pomdp_upper": [1.3, 2.3],
            "pomdp_lower": [1.0, 2.0],
            "pomdp_lower_best": [1.2, 2.2],
            "istsg_pct_pomdp_upper": [92.3, 95.6],
            "istsg_pct_mdp_constrained": [85.7, 91.7],
            "istsg_pct_mdp_unconstrained": [80.0, 88.0],
        }
    )
    paths = writers.gap_figure(gap, tmp_path)
    rob = pd.DataFrame(
        {
            "rounds": 5,
            "design_mix": 0.5,
            "strategy": ["no-trust", "no-trust"],
            "p": [0, 1],
            "efficiency": [1, 2],
            "accuracy": [0.95, 0.85],
        }
    )
    paths += writers.robustness_figure(rob, None, tmp_path, 0.9)
    assert sorted(p.name for p in paths) == [
        "optimality_gap.png",
        "optimality_gap.svg",
        "robustness.png",
        "robustness.svg",
    ]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_derived_gap_columns():
    row = {
        "nt_eff": 10.0,
        "sr_eff": 11.0,
        "istsg_eff": 12.0,
        "istsg_acc": 0.95,
        "pomdp_lower": 11.5,
        "pomdp_lower_completed": False,
        "pomdp_upper": 15.0,
        "mdp_constrained": 14.0,
        "mdp_unconstrained": 16.0,
    }
    d = beyond.derived_gap_columns(row, 0.9)
    assert (d["pomdp_lower_best"], d["pomdp_lower_best_source"]) == (12.0, "multi-round policy")
    assert d["pomdp_optimum"] is None and d["obs_constrained_upper"] == 14.0
    assert d["istsg_pct_mdp_unconstrained"] == pytest.approx(75.0) and d["istsg_meets_accuracy"]
    d = beyond.derived_gap_columns({**row, "pomdp_lower": 13.0, "pomdp_lower_completed": True}, 0.9)
    assert d["pomdp_optimum"] == 13.0 and d["obs_constrained_upper"] == 13.0  # exact POMDP value is tighter
    assert d["pomdp_lower_best_source"] == "Storm unfolding"
