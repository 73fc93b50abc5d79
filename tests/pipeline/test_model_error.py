"""The approximation table: bounds by hand, both representations beside one simulation of
the same strategy table, the cache, the gate and the Storm cross-check."""

from __future__ import annotations

import pandas as pd
import pytest

from generator.model.evaluate import evaluate
from generator.model.game import build_tables
from generator.model.strategies import strategy
from generator.engines.base import CheckRun, PropertyResult
from generator.pipeline import model_error as me
from generator.pipeline.records import Point, Record


def test_bound_is_the_looser_of_ci_and_tolerance():
    assert me.bound("efficiency", 1500.0, 2.0) == pytest.approx(7.5)  # 0.5 % of 1500
    assert me.bound("efficiency", 1500.0, 9.0) == 9.0  # the CI is looser
    assert me.bound("accuracy", 0.9, 0.001) == pytest.approx(0.0045)
    assert me.bound("trust_end", 5.0, 0.02) == 0.05  # 0.05 levels
    assert me.bound("fatigue_mean", 3.0, 0.08) == 0.08


@pytest.fixture(scope="module")
def small(params, tmp_path_factory):
    p = params.replace("game.rounds", 8)
    settings = me.ErrorSettings(paths=2000, seed=3, cache=tmp_path_factory.mktemp("cache"))
    df = me.error_table(p, robots=["high"], mixes=[0.3], settings=settings)
    return p, settings, df


def test_table_has_both_representations_per_metric(small):
    p, _, df = small
    assert len(df) == 3 * len(me.METRICS)
    tables = build_tables(p.replace("fatigue.model", "spells"), "high")
    table = strategy(tables, "multi-round", 0.3)
    ev = evaluate(tables, table, task_mix=0.3)
    row = df[(df.strategy == "multi-round") & (df.metric == "fatigue_end")].iloc[0]
    assert row["spells"] == pytest.approx(ev.values["fatigue_end"], rel=1e-12)
    assert row["spells_diff"] == pytest.approx(row["spells"] - row["exact_sim"])
    assert row["spells_within"] == (abs(row["spells_diff"]) <= row["bound"])
    # no-trust ignores the estimate: with spells only the game's sampling noise remains
    # (3 half-widths: a 99.7 % statement; the seed makes it deterministic)
    nt = df[df.strategy == "no-trust"]
    assert (nt["spells_diff"].abs() <= 3 * nt["ci95"] + 1e-3).all()


def test_cache_returns_the_same_numbers(small):
    p, settings, df = small
    assert any(settings.cache.iterdir())
    again = me.error_table(p, robots=["high"], mixes=[0.3], settings=settings)
    pd.testing.assert_frame_equal(df, again)


def test_gate_lists_the_selected_rows_outside_their_bound(small, tmp_path):
    p, settings, df = small
    rep = me.write_error_tables(p, tmp_path, settings=settings, robots=["high"], mixes=[0.3])
    outside = int((~df[f"{p.fatigue.model}_within"]).sum())
    assert len(rep.outside) == outside and not rep.disagreements
    assert rep.failures == ()  # only the evaluator vs Storm gates; the game gates the rest
    assert (tmp_path / "tables" / "approximation.md").read_text().startswith("# The finite")
    assert len(rep.report_frame.columns) <= 12


def _record(sel, value: float) -> Record:
    from generator.model.vocabulary import STRATEGY_CODE

    res = PropertyResult(
        name="efficiency",
        text='R{"time"}=? [ F "end" ]',
        value=value,
        exact=None,
        lower=None,
        upper=None,
        kind="numeric",
        error=None,
        seconds=0.0,
    )
    run = CheckRun(
        engine="storm",
        engine_version="test",
        constants={},
        states=1,
        transitions=1,
        choices=None,
        observations=None,
        build_seconds=0.0,
        results=(res,),
    )
    pt = Point(sel["robot"], float(sel["p"]), STRATEGY_CODE[sel["strategy"]], float(sel["p"]))
    return Record(sweep="t", point=pt, status="ok", toolkit_version="t", runs=(run,))


def test_storm_cross_check(small):
    p, _, df = small
    sel = df[df.metric == "efficiency"].iloc[0]
    good = _record(sel, float(sel[p.fatigue.model]))
    assert me.storm_disagreements(df, [good], p.fatigue.model) == []
    bad = _record(sel, float(sel[p.fatigue.model]) + 0.01)
    assert len(me.storm_disagreements(df, [bad], p.fatigue.model)) == 1


def test_convergence_table_one_row_per_grid(params, tmp_path):
    p = params.replace("game.rounds", 5)
    settings = me.ErrorSettings(paths=500, seed=2, cache=tmp_path)
    grids = me.CONVERGENCE_GRIDS[:2]
    df = me.convergence_table(p, resolutions=(1, 2), grids=grids, strategies=("no-trust",), settings=settings)
    assert len(df) == 2 * len(grids)
    assert list(df["estimates"]) == [7, 7, 13, 13]
    assert list(df["fatigue_states"][:2]) == [11, fat_states(p, grids[1][1])]


def fat_states(p, changes):
    from generator.model import fatigue as fat

    for k, v in changes.items():
        p = p.replace(k, v)
    return fat.fatigue_chain(p).n


def test_the_warmed_cache_gives_the_serial_table(params, tmp_path):
    """verify computes the table's cells one (robot, mix) per process first (each caches
    them), then reads the table: the same table as computed in one process."""
    from generator.pipeline.verify import ApproximationScope, warm_approximation

    p = params.replace("game.rounds", 2)
    warm = me.ErrorSettings(paths=200, seed=3, cache=tmp_path / "warm")
    serial = me.ErrorSettings(paths=200, seed=3, cache=tmp_path / "serial")
    warm_approximation(ApproximationScope(p, tuple(p.robots), tuple(p.design_task_mixes)), 2, warm)
    assert len(list((tmp_path / "warm").glob("*.json"))) == 2 * 5 * 3 * 3  # 30 games, 60 models
    pd.testing.assert_frame_equal(me.error_table(p, settings=warm), me.error_table(p, settings=serial))
