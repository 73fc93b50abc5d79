"""PRISM's stdout and CSV export combined into one :class:`CheckRun` per constant binding."""

from __future__ import annotations

__all__ = ["NO_RESULT", "combine_prism_output", "located", "unsupported_message"]

import re
from collections.abc import Mapping, Sequence
from dataclasses import replace

from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult, undeclared_label
from generator.engines.prism.results import PrismValue, ResultTable, parse_prism_value
from generator.engines.prism.stdout import PrismStdout, StdoutBlock, constants_close, constants_match, normalised_text
from generator.props.files import NamedProperty

# PRISM's own words for "this engine cannot do that" (e.g. -exact has no bounded until, no
# R[C<=k] or R[I=k], no filter(max, ...)): such errors are UNSUPPORTED, not failures.
_UNSUPPORTED = re.compile(r"not supported|not yet (handle|supported)|not implemented|does not support", re.I)


NO_RESULT = "PRISM reported no result for this property"
_UNDECLARED_LABEL = re.compile(r'Undeclared label \(""(.+?)"", line \d+, column \d+\)\.?$')


def located(prop: NamedProperty, error: str) -> str:
    """PRISM's "Undeclared label" at the label's place in the user's file (PRISM counts
    lines in the property file hrc wrote for it)."""
    label = _UNDECLARED_LABEL.match(error)
    return undeclared_label(prop, label.group(1)) if label is not None else error


def unsupported_message(error: str) -> str:
    """PRISM's error text, prefixed with UNSUPPORTED when PRISM says it lacks the feature."""
    if error.startswith(UNSUPPORTED) or not _UNSUPPORTED.search(error):
        return error
    return f"{UNSUPPORTED}PRISM: {error}"


def _full_precision(cell: PrismValue | None, logged: PrismValue | None) -> PrismValue | None:
    """The CSV export prints about 12 significant digits, the log's ``Result:`` all 17: take
    the log's value when it is the same number (agrees to 1e-9 relative), else the CSV's."""
    if cell is None or logged is None:
        return cell if cell is not None else logged
    a, b = cell.value, logged.value
    if isinstance(a, float) and isinstance(b, float) and not isinstance(a, bool) and not isinstance(b, bool):
        if a == b or abs(a - b) <= 1e-9 * max(abs(a), abs(b)):
            return replace(logged, exact=cell.exact or logged.exact)
    return cell


def _table_index(table: ResultTable, stdout: PrismStdout, checked: Sequence[int], used: set[int]) -> int | None:
    if table.property is None:
        return checked[0] if len(checked) == 1 else None
    m = re.fullmatch(r"Property_(\d+)", table.property)
    if m and not any(normalised_text(p) == normalised_text(table.property) for p in stdout.properties):
        return int(m.group(1))
    for j, p in enumerate(stdout.properties, start=1):
        if j not in used and normalised_text(p) == normalised_text(table.property):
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
            results.append(
                _one_result(
                    prop,
                    j,
                    pos,
                    binding,
                    by_index.get(j),
                    blocks_of.get(j, []),
                    len(bindings),
                    exact=exact,
                    is_pomdp=is_pomdp,
                    fatal=stdout.errors,
                )
            )
        info = next((m for m in stdout.models if constants_match(m.model_constants, binding)), None)
        if info is None and len(stdout.models) == 1:
            info = stdout.models[0]
        runs.append(
            CheckRun(
                engine="prism",
                engine_version=engine_version or f"PRISM {stdout.version or '?'}",
                constants=dict(binding),
                states=info.states if info else None,
                transitions=info.transitions if info else None,
                choices=info.choices if info else None,
                observations=info.observations if info else None,
                build_seconds=info.build_seconds or 0.0 if info else 0.0,
                results=tuple(results),
                model_type=(info.type if info and info.type else stdout.model_type),
                notes=tuple(f"PRISM warning: {w}" for w in stdout.warnings),
            )
        )
    return runs


def _one_result(
    prop: NamedProperty,
    j: int,
    pos: int,
    binding: Mapping[str, object],
    table: ResultTable | None,
    blocks: Sequence[StdoutBlock],
    n_bindings: int,
    *,
    exact: bool,
    is_pomdp: bool,
    fatal: Sequence[str],
) -> PropertyResult:
    cell: PrismValue | None = None
    if table is not None:
        names = table.constant_names()
        for row in table.rows:
            if all(n in binding and constants_close(v, binding[n]) for n, v in zip(names, row[:-1])) and (
                set(names) <= set(binding) or not names
            ):
                cell = parse_prism_value(row[-1])
                break
    block = None
    for b in blocks:
        if b.model_constants is not None and constants_match(b.model_constants + b.property_constants, binding):
            block = b
            break
    if block is None and len(blocks) == n_bindings:  # position fallback (header-less errors)
        block = blocks[pos]
    pv = _full_precision(cell, block.result if block is not None else None)
    error = (cell.error if cell is not None and cell.error else None) or (block.error if block is not None else None)
    seconds = block.seconds if block is not None and block.seconds is not None else 0.0
    base = {"name": prop.name, "text": prop.text, "seconds": seconds}
    if error is not None and (pv is None or pv.error is not None):
        error = located(prop, error)
        return PropertyResult(
            value=None, exact=None, lower=None, upper=None, kind="numeric", error=unsupported_message(error), **base
        )
    if pv is None:
        why = f" ({fatal[0]})" if fatal else ""
        return PropertyResult(
            value=None, exact=None, lower=None, upper=None, kind="numeric", error=f"{NO_RESULT}{why}", **base
        )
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
        return PropertyResult(
            value=value,
            exact=None,
            lower=lo,
            upper=hi,
            kind="estimate",
            error=None,
            note=f"simulation ±{hw}{conf}" if hw is not None else None,
            **base,
        )
    exact_txt = pv.exact or detail.exact
    if exact and exact_txt is not None:
        return PropertyResult(value=value, exact=exact_txt, lower=value, upper=value, kind="exact", error=None, **base)
    if is_pomdp and block is not None and block.bounds is not None:
        lo, hi = min(block.bounds), max(block.bounds)
        return PropertyResult(value=value, exact=None, lower=lo, upper=hi, kind="pomdp-bounds", error=None, **base)
    note = f"PRISM error estimate ±{detail.plus_minus}" if detail.plus_minus is not None and detail.estimated else None
    return PropertyResult(
        value=value, exact=None, lower=None, upper=None, kind="numeric", error=None, note=note, **base
    )
