"""Per-column formats of the one Markdown-table writer (generator/pipeline/markdown.py)."""

from __future__ import annotations

import math

import pandas as pd

from generator.pipeline.markdown import markdown_table


def test_markdown_table_formats():
    df = pd.DataFrame({"p": [0.5, 0.25], "v": [1.23456, math.nan], "name": ["a", "b"]})
    text = markdown_table(df, floatfmt=".2f", formats={"p": ".1f"})
    lines = text.splitlines()
    assert [c.strip() for c in lines[0].split("|")[1:-1]] == ["p", "v", "name"]
    sep = [c.strip() for c in lines[1].split("|")[1:-1]]
    assert [c.startswith(":") for c in sep] == [False, False, True]  # text left, numbers right
    assert [c.endswith(":") for c in sep] == [True, True, False]
    cells = [[c.strip() for c in line.split("|")[1:-1]] for line in lines[2:]]
    assert cells == [["0.5", "1.23", "a"], ["0.2", "", "b"]]  # 0.25 -> "0.2" (round half to even)
    plain = markdown_table(df[["p"]], floatfmt=".3f")
    assert [line.split("|")[1].strip() for line in plain.splitlines()[2:]] == ["0.500", "0.250"]


def test_formats_survive_the_width_split():
    df = pd.DataFrame({"p": [0.5], **{f"c{k}": [k + 0.123] for k in range(14)}})
    text = markdown_table(df, floatfmt=".1f", formats={"p": ".2f"}, keys=["p"], max_columns=8)
    assert "Columns, part 1 of 2:" in text and "0.50" in text and "13.1" in text and "13.123" not in text
