"""The representation-choice table: its rows are the approximation table's (same game, same
finite model), its cost column is measured on a real check of the sweep's properties whose value the
forward evaluator reproduces, and the summary counts what the rows say."""

from __future__ import annotations

import pytest

from generator.model.evaluate import evaluate
from generator.model.game import build_tables
from generator.model.strategies import strategy
from generator.pipeline import error_sources as es
from generator.pipeline import model_error as me
from generator.pipeline import representations as rp

LEVELS_R1 = rp.Candidate("levels, r=1", (("fatigue.model", "levels"), ("estimator.resolution", 1)))
SPELLS_R1 = rp.Candidate("spells, r=1", (("fatigue.model", "spells"), ("estimator.resolution", 1)))


@pytest.fixture(scope="module")
def small(params, tmp_path_factory):
    p = params.replace("game.rounds", 6)
    settings = me.ErrorSettings(paths=1000, seed=5, cache=tmp_path_factory.mktemp("cache"))
    return p, settings


def test_rows_are_the_approximation_tables(small):
    p, settings = small
    rows = rp.errors(p, LEVELS_R1, settings, robots=["high"], mixes=[0.5])
    table = me.error_table(p, robots=["high"], mixes=[0.5], settings=settings)
    assert len(rows) == len(table) == 3 * len(me.METRICS)
    merged = rows.rename(columns={"diff": "row_diff"}).merge(table, on=["robot", "strategy", "p", "metric"])
    assert (merged["row_diff"] - merged["levels_diff"]).abs().max() == pytest.approx(0.0, abs=1e-12)
    assert list(merged["within"]) == list(merged["levels_within"])


def test_cost_is_a_sweep_check_the_evaluator_reproduces(small):
    p, _ = small
    cost = rp.storm_cost(p, SPELLS_R1)
    robot, mix, model = rp.COST_POINT
    tabs = build_tables(SPELLS_R1.apply(p), robot)
    ev = evaluate(tabs, strategy(tabs, model, mix), task_mix=mix)
    # the batched check of the rendered compact PRISM file vs forward propagation of the tables
    assert cost["efficiency"] == pytest.approx(ev.values["efficiency"], rel=1e-8)
    assert cost["compact_states"] > 100 * tabs.fatigue_chain.n  # (task, h, e, phase) x spells
    assert cost["builder"] == "direct.py"  # 22 M valuations: past DIRECT_FROM
    assert cost["errors"] == 0 and cost["properties"] > 40 and cost["point_s"] > 0


def test_summary_counts_the_rows(small):
    p, settings = small
    summary, rows = rp.choice_table(p, candidates=(LEVELS_R1,), settings=settings, measure_cost=False)
    inside = int(rows["within"].sum())
    assert summary.loc[0, "within_bound"] == f"{inside}/{len(rows)}"
    worst = rows[rows["metric"] == "fatigue_end"]["diff"].abs().max()
    assert summary.loc[0, "fatigue_end_max_abs_diff"] == pytest.approx(worst)
    assert summary.loc[0, "fatigue_states"] == p.fatigue.levels + 1


def test_error_sources_isolate_the_fatigue_representation(params, tmp_path):
    """P(nrm) = 0 with no-trust: every task is complex, the robot quits it, the human works
    every round, so every path is the same and the continuous fatigue is work_curve(0, r)
    (eq. 8 from t0 = 0). The spells chain follows eq. 8 exactly before its saturation cap
    (30 rounds are before it; its curve shapes are exact decimals to 1e-6, fatigue.py), so
    its fatigue error is 0 to 1e-5 levels -- in the simulated
    `fatigue_grid` column and in the exact `model` column; the level chain's equivalent-time
    step is off by more than the 0.05-level tolerance (the issue's 3.67 vs 1.27)."""
    from generator.model.fatigue import work_curve

    p = params.replace("game.rounds", 30)
    f = p.fatigue
    settings = me.ErrorSettings(paths=50, seed=3, cache=tmp_path)
    want = work_curve(f, 0.0, 30) / (f.F_max / f.levels)
    got = {}
    for rep in ("spells", "levels"):
        df = es.error_sources_table(
            p.replace("fatigue.model", rep), robots=["high"], mixes=[0.0], strategies=["no-trust"], settings=settings
        )
        row = df[df["metric"] == "fatigue_end"].iloc[0]
        assert row["game"] == pytest.approx(want, abs=1e-12)
        got[rep] = row
    assert got["spells"]["fatigue_grid_diff"] == pytest.approx(0.0, abs=1e-5)
    assert got["spells"]["model_diff"] == pytest.approx(0.0, abs=1e-5)
    assert bool(got["spells"]["fatigue_grid_within"]) and bool(got["spells"]["model_within"])
    assert abs(got["levels"]["fatigue_grid_diff"]) > 0.05
    assert not got["levels"]["fatigue_grid_within"]
    # the belief plays no part when the robot ignores it: those columns are exact too
    assert got["spells"]["estimator_diff"] == pytest.approx(0.0, abs=1e-9)
    assert got["spells"]["read_split_diff"] == pytest.approx(0.0, abs=1e-9)
    summary = es.error_sources_summary(
        es.error_sources_table(
            p.replace("fatigue.model", "spells"),
            robots=["high"],
            mixes=[0.0],
            strategies=["no-trust"],
            settings=settings,
        )
    )
    assert set(summary["error"]) == {"model", "read_split", "estimator", "fatigue_grid"}


def test_belief_grid_counts_and_a_point_where_the_belief_plays_no_part(params, tmp_path):
    """P(nrm) = 0, no-trust: every path quits every complex task, so every belief
    representation gives the game's efficiency, accuracy and fatigue exactly (differences
    0); the hidden trust is a random walk whose draws the finite beliefs' own draws shift,
    so its row is only within its bound. At
    D = 1 the grid is the seven point masses and every trust row has full support, so any
    strategy reaches all 7; `estimate` needs the estimator's grid (6r + 1 points)."""
    p = params.replace("game.rounds", 20).replace("estimator.resolution", 2)
    settings = me.ErrorSettings(paths=50, seed=3, cache=tmp_path)
    df = es.belief_grid_table(
        p, denominators=(1, 5), robots=["high"], mixes=[0.0], strategies=["no-trust"], settings=settings
    )
    assert list(df["belief"]) == ["estimate", "simplex D=1", "simplex D=5"]
    assert list(df["beliefs"])[:2] == [13, 7]
    assert df.loc[2, "beliefs"] > 7
    assert list(df["within"]) == ["5/5"] * 3
    for metric in ("efficiency", "accuracy", "fatigue_end", "fatigue_mean"):
        assert (df[f"{metric}_max_abs_diff"] == 0).all(), metric
