"""The PRISM part of `make bench` says why it measured nothing when PRISM is absent, and
prints one line per ratio (benchmarks print; no time is asserted)."""

from __future__ import annotations

import pandas as pd

from generator.pipeline.sweep import load_sweep
from generator.studies.bench_prism import prism_bench, prism_lines


def test_without_prism_one_row_says_why(monkeypatch):
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.delenv("PRISM", raising=False)
    frame = prism_bench(load_sweep(None), runner_seconds=1.0, runner_points=30)
    assert list(frame["what"]) == ["PRISM"] and frame["note"][0].startswith("skipped: PRISM CLI not found")
    assert prism_lines(frame) == [f"   PRISM: {frame['note'][0]}"]


def test_lines_show_each_ratio_with_both_times():
    frame = pd.DataFrame(
        [
            {"what": "sweep", "prism_s": 60.0, "runner_s": 20.0, "ratio": 3.0, "note": "30 points"},
            {"what": "full model", "prism_s": None, "runner_s": 1.0, "ratio": None, "note": "skipped with --quick"},
            {"what": "simulation", "prism_s": 5.0, "runner_s": 1.0, "ratio": 5.0, "note": "10000 paths"},
        ]
    )
    lines = prism_lines(frame)
    assert lines[0] == "   paper sweep, PRISM CLI vs runner: ratio 3.0 (PRISM 60.0 s, runner 20.0 s; 30 points)"
    assert lines[1].endswith("full 100-round DTMC vs runner: skipped with --quick")
    assert lines[2].startswith("   PRISM simulation vs runner: ratio 5.0 (PRISM 5.0 s")


def test_the_per_point_row_compares_the_two_prism_plans():
    frame = pd.DataFrame(
        [
            {
                "what": "sweep per point",
                "prism_s": 90.0,
                "runner_s": 30.0,
                "ratio": 3.0,
                "note": "30 points in 30 PRISM calls",
            }
        ]
    )
    assert prism_lines(frame) == [
        "   PRISM, one call per point vs one per model file: ratio 3.0 (90.0 s vs 30.0 s; 30 points in 30 PRISM calls)"
    ]


def test_verify_phase_lines():
    from generator.studies.bench_verify import verify_lines, verify_phases

    assert verify_lines(verify_phases(quick=True)) == [
        "   verify: skipped with --quick (the paper sweep, fresh: minutes)"
    ]
    frame = pd.DataFrame(
        [
            {"phase": "sweep", "seconds": 12.0, "cpu_seconds": 23.5, "note": ""},
            {"phase": "total", "seconds": 40.0, "cpu_seconds": 70.0, "note": "30 points"},
        ]
    )
    assert verify_lines(frame) == [
        "   sweep           12.0 s wall,   23.5 s CPU",
        "   total           40.0 s wall,   70.0 s CPU (30 points)",
    ]
