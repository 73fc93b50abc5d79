"""PRISM command-line engine, and pure parsers for PRISM's output.

One JVM per model and sweep::

    prism MODEL PROPS -const N=1:5,p=0.1:0.1:0.9 -exportresults OUT.csv:csv -epsilon 1e-10 -maxiters 1000000

PRISM exits 0 even when a property fails, so the ``Error:`` lines of stdout are mapped to
their properties. Values come from the CSV export (structured) and, where the export has
no entry, from stdout's ``Result:`` lines; stdout also gives what the CSV lacks (state
counts, times, POMDP ``Result bounds``, simulation confidence intervals, ``-exact``
fractions). All parsing lives in pure functions (``parse_*``, :func:`combine_prism_output`)
so that it is tested on recorded PRISM output without PRISM installed.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from generator.tolerances import SOLVER_PRECISION, same_float
from generator.props.constants import format_constant_value, parse_value
from generator.errors import EngineError, EngineUnavailable
from generator.props import pctl
from generator.props.files import Declaration, NamedProperty, _identifiers
from generator.engines.base import CheckRun, PropertyResult

PRISM_HINT = "PRISM CLI not found: install PRISM and put `prism` on PATH or set PRISM=/path/to/bin/prism"


class PrismRunError(EngineError):
    """PRISM failed or timed out; carries what it did and said."""

    def __init__(self, message: str, *, command: Sequence[str], stdout: str, stderr: str, returncode: int | None) -> None:
        super().__init__(message)
        self.command = list(command)
        self.stdout = stdout
        self.stderr = stderr
        self.returncode = returncode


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
    return PrismValue(raw=s, value=value, exact=exact if (is_exact or exact is not None) else None,
                      plus_minus=plus_minus, estimated=estimated, confidence=confidence)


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


# --- stdout ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StdoutBlock:
    """One property check (or simulation) in PRISM's log."""

    index: int | None  # 1-based index into the property list
    text: str | None  # header text (None: an error printed without a header)
    mode: str  # "check" | "simulate"
    model_constants: tuple[tuple[str, str], ...] | None  # None: unknown (header-less error)
    property_constants: tuple[tuple[str, str], ...]
    result: PrismValue | None
    bounds: tuple[float, float] | None  # POMDP "Result bounds: [a,b]" (as printed)
    error: str | None
    seconds: float | None
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class ModelInfo:
    model_constants: tuple[tuple[str, str], ...]
    type: str | None
    states: int | None
    initial: int | None
    transitions: int | None
    choices: int | None
    observations: int | None
    build_seconds: float | None


@dataclass(frozen=True)
class PrismStdout:
    version: str | None
    command: str | None
    model_type: str | None
    properties: tuple[str, ...]
    blocks: tuple[StdoutBlock, ...]
    models: tuple[ModelInfo, ...]
    errors: tuple[str, ...]  # errors not tied to a property (fatal ones)
    warnings: tuple[str, ...]


def _norm(text: str) -> str:
    return re.sub(r"\s+", "", pctl.split_name(text.strip())[1])


def _pairs(text: str) -> tuple[tuple[str, str], ...]:
    out = []
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if eq:
            out.append((name.strip(), value.strip()))
    return tuple(out)


@dataclass
class _Open:  # mutable while parsing
    index: int | None
    text: str | None
    mode: str
    model_constants: tuple[tuple[str, str], ...] | None
    property_constants: tuple[tuple[str, str], ...] = ()
    result: PrismValue | None = None
    bounds: tuple[float, float] | None = None
    error: str | None = None
    seconds: float | None = None
    warnings: list[str] = field(default_factory=list)

    def freeze(self) -> StdoutBlock:
        # a block with a header always has known model constants (none printed = none)
        consts = self.model_constants if self.model_constants is not None or self.text is None else ()
        return StdoutBlock(index=self.index, text=self.text, mode=self.mode, model_constants=consts,
                           property_constants=self.property_constants, result=self.result, bounds=self.bounds,
                           error=self.error, seconds=self.seconds, warnings=tuple(self.warnings))


@dataclass
class _OpenModel:
    model_constants: tuple[tuple[str, str], ...]
    type: str | None = None
    states: int | None = None
    initial: int | None = None
    transitions: int | None = None
    choices: int | None = None
    observations: int | None = None
    build_seconds: float | None = None


def parse_prism_stdout(text: str, *, exit_code: int = 0) -> PrismStdout:
    """Parse PRISM's log. With a non-zero ``exit_code`` the last ``Error:`` is fatal (global);
    with exit code 0 every ``Error:`` belongs to a property: the open one, or, when PRISM
    printed none (e.g. simulation method errors), the next property in order."""
    lines = text.splitlines()
    version = command = model_type = None
    properties: list[str] = []
    blocks: list[_Open] = []
    models: list[_OpenModel] = []
    errors: list[str] = []
    warnings: list[str] = []
    current: _Open | None = None
    model: _OpenModel | None = None
    model_constants: tuple[tuple[str, str], ...] = ()
    last_done = 0
    in_list = False
    error_lines = [i for i, ln in enumerate(lines) if ln.startswith("Error:")]
    fatal_line = error_lines[-1] if exit_code != 0 and error_lines else None

    def find_index(header: str) -> int | None:
        if not properties:
            return None
        n = len(properties)
        for k in range(n):
            j = (last_done + k) % n  # start after the last finished property, cyclically
            if _norm(properties[j]) == _norm(header):
                return j + 1
        return None

    for i, line in enumerate(lines):
        s = line.strip()
        if in_list:
            m = re.match(r"^\((\d+)\)\s+(.*)$", s)
            if m:
                properties.append(m.group(2))
                continue
            in_list = False
        if s.startswith("Version:") and version is None:
            version = s.partition(":")[2].strip()
        elif s.startswith("Command line:") and command is None:
            command = s.partition(":")[2].strip()
        elif re.match(r"^\d+ propert(y|ies):$", s):
            in_list = True
        elif s.startswith("Model checking:") or s.startswith("Simulating:"):
            header = s.partition(":")[2].strip()
            current = _Open(index=find_index(header), text=header,
                            mode="simulate" if s.startswith("Simulating") else "check", model_constants=None)
            blocks.append(current)
        elif s.startswith("Model constants:"):
            model_constants = _pairs(s.partition(":")[2])
            if current is not None and current.result is None and current.error is None and current.model_constants is None:
                current.model_constants = model_constants
        elif s.startswith("Property constants:") and current is not None:
            current.property_constants = _pairs(s.partition(":")[2])
        elif s.startswith("Building model"):
            model = _OpenModel(model_constants=model_constants)
            models.append(model)
        elif s.startswith("Type:"):
            t = s.partition(":")[2].strip()
            if model is not None and model.type is None:
                model.type = t
            elif model_type is None:
                model_type = t
        elif s.startswith("States:") and model is not None:
            m = re.match(r"States:\s+(\d+)(?:\s+\((\d+) initial\))?", s)
            if m:
                model.states = int(m.group(1))
                model.initial = int(m.group(2)) if m.group(2) else None
        elif s.startswith("Transitions:") and model is not None:
            model.transitions = int(s.split()[1])
        elif s.startswith("Choices:") and model is not None:
            model.choices = int(s.split()[1])
        elif s.startswith("Obs/unobs:") and model is not None:
            model.observations = int(s.split()[1].split("/")[0])
        elif s.startswith("Time for model construction:") and model is not None:
            model.build_seconds = float(s.split(":")[1].split()[0])
        elif s.startswith("Time for model checking:") and current is not None:
            current.seconds = float(s.split(":")[1].split()[0])
        elif s.startswith("Result bounds:") and current is not None:
            m = re.search(r"\[([^,\]]+),([^\]]+)\]", s)
            if m:
                current.bounds = (float(m.group(1)), float(m.group(2)))
        elif s.startswith("Result:") and current is not None and current.result is None:
            current.result = parse_prism_value(s.partition(":")[2])
            last_done = current.index or last_done
            current = None
        elif s.startswith("Warning:"):
            w = s.partition(":")[2].strip()
            if current is not None:
                current.warnings.append(w)
            if w not in warnings:
                warnings.append(w)
        elif s.startswith("Error:"):
            msg = s.partition(":")[2].strip()
            if i == fatal_line:
                errors.append(msg)
            elif current is not None and current.result is None and current.error is None:
                current.error = msg
                last_done = current.index or last_done
                current = None
            elif properties:
                index = last_done % len(properties) + 1
                wrapped = index <= last_done
                blocks.append(_Open(index=index, text=None, mode=blocks[-1].mode if blocks else "check",
                                    model_constants=None if wrapped else model_constants, error=msg))
                last_done = index
            else:
                errors.append(msg)
    return PrismStdout(version=version, command=command, model_type=model_type, properties=tuple(properties),
                       blocks=tuple(b.freeze() for b in blocks),
                       models=tuple(ModelInfo(model_constants=m.model_constants, type=m.type, states=m.states,
                                              initial=m.initial, transitions=m.transitions, choices=m.choices,
                                              observations=m.observations, build_seconds=m.build_seconds)
                                    for m in models),
                       errors=tuple(errors), warnings=tuple(warnings))


# --- combining stdout and CSV into CheckRuns -----------------------------------------------------


def _close(a: object, b: object) -> bool:
    """Constant values as PRISM prints them (doubles such as 0.30000000000000004) vs ours."""
    try:
        va = parse_value(a) if isinstance(a, str) else a
        vb = parse_value(b) if isinstance(b, str) else b
    except ValueError:
        return str(a) == str(b)
    if isinstance(va, bool) or isinstance(vb, bool):
        return va is vb or (isinstance(va, bool) and isinstance(vb, bool) and va == vb)
    fa, fb = float(va), float(vb)  # type: ignore[arg-type]
    return same_float(fa, fb)


def _matches(pairs: Sequence[tuple[str, str]], binding: Mapping[str, object]) -> bool:
    return all(name in binding and _close(value, binding[name]) for name, value in pairs)


def _table_index(table: ResultTable, stdout: PrismStdout, checked: Sequence[int], used: set[int]) -> int | None:
    if table.property is None:
        return checked[0] if len(checked) == 1 else None
    m = re.fullmatch(r"Property_(\d+)", table.property)
    if m and not any(_norm(p) == _norm(table.property) for p in stdout.properties):
        return int(m.group(1))
    for j, p in enumerate(stdout.properties, start=1):
        if j not in used and _norm(p) == _norm(table.property):
            return j
    return None


def combine_prism_output(
    *,
    properties: Sequence[NamedProperty],
    bindings: Sequence[Mapping[str, object]],
    stdout: PrismStdout,
    tables: Sequence[ResultTable] = (),
    indices: Sequence[int] | None = None,
    exact: bool = False,
    engine_version: str | None = None,
) -> list[CheckRun]:
    """One CheckRun per binding. ``indices`` are PRISM's 1-based property numbers for
    ``properties`` (default 1..n, i.e. the property file PRISM read was exactly these)."""
    idx = list(indices) if indices is not None else list(range(1, len(properties) + 1))
    checked = sorted({b.index for b in stdout.blocks if b.index is not None})
    by_index: dict[int, ResultTable] = {}
    for t in tables:
        j = _table_index(t, stdout, checked, set(by_index))
        if j is not None:
            by_index[j] = t
    blocks_of: dict[int, list[StdoutBlock]] = {}
    for b in stdout.blocks:
        if b.index is not None:
            blocks_of.setdefault(b.index, []).append(b)
    is_pomdp = (stdout.model_type or "").upper() == "POMDP"
    runs: list[CheckRun] = []
    for pos, binding in enumerate(bindings):
        results: list[PropertyResult] = []
        for prop, j in zip(properties, idx):
            results.append(_one_result(prop, j, pos, binding, by_index.get(j), blocks_of.get(j, []), len(bindings),
                                       exact=exact, is_pomdp=is_pomdp, fatal=stdout.errors))
        info = next((m for m in stdout.models if _matches(m.model_constants, binding)), None)
        if info is None and len(stdout.models) == 1:
            info = stdout.models[0]
        runs.append(CheckRun(
            engine="prism", engine_version=engine_version or f"PRISM {stdout.version or '?'}", constants=dict(binding),
            states=info.states if info else None, transitions=info.transitions if info else None,
            choices=info.choices if info else None, observations=info.observations if info else None,
            build_seconds=info.build_seconds or 0.0 if info else 0.0, results=tuple(results),
            model_type=(info.type if info and info.type else stdout.model_type),
            notes=tuple(f"PRISM warning: {w}" for w in stdout.warnings),
        ))
    return runs


def _one_result(
    prop: NamedProperty, j: int, pos: int, binding: Mapping[str, object], table: ResultTable | None,
    blocks: Sequence[StdoutBlock], n_bindings: int, *, exact: bool, is_pomdp: bool, fatal: Sequence[str],
) -> PropertyResult:
    cell: PrismValue | None = None
    if table is not None:
        names = table.constant_names()
        for row in table.rows:
            if all(n in binding and _close(v, binding[n]) for n, v in zip(names, row[:-1])) and (
                set(names) <= set(binding) or not names
            ):
                cell = parse_prism_value(row[-1])
                break
    block = None
    for b in blocks:
        if b.model_constants is not None and _matches(b.model_constants + b.property_constants, binding):
            block = b
            break
    if block is None and len(blocks) == n_bindings:  # position fallback (header-less errors)
        block = blocks[pos]
    pv = cell if cell is not None else (block.result if block is not None else None)
    error = (cell.error if cell is not None and cell.error else None) or (block.error if block is not None else None)
    seconds = block.seconds if block is not None and block.seconds is not None else 0.0
    base = {"name": prop.name, "text": prop.text, "seconds": seconds}
    if error is not None and (pv is None or pv.error is not None):
        return PropertyResult(value=None, exact=None, lower=None, upper=None, kind="numeric", error=error, **base)
    if pv is None:
        why = f" ({fatal[0]})" if fatal else ""
        return PropertyResult(value=None, exact=None, lower=None, upper=None, kind="numeric",
                              error=f"PRISM reported no result for this property{why}", **base)
    detail = block.result if block is not None and block.result is not None else pv
    if isinstance(pv.value, bool):
        kind = "estimate" if (block is not None and block.mode == "simulate") else ("exact" if exact else "numeric")
        return PropertyResult(value=pv.value, exact=None, lower=None, upper=None, kind=kind, error=None, **base)
    value = float(pv.value) if pv.value is not None else None
    if block is not None and block.mode == "simulate":
        hw = detail.plus_minus
        lo = value - hw if value is not None and hw is not None else None
        hi = value + hw if value is not None and hw is not None else None
        conf = f"; confidence {detail.confidence}" if detail.confidence is not None else ""
        return PropertyResult(value=value, exact=None, lower=lo, upper=hi, kind="estimate", error=None,
                              note=f"simulation ±{hw}{conf}" if hw is not None else None, **base)
    exact_txt = pv.exact or detail.exact
    if exact and exact_txt is not None:
        return PropertyResult(value=value, exact=exact_txt, lower=value, upper=value, kind="exact", error=None, **base)
    if is_pomdp and block is not None and block.bounds is not None:
        lo, hi = min(block.bounds), max(block.bounds)
        return PropertyResult(value=value, exact=None, lower=lo, upper=hi, kind="pomdp-bounds", error=None, **base)
    note = f"PRISM error estimate ±{detail.plus_minus}" if detail.plus_minus is not None and detail.estimated else None
    return PropertyResult(value=value, exact=None, lower=None, upper=None, kind="numeric", error=None, note=note, **base)


# --- constants → -const ----------------------------------------------------------------------------


def prism_const_specs(bindings: Sequence[Mapping[str, object]]) -> list[tuple[str, list[Mapping[str, object]]]]:
    """``-const`` arguments covering ``bindings``: one range spec when the bindings are a
    product of arithmetic progressions (the usual sweep), else one spec per binding."""
    if not bindings:
        return []
    names = list(bindings[0])
    if all(list(b) == names for b in bindings) and names:
        columns: dict[str, list[object]] = {n: [] for n in names}
        for b in bindings:
            for n in names:
                if not any(_same(b[n], v) for v in columns[n]):
                    columns[n].append(b[n])
        size = math.prod(len(v) for v in columns.values())
        parts = [_progression(n, columns[n]) for n in names]
        if size == len(bindings) and all(p is not None for p in parts):
            return [(",".join(p for p in parts if p is not None), list(bindings))]
    return [(",".join(f"{k}={format_constant_value(v)}" for k, v in b.items()), [b]) for b in bindings]


def _same(a: object, b: object) -> bool:
    return type(a) is type(b) and a == b if isinstance(a, bool) or isinstance(b, bool) else _close(a, b)


def _progression(name: str, values: list[object]) -> str | None:
    if len(values) == 1:
        return f"{name}={format_constant_value(values[0])}"
    if any(isinstance(v, bool) for v in values):
        return None
    try:
        fr = sorted(Fraction(repr(v)) if isinstance(v, float) else Fraction(v) for v in values)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    step = fr[1] - fr[0]
    if step <= 0 or any(fr[k + 1] - fr[k] != step for k in range(len(fr) - 1)):
        return None
    fmt = format_constant_value
    if step == 1:
        return f"{name}={fmt(fr[0])}:{fmt(fr[-1])}"
    return f"{name}={fmt(fr[0])}:{fmt(step)}:{fmt(fr[-1])}"


def _used_declarations(properties: Sequence[NamedProperty]) -> list[Declaration]:
    """The const/label declarations the properties need (PRISM insists on values for every
    undefined constant in the file, used or not, so unused ones are left out)."""
    decls: dict[str, Declaration] = {}
    for p in properties:
        for d in p.declarations:
            decls.setdefault(f"{d.kind}:{d.name}", d)
    texts = [p.text for p in properties]
    needed: set[str] = set()
    changed = True
    while changed:
        changed = False
        pool = " ".join(texts + [decls[k].value or "" for k in needed])
        words = set(_identifiers(pool))
        for key, d in decls.items():
            if key in needed:
                continue
            used = f'"{d.name}"' in pool if d.kind == "label" else d.name in words
            if used:
                needed.add(key)
                changed = True
    return [d for key, d in decls.items() if key in needed]


def write_property_file(path: Path, properties: Sequence[NamedProperty]) -> None:
    """The properties (with the const/label declarations they use) in PRISM syntax."""
    lines = [d.raw for d in _used_declarations(properties)]
    for p in properties:
        lines.append(f'"{p.name}": {p.text}' if p.named else p.text)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


# --- the engine -------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=8)
def _prism_version(executable: str) -> str:
    try:
        out = subprocess.run([executable, "-version"], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise EngineError(f"`{executable} -version` failed: {exc}") from None
    m = re.search(r"PRISM version\s+(\S+)", out.stdout) or re.search(r"Version:\s*(\S+)", out.stdout)
    return f"PRISM {m.group(1)}" if m else f"PRISM ({out.stdout.strip().splitlines()[0] if out.stdout.strip() else '?'})"


@dataclass(frozen=True)
class PrismEngine:
    name: str = "prism"
    executable: str | None = None  # default: $PRISM, then `prism` on PATH
    timeout_seconds: float = 1800.0
    epsilon: float = SOLVER_PRECISION
    max_iters: int = 1_000_000
    simulate: bool = False  # statistical model checking (kind "estimate")
    sim_samples: int = 10_000
    sim_confidence: float = 0.01
    extra_args: tuple[str, ...] = ()

    def _resolve(self) -> str | None:
        for cand in (self.executable, os.environ.get("PRISM"), "prism"):
            if not cand:
                continue
            found = shutil.which(cand)
            if found:
                return found
        return None

    def available(self) -> bool:
        return self._resolve() is not None

    def unavailable_reason(self) -> str:
        return "" if self.available() else PRISM_HINT

    def version(self) -> str:
        exe = self._resolve()
        if exe is None:
            raise EngineUnavailable(PRISM_HINT)
        return _prism_version(exe)

    def command(self, *, model: Path, props_file: Path, spec: str, export: Path, exact: bool) -> list[str]:
        exe = self._resolve()
        if exe is None:
            raise EngineUnavailable(PRISM_HINT)
        cmd = [exe, str(model), str(props_file)]
        if spec:
            cmd += ["-const", spec]
        cmd += ["-exportresults", f"{export}:csv", "-epsilon", repr(self.epsilon), "-maxiters", str(self.max_iters)]
        if exact:
            cmd.append("-exact")
        if self.simulate:
            cmd += ["-sim", "-simmethod", "ci", "-simsamples", str(self.sim_samples), "-simconf", repr(self.sim_confidence)]
        return cmd + list(self.extra_args)

    def check(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        exact: bool = False,
    ) -> CheckRun:
        return self.check_sweep(model=model, properties=properties, bindings=[constants], exact=exact)[0]

    def check_sweep(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool = False,
    ) -> list[CheckRun]:
        model = Path(model).resolve()
        if not model.is_file():
            raise EngineError(f"{model}: model file not found")
        runs: list[CheckRun] = []
        for spec, group in prism_const_specs(bindings):
            runs.extend(self._run(model=model, properties=properties, spec=spec, bindings=group, exact=exact))
        return runs

    def _run(
        self, *, model: Path, properties: Sequence[NamedProperty], spec: str,
        bindings: Sequence[Mapping[str, object]], exact: bool,
    ) -> list[CheckRun]:
        version = self.version()
        with tempfile.TemporaryDirectory(prefix="hrc-prism-") as tmp:
            props_file = Path(tmp) / "props.props"
            export = Path(tmp) / "results.csv"
            write_property_file(props_file, properties)
            cmd = self.command(model=model, props_file=props_file, spec=spec, export=export, exact=exact)
            try:
                proc = subprocess.run(cmd, capture_output=True, text=True, timeout=self.timeout_seconds, cwd=tmp)
            except subprocess.TimeoutExpired as exc:
                out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
                err = exc.stderr.decode() if isinstance(exc.stderr, bytes) else (exc.stderr or "")
                raise PrismRunError(f"{model}: PRISM timed out after {self.timeout_seconds:g} s: {' '.join(cmd)}",
                                    command=cmd, stdout=out, stderr=err, returncode=None) from None
            except OSError as exc:
                raise EngineUnavailable(f"{PRISM_HINT} ({exc})") from None
            parsed = parse_prism_stdout(proc.stdout, exit_code=proc.returncode)
            if proc.returncode != 0 or (parsed.errors and not parsed.blocks):
                first = parsed.errors[0] if parsed.errors else (proc.stderr.strip().splitlines() or ["no message"])[0]
                raise PrismRunError(f"{model}: PRISM failed (exit {proc.returncode}): {first}", command=cmd,
                                    stdout=proc.stdout, stderr=proc.stderr, returncode=proc.returncode)
            tables = parse_results_csv(export.read_text(encoding="utf-8")) if export.is_file() else []
        return combine_prism_output(properties=properties, bindings=bindings, stdout=parsed, tables=tables,
                                    exact=exact, engine_version=version)
