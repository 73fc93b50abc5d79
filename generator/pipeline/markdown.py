"""Markdown tables that a person can read: never wider than ``MAX_COLUMNS`` columns.

A wide frame is written as
* the varying columns in consecutive tables of at most ``MAX_COLUMNS`` columns, each
  repeating the key columns (robot, strategy, p, ...) so that every row can be read alone,
  then
* one two-column table (column | value) of the columns that hold the same value in every
  row (engine, version, parameter digest, result kind of each property ...).
CSV files keep every column; only the Markdown view is split.
"""

from __future__ import annotations

__all__ = ["KEY_COLUMNS", "MAX_COLUMNS", "markdown_table", "widest_table"]

import math
from typing import Mapping, Sequence

import pandas as pd

MAX_COLUMNS = 12
KEY_COLUMNS = ("property", "metric", "robot", "strategy", "p", "task_mix", "vs")


def _table(df: pd.DataFrame, floatfmt: str, formats: Mapping[str, str] | None) -> str:
    """One Markdown table; ``formats`` maps column names to format specs (the other float
    columns use ``floatfmt``; missing values are empty cells; text left, numbers right)."""
    if not formats:
        return df.to_markdown(index=False, floatfmt=floatfmt)
    align = ["right" if pd.api.types.is_numeric_dtype(df[c]) else "left" for c in df.columns]
    df = df.copy()
    for col in df.columns:
        spec = formats.get(col, floatfmt)
        df[col] = [
            (
                ""
                if v is None or (isinstance(v, float) and math.isnan(v))
                else format(v, spec)
                if isinstance(v, float)
                else str(v)
            )
            for v in df[col]
        ]
    return df.to_markdown(index=False, disable_numparse=True, colalign=align)


def markdown_table(
    df: pd.DataFrame,
    *,
    floatfmt: str = ".6g",
    formats: Mapping[str, str] | None = None,
    keys: Sequence[str] | None = None,
    max_columns: int = MAX_COLUMNS,
) -> str:
    """``df`` as Markdown, split as described in the module docstring when it is too wide;
    ``formats``: per-column format specs (see :func:`_table`)."""
    if df.empty:
        return "(no rows)"
    if len(df.columns) <= max_columns:
        return _table(df, floatfmt, formats)
    key_cols = (
        list(keys)
        if keys is not None
        else ([c for c in KEY_COLUMNS if c in df.columns] + [c for c in df.columns if str(c).startswith("param:")])
    )
    if len(key_cols) >= max_columns:
        raise ValueError(f"{len(key_cols)} key columns leave no room in {max_columns}")
    rest = [c for c in df.columns if c not in key_cols]
    constant = [c for c in rest if len(df) > 1 and df[c].astype(str).nunique() == 1]
    varying = [c for c in rest if c not in constant]
    parts = []
    width = max_columns - len(key_cols)
    chunks = [varying[i : i + width] for i in range(0, len(varying), width)] or [[]]
    for n, chunk in enumerate(chunks, 1):
        if len(chunks) > 1:
            parts.append(f"Columns, part {n} of {len(chunks)}:")
        parts.append(_table(df[key_cols + chunk], floatfmt, formats))
    if constant:
        const = pd.DataFrame({"column": constant, "value (same in every row)": [df[c].iloc[0] for c in constant]})
        parts += ["Columns with the same value in every row:", const.to_markdown(index=False, floatfmt=floatfmt)]
    return "\n\n".join(parts)


def widest_table(text: str) -> int:
    """The number of columns of the widest Markdown table in ``text``."""
    widest = 0
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|") and s.endswith("|"):
            widest = max(widest, s.count("|") - 1)
    return widest
