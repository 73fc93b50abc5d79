"""Tables of the report (a :class:`Table` is what both templates print), the measured
approximation error, the paper comparison as a sign matrix, and Markdown files of other runs
(results/beyond) turned into the same tables."""

from __future__ import annotations

__all__ = [
    "ApproxRow",
    "Block",
    "SignCell",
    "SignMatrix",
    "SignRow",
    "Table",
    "approximation_claim",
    "approximation_sentence",
    "approximation_summary",
    "markdown_blocks",
    "parameter_frame",
    "sign_matrix",
    "table",
]

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator.model.param_sources import sources
from generator.pipeline.report.requirements_view import fmt


@dataclass(frozen=True)
class Table:
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    numeric: tuple[bool, ...]  # right-align these columns
    caption: str = ""

    @property
    def empty(self) -> bool:
        return not self.rows


def table(df: pd.DataFrame | None, caption: str = "", digits: int = 6) -> Table:
    if df is None or df.empty:
        return Table((), (), (), caption)
    numeric = tuple(
        bool(pd.api.types.is_numeric_dtype(df[c])) and not pd.api.types.is_bool_dtype(df[c]) for c in df.columns
    )
    rows = tuple(
        tuple("" if (isinstance(v, float) and math.isnan(v)) else fmt(v, digits) for v in rec)
        for rec in df.itertuples(index=False, name=None)
    )
    return Table(tuple(str(c) for c in df.columns), rows, numeric, caption)


def parameter_frame(source: Path) -> pd.DataFrame:
    """Every key of the parameter file with its value and the source comment."""
    rows = [
        {"parameter": key, "value": src.value, "source": src.comment}
        for key, src in sources(source).items()
        if not src.entry
    ]
    return pd.DataFrame(rows, columns=["parameter", "value", "source"])


# ---- approximation error ----------------------------------------------------------------


@dataclass(frozen=True)
class ApproxRow:
    metric: str
    points: int
    max_abs: float  # largest |DTMC - exact simulation| over the points
    scale: float  # largest |exact simulation| over the points
    within_ci: int
    robots: str = ""  # the robots it was measured for

    @property
    def pct_of_scale(self) -> float:
        """The largest difference as a percentage of the metric's largest value (a relative
        error per point would explode where a metric is near 0, e.g. fatigue at p = 0.9)."""
        return self.max_abs / self.scale * 100 if self.scale else 0.0


def approximation_summary(belief: pd.DataFrame) -> tuple[ApproxRow, ...]:
    """Per metric: the largest measured |DTMC - exact simulation| over the points."""
    if belief is None or belief.empty:
        return ()
    return tuple(
        ApproxRow(
            str(metric),
            len(g),
            float(g["diff"].abs().max()),
            float(g["exact_sim"].abs().max()),
            int(g["within_ci"].sum()),
            ", ".join(sorted(g["robot"].unique())) if "robot" in g else "",
        )
        for metric, g in belief.groupby("metric", sort=False)
    )


def approximation_sentence(rows: Sequence[ApproxRow]) -> str:
    if not rows:
        return (
            "not measured in this run (the DTMC-vs-exact-filter simulation was not run); "
            "the verdicts are statements about the finite model only"
        )
    worst = ", ".join(f"{r.metric} {r.pct_of_scale:.2g} %" for r in rows)
    return (
        f"finite model vs exact Bayes filter and continuous fatigue, simulated at "
        f"{rows[0].points} points: largest |difference| as a share of the metric's largest "
        f"value: {worst}"
    )


def approximation_claim(rows: Sequence[ApproxRow]) -> str:
    """The assumption node of the assurance case: short, with the largest measured error."""
    if not rows:
        return (
            "the finite model stands for the paper's game (estimator and fatigue levels); "
            "its error was not measured in this run"
        )
    worst = max(rows, key=lambda r: r.pct_of_scale)
    return (
        f"the finite model stands for the exact-belief, continuous-fatigue game; largest "
        f"measured error {worst.pct_of_scale:.2g} % of scale ({worst.metric})"
    )


# ---- paper comparison --------------------------------------------------------------------


@dataclass(frozen=True)
class SignCell:
    ours: str
    paper: str
    agrees: bool | None


@dataclass(frozen=True)
class SignRow:
    metric: str
    vs: str
    cells: tuple[SignCell, ...]  # one per task mix
    means: tuple[SignCell, ...]  # row mean, ratio of means


@dataclass(frozen=True)
class SignMatrix:
    mixes: tuple[str, ...]
    rows: tuple[SignRow, ...]
    agree: int
    total: int


def _pct(v: Any) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:+.2f}"


def sign_matrix(cmp: pd.DataFrame) -> SignMatrix:
    if cmp is None or cmp.empty:
        return SignMatrix((), (), 0, 0)
    means = ("row mean", "ratio of means")
    mixes = tuple(dict.fromkeys(m for m in cmp["task_mix"] if m not in means))
    rows = []
    for (metric, vs), g in cmp.groupby(["metric", "vs"], sort=False):
        by = {r["task_mix"]: r for _, r in g.iterrows()}
        cells = tuple(
            SignCell(
                _pct(by[m]["ours_%"]),
                _pct(by[m]["paper_%"]),
                None
                if by[m]["sign_agrees"] is None or by[m]["sign_agrees"] != by[m]["sign_agrees"]
                else bool(by[m]["sign_agrees"]),
            )
            for m in mixes
        )
        rows.append(
            SignRow(
                str(metric),
                str(vs),
                cells,
                tuple(SignCell(_pct(by[m]["ours_%"]), _pct(by[m]["paper_%"]), None) for m in means if m in by),
            )
        )
    known = [c.agrees for r in rows for c in r.cells if c.agrees is not None]
    return SignMatrix(mixes, tuple(rows), sum(known), len(known))


# ---- Markdown of other runs ----------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    kind: str  # "heading" | "text" | "table"
    text: str = ""
    level: int = 3
    table: Table | None = None


def markdown_blocks(text: str) -> tuple[Block, ...]:
    """Headings, paragraphs and pipe tables of a Markdown file (what results/beyond holds)."""
    blocks: list[Block] = []
    para: list[str] = []
    rows: list[list[str]] = []

    def flush() -> None:
        if para:
            blocks.append(Block("text", " ".join(para)))
            para.clear()
        if rows:
            head, body = rows[0], [r for r in rows[1:] if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            numeric = tuple(all(_is_number(r[i]) for r in body if i < len(r) and r[i]) for i in range(len(head)))
            blocks.append(Block("table", table=Table(tuple(head), tuple(tuple(r) for r in body), numeric)))
            rows.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            if para:
                flush()
            rows.append([c.strip() for c in s.strip("|").split("|")])
            continue
        if rows:
            flush()
        if s.startswith("#"):
            flush()
            level = len(s) - len(s.lstrip("#"))
            blocks.append(Block("heading", s.lstrip("#").strip(), level=min(6, level + 2)))
        elif not s:
            flush()
        else:
            para.append(s)
    flush()
    return tuple(blocks)


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False
