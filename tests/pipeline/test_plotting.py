"""The one style/save helper and Markdown-table writer (generator/pipeline/plotting.py)."""

from __future__ import annotations

import math

import pandas as pd
from matplotlib.figure import Figure

from generator.pipeline.plotting import markdown_table, save, style


def _figure() -> Figure:
    with style():
        fig = Figure(figsize=(3, 2))
        ax = fig.subplots()
        ax.plot([0, 1, 2], [1, 3, 2], "o-", label="a")
        ax.legend()
    return fig


def test_save_is_byte_reproducible(tmp_path):
    a = save(_figure(), tmp_path / "a", "f")
    b = save(_figure(), tmp_path / "b", "f")
    assert [p.name for p in a] == ["f.png", "f.svg"]
    for pa, pb in zip(a, b):
        assert pa.read_bytes() == pb.read_bytes()
    svg = a[1].read_text()
    assert "<dc:date>" not in svg and b"Software" not in a[0].read_bytes()
    assert [p.name for p in save(_figure(), tmp_path / "c", "g", svg=False)] == ["g.png"]


def test_markdown_table_formats():
    df = pd.DataFrame({"p": [0.5, 0.25], "v": [1.23456, math.nan], "name": ["a", "b"]})
    text = markdown_table(df, ".2f", {"p": ".1f"})
    lines = text.splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == ["p", "v", "name"]
    sep = [c.strip() for c in lines[1].split("|")[1:-1]]
    assert [c.startswith(":") for c in sep] == [False, False, True]   # text left, numbers right
    assert [c.endswith(":") for c in sep] == [True, True, False]
    cells = [[c.strip() for c in line.split("|")[1:-1]] for line in lines[2:]]
    assert cells == [["0.5", "1.23", "a"], ["0.2", "", "b"]]   # 0.25 -> "0.2" (round half to even)
    plain = markdown_table(df[["p"]], ".3f")
    assert [line.split("|")[1].strip() for line in plain.splitlines()[2:]] == ["0.500", "0.250"]
