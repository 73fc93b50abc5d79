"""Text, JSON and CSV for an ``hrc check`` report (strings only; the CLI prints them)."""

from __future__ import annotations

__all__ = ["error_lines", "format_json", "format_text", "outcome_line", "results_csv"]

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tabulate import tabulate

from generator.engines.base import CheckRun, PropertyResult, format_bounds, format_result, run_to_json
from generator.engines.crosscheck import Tolerance, compare_runs
from generator.pipeline.check import CheckReport
from generator.pipeline.outcomes import UNSUPPORTED_STATUS, TestOutcome, summary_line
from generator.props.constants import format_binding, format_constant_value
from generator.props.files import NamedProperty


def outcome_line(o: TestOutcome, props_file: Path) -> str:
    where = format_binding(o.constants)
    where = f" ({where})" if where else ""
    if o.source:
        where += f" [{o.source.rsplit('/', 1)[-1]}]"
    eng = f" [{o.engine}]" if o.engine != "-" else ""
    reason = f" - {o.reason}" if o.reason else ""
    if o.status == "SKIP":
        return f"SKIP {props_file}:{o.line} {o.property}{where}: RESULT {o.expected}{reason}"
    if o.status == UNSUPPORTED_STATUS and (
        o.got.startswith("UNSUPPORTED") or o.reason.startswith("unsupported, because")
    ):
        return f"{o.status} {props_file}:{o.line} {o.property}{where}{eng}: expected {o.expected} - {o.reason}"
    return f"{o.status} {props_file}:{o.line} {o.property}{where}{eng}: got {o.got}, expected {o.expected}{reason}"


# --- output --------------------------------------------------------------------------------


def _export_value(r: PropertyResult, *, exact: bool) -> str:
    if r.error is not None:
        return r.error if r.unsupported else f"Error: {r.error}"
    if isinstance(r.value, bool):
        return "true" if r.value else "false"
    if (exact or r.kind == "parametric") and r.exact is not None:
        return r.exact
    if r.value is None:
        lo = f"{r.lower:.15g}" if r.lower is not None else "?"
        hi = f"{r.upper:.15g}" if r.upper is not None else "?"
        return f"[{lo},{hi}]"
    if math.isinf(r.value):
        return "Infinity" if r.value > 0 else "-Infinity"
    return f"{r.value:.15g}"


def results_csv(*, properties: Sequence[NamedProperty], runs: Sequence[CheckRun], exact: bool) -> str:
    """PRISM's ``-exportresults F:csv`` layout: per property ``"<prop>"``, header, rows; a
    blank line between blocks; no property line when there is only one property."""
    blocks: list[str] = []
    names = list(runs[0].constants) if runs else []
    for prop in properties:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        if len(properties) > 1:
            csv.writer(buf, lineterminator="\n", quoting=csv.QUOTE_ALL).writerow([prop.text])
        w.writerow(names + ["Result"])
        for run in runs:
            w.writerow(
                [format_constant_value(run.constants[n]) for n in names]
                + [_export_value(run.result(prop.name), exact=exact)]
            )
        blocks.append(buf.getvalue().rstrip("\n"))
    return "\n\n".join(blocks) + "\n"


def _table(properties: Sequence[NamedProperty], runs_by_engine: Mapping[str, Sequence[CheckRun]], exact: bool) -> str:
    engines = list(runs_by_engine)
    first = runs_by_engine[engines[0]]
    names = list(first[0].constants) if first else []
    single = len(engines) == 1
    headers = ["property", *names] + (["value", "bounds", "kind"] if single else engines)
    rows: list[list[str]] = []
    for prop in properties:
        for i, run in enumerate(first):
            row = [prop.name, *(format_constant_value(run.constants[n]) for n in names)]
            if single:
                r = run.result(prop.name)
                row += [
                    format_result(r, exact=exact),
                    format_bounds(r) if r.kind != "exact" else "",
                    r.kind if r.error is None else "",
                ]
            else:
                row += [format_result(runs_by_engine[e][i].result(prop.name), exact=exact) for e in engines]
            rows.append(row)
    return tabulate(rows, headers=headers, tablefmt="simple", disable_numparse=True)


def _run_header(runs_by_engine: Mapping[str, Sequence[CheckRun]]) -> list[str]:
    lines = []
    for engine, runs in runs_by_engine.items():
        if not runs:
            continue
        r = runs[0]
        sizes = f"{r.states} states, {r.transitions} transitions" if r.states is not None else "size unknown"
        if r.choices is not None:
            sizes += f", {r.choices} choices"
        if r.observations is not None:
            sizes += f", {r.observations} observations"
        more = f" (first of {len(runs)} constant settings)" if len(runs) > 1 else ""
        lines.append(f"{engine}: {r.engine_version}; {r.model_type or '?'} with {sizes}{more}")
    return lines


def format_text(report: CheckReport) -> str:
    req = report.request
    lines: list[str] = []
    for note in report.notes:
        lines.append(f"note: {note}")
    for c in report.configs:
        if len(report.configs) > 1 or c.options.source:
            lines.append(
                f"== run {c.options.source or 'command line'}: {c.options.describe()}"
                + (f" (ignored: {' '.join(c.options.ignored)})" if c.options.ignored else "")
            )
        if c.error:
            lines.append(f"note: the run failed: {c.error}")
        lines.extend(_run_header(c.runs_by_engine))
        if c.runs_by_engine and all(c.runs_by_engine.values()):
            lines.append(_table(c.properties, c.runs_by_engine, c.options.exact or bool(req.parametric)))
        for eng, runs in c.runs_by_engine.items():
            for run in runs:
                for r in run.results:
                    if r.note:
                        where = format_binding(run.constants)
                        lines.append(f"note: {r.name}{f' ({where})' if where else ''} [{eng}]: {r.note}")
    if req.test:
        lines.append("")
        for o in report.outcomes:
            lines.append(outcome_line(o, req.props))
        skipped = report.skipped()
        for o in skipped:
            lines.append(outcome_line(o, req.props))
        if skipped:
            lines.append(f"{len(skipped)} RESULT annotation(s) skipped (constants not in this run; not counted)")
        lines.append(summary_line(report.outcomes))
    return "\n".join(lines) + "\n"


def format_json(report: CheckReport) -> str:
    req = report.request
    doc: dict[str, Any] = {"model": str(req.model), "properties_file": str(req.props)}
    first = report.configs[0] if report.configs else None
    if first is not None:
        doc["runs"] = {eng: [run_to_json(r) for r in runs] for eng, runs in first.runs_by_engine.items()}
        if len(first.runs_by_engine) > 1:
            doc["cross_check"] = [
                cc.to_json()
                for cc in compare_runs(
                    first.runs_by_engine, tolerance=Tolerance(rel=req.tol, abs=req.tol * 1e-3)
                ).comparisons
            ]
    if len(report.configs) > 1:
        doc["configurations"] = [
            {
                "source": c.options.source,
                "options": c.options.describe(),
                "error": c.error,
                "runs": {eng: [run_to_json(r) for r in runs] for eng, runs in c.runs_by_engine.items()},
            }
            for c in report.configs
        ]
    if req.test:
        doc["tests"] = [
            {
                "status": o.status,
                "property": o.property,
                "line": o.line,
                "engine": o.engine,
                "source": o.source,
                "constants": format_binding(o.constants),
                "expected": o.expected,
                "got": o.got,
                "reason": o.reason,
            }
            for o in report.outcomes + report.skipped()
        ]
        doc["summary"] = summary_line(report.outcomes)
    return json.dumps(doc, indent=2) + "\n"


def error_lines(report: CheckReport) -> list[str]:
    """One line per property error not already shown as a test line, and per mismatch."""
    req = report.request
    tested = {(o.property, o.engine) for o in report.outcomes}
    out = [f"hrc check: error: {c.mismatch}" for c in report.configs if c.mismatch]
    for eng, run, r in report.errored():
        if req.test and (r.name, eng) in tested:
            continue
        where = format_binding(run.constants)
        out.append(f"hrc check: error: {req.props}: {r.name}{f' ({where})' if where else ''} [{eng}]: {r.error}")
    return out
