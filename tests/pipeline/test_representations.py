"""The representation-choice table: its rows are the approximation table's (same game, same
finite model), its cost column is measured on a real Storm build whose value the forward
evaluator reproduces, and the summary counts what the rows say."""

from __future__ import annotations

import pytest

from generator.model.evaluate import evaluate
from generator.model.game import build_tables
from generator.model.strategies import strategy
from generator.pipeline import model_error as me
from generator.pipeline import representations as rp

LEVELS_R1 = rp.Candidate("levels, r=1", (("fatigue.model", "levels"),
                                         ("estimator.resolution", 1)))
SPELLS_R1 = rp.Candidate("spells, r=1", (("fatigue.model", "spells"),
                                         ("estimator.resolution", 1)))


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
    merged = rows.rename(columns={"diff": "row_diff"}).merge(
        table, on=["robot", "strategy", "p", "metric"])
    assert (merged["row_diff"] - merged["levels_diff"]).abs().max() == pytest.approx(0.0, abs=1e-12)
    assert list(merged["within"]) == list(merged["levels_within"])


def test_cost_is_a_storm_build_the_evaluator_reproduces(small):
    p, _ = small
    cost = rp.storm_cost(p, SPELLS_R1)
    robot, mix, model = rp.COST_POINT
    tabs = build_tables(SPELLS_R1.apply(p), robot)
    ev = evaluate(tabs, strategy(tabs, model, mix), task_mix=mix)
    # Storm on the rendered compact PRISM file vs forward propagation of the tables
    assert cost["efficiency"] == pytest.approx(ev.values["efficiency"], rel=1e-8)
    assert cost["compact_states"] > 100 * tabs.fatigue_chain.n      # (task, h, e, phase) x spells
    assert cost["build_s"] > 0 and cost["property_s"] > 0


def test_summary_counts_the_rows(small):
    p, settings = small
    summary, rows = rp.choice_table(p, candidates=(LEVELS_R1,), settings=settings,
                                    measure_cost=False)
    inside = int(rows["within"].sum())
    assert summary.loc[0, "within_bound"] == f"{inside}/{len(rows)}"
    worst = rows[rows["metric"] == "fatigue_end"]["diff"].abs().max()
    assert summary.loc[0, "fatigue_end_max_abs_diff"] == pytest.approx(worst)
    assert summary.loc[0, "fatigue_states"] == p.fatigue.levels + 1
