"""PRISM's printed results: one value (a CSV cell or the text after ``Result:``) and the
result tables of every ``-exportresults`` layout (csv, csv+matrix, dataframe, comment, text).
Pure functions, tested on recorded PRISM output (tests/engines/test_prism_parser.py)."""

from __future__ import annotations

__all__ = [
    "PrismValue",
    "ResultTable",
    "parse_prism_value",
    "parse_results_comment",
    "parse_results_csv",
    "parse_results_dataframe",
    "parse_results_matrix",
    "parse_results_text",
]

import csv
import io
import math
import re
from dataclasses import dataclass
from fractions import Fraction

# --- values --------------------------------------------------------------------------------


@dataclass(frozen=True)
class PrismValue:
    """One result as PRISM printed it (a CSV cell or the text after ``Result:``)."""

    raw: str
    value: float | bool | None = None
    exact: str | None = None  # fraction text when PRISM computed exactly ("9/5", "1")
    error: str | None = None
    plus_minus: float | None = None  # "+/- x" (error estimate or confidence half-width)
    estimated: bool = False  # "+/- x estimated" (numerical error estimate, not a guarantee)
    confidence: float | None = None  # "with probability 0.99" (simulation)


_PAREN = re.compile(r"\(([^()]*)\)")


def _number(token: str) -> tuple[float | bool | None, str | None]:
    t = token.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true", None
    if low in ("infinity", "+infinity", "inf"):
        return math.inf, None
    if low in ("-infinity", "-inf"):
        return -math.inf, None
    if low == "nan":
        return math.nan, None
    if "/" in t:
        num, _, den = t.partition("/")
        frac = Fraction(int(num), int(den))
        return float(frac), f"{frac.numerator}/{frac.denominator}" if frac.denominator != 1 else str(frac.numerator)
    return float(t), None


def parse_prism_value(text: str) -> PrismValue:
    """``1.0 (exact floating point)``, ``1/5 (exact) (0.2)``, ``0.11 (+/- 1E-6 estimated; rel err ..)``,
    ``2.43 (+/- 0.02 with probability 0.99; rel err ..)``, ``true (with probability 0.99)``,
    ``9/5``, ``Error: ...``. Raises ValueError for anything else."""
    s = text.strip()
    if s.startswith("Error"):
        return PrismValue(raw=s, error=s.partition(":")[2].strip() or s)
    token, _, rest = s.partition(" ")
    value, exact = _number(token)
    notes = _PAREN.findall(rest)
    is_exact = any(n.strip() == "exact" for n in notes)
    plus_minus = None
    estimated = False
    confidence = None
    for n in notes:
        m = re.match(r"\+/-\s*(\S+?)(;|\s|$)", n.strip())
        if m:
            plus_minus = abs(float(m.group(1)))
            estimated = "estimated" in n
        m = re.search(r"with probability\s+([0-9.eE+-]+)", n)
        if m:
            confidence = float(m.group(1))
    if is_exact and exact is None and not isinstance(value, bool):
        exact = token if re.fullmatch(r"-?\d+", token) else None
        if exact is None and value is not None and math.isfinite(float(value)):
            exact = str(Fraction(token))
    return PrismValue(
        raw=s,
        value=value,
        exact=exact if (is_exact or exact is not None) else None,
        plus_minus=plus_minus,
        estimated=estimated,
        confidence=confidence,
    )


# --- result tables (all -exportresults layouts) -------------------------------------------------


@dataclass(frozen=True)
class ResultTable:
    """One property's results: constant columns then ``Result``."""

    property: str | None  # the property as PRISM printed it (None: single-property export)
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def constant_names(self) -> tuple[str, ...]:
        return self.columns[:-1]


def _blocks(text: str) -> list[list[str]]:
    blocks: list[list[str]] = []
    cur: list[str] = []
    for line in text.splitlines():
        if line.strip() == "":
            if cur:
                blocks.append(cur)
                cur = []
        else:
            cur.append(line)
    if cur:
        blocks.append(cur)
    return blocks


def _fit(row: list[str], width: int) -> tuple[str, ...]:
    """Rows whose Result holds commas (error messages) have extra fields: join them back."""
    if len(row) > width:
        row = row[: width - 1] + [",".join(row[width - 1 :])]
    return tuple(row)


def parse_results_csv(text: str) -> list[ResultTable]:
    """``-exportresults F:csv``: blocks ``"<prop>"`` / header / rows, blank line between blocks.
    A single-property export has no property line; ``csv,matrix`` blocks are recognised too."""
    tables: list[ResultTable] = []
    for block in _blocks(text):
        rows = list(csv.reader(io.StringIO("\n".join(block))))
        prop: str | None = None
        if len(rows) >= 2 and len(rows[0]) == 1 and not rows[0][0].endswith("Result") and "\\" not in rows[0][0]:
            prop, rows = rows[0][0], rows[1:]
        if rows and len(rows[0]) == 1 and "\\" in rows[0][0]:
            tables.append(_matrix_table(prop, rows))
            continue
        if not rows or rows[0][-1] != "Result":
            raise ValueError(f"not a PRISM CSV results block (header {rows[0] if rows else []!r})")
        header = tuple(rows[0])
        tables.append(ResultTable(property=prop, columns=header, rows=tuple(_fit(r, len(header)) for r in rows[1:])))
    return tables


def _matrix_table(prop: str | None, rows: list[list[str]]) -> ResultTable:
    row_name, _, col_name = rows[0][0].partition("\\")
    col_values = rows[1][1:]
    out = []
    for r in rows[2:]:
        for cv, cell in zip(col_values, r[1:]):
            out.append((r[0], cv, cell))
    return ResultTable(property=prop, columns=(row_name, col_name, "Result"), rows=tuple(out))


def parse_results_matrix(text: str) -> list[ResultTable]:
    """``-exportresults F:csv,matrix`` (2 swept constants: rows × columns)."""
    return parse_results_csv(text)


def parse_results_dataframe(text: str) -> list[ResultTable]:
    """``-exportresults F:dataframe``: one table ``Property,<consts>,Result``; split per property."""
    rows = list(csv.reader(io.StringIO(text.strip())))
    if not rows or rows[0][0] != "Property" or rows[0][-1] != "Result":
        raise ValueError("not a PRISM dataframe export (expected header Property,...,Result)")
    header = tuple(rows[0][1:])
    order: list[str] = []
    grouped: dict[str, list[tuple[str, ...]]] = {}
    for r in rows[1:]:
        r2 = _fit(r, len(rows[0]))
        if r2[0] not in grouped:
            order.append(r2[0])
            grouped[r2[0]] = []
        grouped[r2[0]].append(r2[1:])
    return [ResultTable(property=name, columns=header, rows=tuple(grouped[name])) for name in order]


_COMMENT_ROW = re.compile(r"^//\s*RESULT\s*(?:\((?P<consts>[^)]*)\))?\s*:\s*(?P<value>.*)$")


def parse_results_comment(text: str) -> list[ResultTable]:
    """``-exportresults F:comment``: ``// RESULT (N=1): 1`` lines (one property)."""
    rows: list[tuple[str, ...]] = []
    names: tuple[str, ...] | None = None
    for line in text.splitlines():
        if not line.strip():
            continue
        m = _COMMENT_ROW.match(line.strip())
        if not m:
            raise ValueError(f"not a PRISM comment export line: {line!r}")
        pairs = [p.partition("=") for p in (m.group("consts") or "").split(",") if p.strip()]
        these = tuple(p[0].strip() for p in pairs)
        if names is None:
            names = these
        elif names != these:
            raise ValueError("comment export mixes constant sets")
        rows.append(tuple(p[2].strip() for p in pairs) + (m.group("value").strip(),))
    return [ResultTable(property=None, columns=(names or ()) + ("Result",), rows=tuple(rows))]


def parse_results_text(text: str) -> list[ResultTable]:
    """Default ``-exportresults F`` layout: ``<prop>:`` then tab-separated header and rows."""
    tables: list[ResultTable] = []
    for block in _blocks(text):
        prop = None
        if block[0].endswith(":") and "\t" not in block[0]:
            prop, block = block[0][:-1], block[1:]
        rows = [line.split("\t") for line in block]
        if not rows or rows[0][-1] != "Result":
            raise ValueError("not a PRISM text results block")
        header = tuple(rows[0])
        tables.append(ResultTable(property=prop, columns=header, rows=tuple(_fit(r, len(header)) for r in rows[1:])))
    return tables
