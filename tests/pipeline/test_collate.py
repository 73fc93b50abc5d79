"""Collation keeps every dimension of a sweep (issue 19): a three-value [grid.params] sweep
gives per-metric tables with one row per (robot, p, parameter value), the parameter as a
column, every value equal to an independent forward propagation of the game; a table
that could only show its points by merging them fails with a message; one-at-a-time
points show the file's value; a one-parameter sweep gets a figure across the parameter."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from generator.errors import CollationError
from generator.model.game import build_tables
from generator.model.params import DEFAULT_PARAMS, load_params
from generator.model.strategies import strategy
from generator.pipeline.collate import metric_table, records_frame, sweep_defaults, swept_parameters, write_tables
from generator.pipeline.figures import parameter_figure, parameter_series
from generator.pipeline.sweep import load_sweep, run_sweep

K_WORK = (0.1, 0.15, 0.2)
SWEEP = """
[sweep]
name = "{name}"
engine = "storm"
params = "{params}"
properties = ["efficiency.props", "fatigue.props", "accuracy.props", "trust.props"]
[grid]
design = "{design}"
robot = ["high"]
design_mix = [0.5]
x = {xs}
p = [0.5, 0.3]
[grid.params]
"game.rounds" = [2]
"fatigue.k_work" = {k_work}
"""


def _sweep(tmp: Path, name: str, design: str = "cartesian", k_work=K_WORK, xs=(0, 1, 2)):
    f = tmp / f"{name}.toml"
    f.write_text(
        SWEEP.format(
            name=name, params=DEFAULT_PARAMS, design=design, k_work=json.dumps(list(k_work)), xs=json.dumps(list(xs))
        )
    )
    spec = load_sweep(f)
    results = tmp / f"res_{name}"
    return spec, results, run_sweep(spec, results=results, jobs=1, progress=False)


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    spec, results, records = _sweep(tmp_path_factory.mktemp("collate"), "k3")
    write_tables(records, results, sweep_defaults(spec))
    return spec, results, records


def test_three_values_give_three_rows_per_robot_strategy_p_with_the_parameter_column(three, forward):
    _, results, records = three
    assert all(r.ok for r in records) and len(records) == 18
    for group, metric in (
        ("efficiency", "efficiency"),
        ("fatigue", "fatigue_end"),
        ("accuracy", "accuracy"),
        ("trust", "trust_end"),
    ):
        for suffix in ("csv", "md"):
            assert (results / "tables" / f"{group}.{suffix}").exists()
        table = pd.read_csv(results / "tables" / f"{group}.csv")
        t = table[table["property"] == metric]
        assert "param:fatigue.k_work" in t.columns
        for strat in ("no-trust", "single-round", "multi-round"):
            for p in (0.5, 0.3):
                rows = t[(t["robot"] == "high") & (t["p"] == p)]
                assert len(rows) == 3  # three k_work values
                assert sorted(rows["param:fatigue.k_work"]) == list(K_WORK)
                assert rows[strat].notna().all()
        md = (results / "tables" / f"{group}.md").read_text()
        assert "param:fatigue.k_work" in md.splitlines()[0]
    # every efficiency cell is the game's expected time reward for that k_work, by the
    # independent forward propagation of tests/conftest.py (floating point)
    eff = pd.read_csv(results / "tables" / "efficiency.csv")
    eff = eff[eff["property"] == "efficiency"]
    base = load_params().replace("game.rounds", 2)
    seen = set()
    for _, row in eff.iterrows():
        k = float(row["param:fatigue.k_work"])
        tables = build_tables(base.replace("fatigue.k_work", k), "high")
        for strat in ("no-trust", "single-round", "multi-round"):
            ref = forward(tables, strategy(tables, strat, 0.5), row["p"], exact=False)["time"]
            assert float(row[strat]) == pytest.approx(float(ref), rel=1e-9, abs=1e-9)
            seen.add((k, strat, row["p"]))
    assert len(seen) == 18
    # and the three k_work values give different efficiencies (the dimension matters)
    nt = eff[eff["p"] == 0.5]["no-trust"]
    assert nt.nunique() == 3


def test_a_table_that_would_merge_points_fails_with_a_message(three):
    _, _, records = three
    df = records_frame(records + records)  # the same points twice
    with pytest.raises(CollationError, match=r"table efficiency: .*share the coordinates"):
        metric_table(df, "efficiency")


def test_one_at_a_time_points_show_the_file_value(tmp_path):
    spec, _, records = _sweep(tmp_path, "oat", design="one-at-a-time", k_work=(0.1, 0.2), xs=(0,))
    file_k = load_params().fatigue.k_work  # 0.15 in paper.toml
    df = records_frame(records, sweep_defaults(spec))
    t = metric_table(df, "efficiency")
    assert sorted(set(t["param:fatigue.k_work"])) == sorted({0.1, 0.2, file_k})
    assert len(t) == 3 * 2  # 3 parameter sets x 2 mixes
    assert list(t.columns[-1:]) == ["no-trust"]
    without = metric_table(records_frame(records), "efficiency")
    assert "(file value)" in set(without["param:fatigue.k_work"])
    assert len(without) == 6


def test_a_one_parameter_sweep_draws_value_against_the_parameter(three, tmp_path):
    spec, _, records = three
    df = records_frame(records, sweep_defaults(spec))
    assert swept_parameters(df) == ["fatigue.k_work"]
    series = parameter_series(df, "fatigue.k_work", "efficiency")
    assert set(series) == {("high", s, p) for s in ("no-trust", "single-round", "multi-round") for p in (0.5, 0.3)}
    for (robot, strat, p), (xs, ys) in series.items():
        assert xs == list(K_WORK)
        rows = df[(df["strategy"] == strat) & (df["p"] == p)].sort_values("param:fatigue.k_work")
        assert ys == list(rows["efficiency"])
    png, svg = parameter_figure(df, "fatigue.k_work", tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and svg.stat().st_size > 1000


def test_paper_tables_are_not_computed_from_one_of_several_points(three):
    # three k_work values per (strategy, p): Tables 3-5 would have to pick one of them
    from generator.pipeline.collate import paper_comparison

    spec, results, records = three
    assert paper_comparison(records_frame(records, sweep_defaults(spec))).empty
    assert not (results / "tables" / "paper_tables.csv").exists()
