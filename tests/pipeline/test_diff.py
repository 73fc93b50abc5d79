"""hrc diff's comparison on hand-made metrics tables: changes largest first (relative, by
hand), noise below the stated tolerance ignored, new/removed points and metrics reported
as such (not as hundreds of per-point changes), provenance changes named."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from generator.pipeline.diff import ABS_TOL, REL_TOL, compare


def _frame(rows):
    return pd.DataFrame(
        rows, columns=["robot", "design_mix", "strategy", "p", "x", "params_digest", "efficiency", "accuracy"]
    )


OLD = _frame(
    [
        ("high", 0.5, "no-trust", 0.5, 0, "aaa", 100.0, 0.9),
        ("high", 0.5, "single-round", 0.5, 1, "aaa", 200.0, 0.0),
        ("high", 0.5, "multi-round", 0.5, 2, "aaa", 300.0, 0.8),
    ]
)


def test_changes_largest_first_with_relative_change_by_hand():
    new = OLD.copy()
    new.loc[0, "efficiency"] = 110.0  # +10 %
    new.loc[1, "efficiency"] = 201.0  # +0.5 %
    new.loc[1, "accuracy"] = 0.1  # from 0: listed first
    new.loc[2, "accuracy"] = 0.8 * (1 + REL_TOL / 10)  # noise: not a change
    new["params_digest"] = "bbb"
    d = compare(OLD, new, baseline="old", current="new")
    assert [(c.metric, c.point.split("strategy=")[1].split()[0]) for c in d.changes] == [
        ("accuracy", "single-round"),
        ("efficiency", "no-trust"),
        ("efficiency", "single-round"),
    ]
    assert math.isinf(d.changes[0].relative)
    assert d.changes[1].relative == pytest.approx(0.10)
    assert d.changes[2].relative == pytest.approx(0.005)
    assert d.changes[1].old == 100.0 and d.changes[1].new == 110.0
    assert "(+10 %)" in d.changes[1].line()
    assert d.input_changes == ("parameters sha256 changed at 3 of 3 points (aaa -> bbb)",)
    assert d.moved and d.points_compared == 3
    f = d.frame()
    assert list(f["relative_%"])[1:] == pytest.approx([10.0, 0.5])


def test_unchanged_tables_report_no_change():
    noisy = OLD.copy()
    noisy["efficiency"] += ABS_TOL / 2
    d = compare(OLD, noisy)
    assert not d.moved and d.changes == ()
    assert d.summary().startswith("no change: 3 points")


def test_new_points_and_metrics_are_named_once():
    new = pd.concat([OLD, _frame([("low", 0.5, "no-trust", 0.5, 0, "aaa", 90.0, 0.7)])], ignore_index=True)
    new["checks"] = [1.0, 2.0, 3.0, 4.0]
    d = compare(OLD.drop(index=2), new)
    assert d.changes == ()  # nothing moved in common
    assert d.added_metrics == ("checks",) and d.removed_metrics == ()
    assert len(d.added_points) == 2 and d.removed_points == ()
    assert any(p.startswith("robot=low") for p in d.added_points)
    text = "\n".join(d.lines())
    assert "new metrics: checks" in text and "2 new point(s)" in text
