"""`hrc bench` section 1e's lines, from rows made by hand: the sweep rows with their ratios,
then the spells point's builds with the ratio to Storm's (rows without the sweep columns)."""

from __future__ import annotations

import pandas as pd

from generator.cli.bench import batched_lines


def test_section_1e_prints_the_sweeps_and_the_two_builds():
    sweep = {"properties": 49, "batched": 1470, "full_model_builds": 0, "errors": 0}
    df = pd.DataFrame(
        [
            {"run": "bare stormpy build (compact models)", "points": 30, "jobs": 1, "seconds": 2.0, "cpu_seconds": 2.0},
            {"run": "paper sweep (levels)", "points": 30, "jobs": 1, "seconds": 3.0, "cpu_seconds": 3.0, **sweep},
            {
                "run": "spells point: Storm's build",
                "points": 1,
                "jobs": 1,
                "seconds": 5.0,
                "cpu_seconds": 5.0,
                "states": 518701,
            },
            {
                "run": "spells point: direct.py's build",
                "points": 1,
                "jobs": 1,
                "seconds": 1.25,
                "cpu_seconds": 1.2,
                "states": 518701,
            },
        ]
    )
    df["load_1min"] = 0.5
    df["ratio_to_bare_build"] = df["seconds"] / 2.0
    df["ratio_to_paper_sweep"] = df["seconds"] / 3.0
    df["cpu_ratio_to_bare_build"] = df["cpu_seconds"] / 2.0
    df["cpu_ratio_to_paper_sweep"] = df["cpu_seconds"] / 3.0
    lines = batched_lines(df)
    assert len(lines) == 4
    assert "30 points, 1 jobs: 3.0 s (x1.50 bare build, x1.00 paper sweep)" in lines[1]
    assert "49 properties, 1470 batched, 0 full-model builds, 0 errors" in lines[1]
    assert "518,701 states: 5.00 s" in lines[2] and "(x1.00 Storm's)" in lines[2]
    assert "518,701 states: 1.25 s" in lines[3] and "(x0.25 Storm's)" in lines[3]  # 1.25 / 5
