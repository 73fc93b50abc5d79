"""``hrc check MODEL PROPS``: check a PRISM model against a property file.

    hrc check MODEL PROPS [--const SPEC] [--engine storm|prism|both] [--exact]
              [--prop NAME ...] [--json] [--export results.csv] [--test] [--tol 1e-5]

Prints a table property × constants → value (exact fractions with ``--exact``).
``--export`` writes PRISM's CSV results layout (as ``prism -exportresults F:csv``).
``--test`` works like ``prism -test``: every applicable ``// RESULT`` annotation is
checked (relative tolerance ``--tol``) and reported as one ``PASS``/``FAIL``/``UNSUPPORTED``
line; the last line is ``N passed, N failed, N unsupported``. ``RESULT: ?`` is counted as
unsupported (nothing to compare). Annotations whose constants are not in this run are
listed as ``SKIP`` and not counted.

Exit codes: 0 ok; 1 a test failed, a property errored or the engines disagree;
2 bad input (one ``hrc check: error: ...`` line on stderr).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, TextIO

from generator.props.constants import SYNTAX_HINT, format_binding, format_constant_value, parse_constant_ranges, parse_constant_spec, suggest_value
from generator.engines.base import CheckRun, Engine, PropertyResult, format_bounds, format_result, run_to_json
from generator.engines.crosscheck import compare_runs, cross_check
from generator.engines.prism import PrismEngine
from generator.engines.storm import StormEngine, load_program, program_constants, reference_problems
from generator.errors import CrossCheckMismatch, HrcError
from generator.props.files import NamedProperty, ResultAnnotation, read_property_file, select_properties

PASS, FAIL, UNSUPPORTED_STATUS = "PASS", "FAIL", "UNSUPPORTED"


def add_check_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, help="PRISM model file (.pm, .nm, .sm, .pomdp, ...)")
    parser.add_argument("props", type=Path, help="PRISM property file")
    parser.add_argument("--const", action="append", default=[], metavar="SPEC",
                        help="undefined constants, PRISM syntax: N=3,p=0.1:0.1:0.9,T=0:4 (repeatable)")
    parser.add_argument("--engine", choices=("storm", "prism", "both"), default="storm",
                        help="model checker (both: run both and cross-check)")
    parser.add_argument("--exact", action="store_true", help="exact rational arithmetic; fractions in the output")
    parser.add_argument("--prop", action="append", default=[], metavar="NAME",
                        help="check only these properties (name or 1-based index; repeatable or comma-separated)")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    parser.add_argument("--export", type=Path, metavar="results.csv", help="write results in PRISM's CSV layout")
    parser.add_argument("--test", action="store_true", help="check the // RESULT annotations, like prism -test")
    parser.add_argument("--tol", type=float, default=1e-5, help="relative tolerance for --test and cross-checks (default 1e-5)")
    parser.add_argument("--parametric", metavar="NAMES", default=None,
                        help="leave these double constants open (comma-separated, e.g. p) and print "
                             "exact rational functions of them (stormpy's parametric engine; small models)")


# --- RESULT tests --------------------------------------------------------------------------


@dataclass(frozen=True)
class TestOutcome:
    status: str  # PASS | FAIL | UNSUPPORTED | SKIP
    property: str
    line: int
    engine: str
    constants: dict[str, Any]
    expected: str
    got: str
    reason: str = ""


def _close(v: float, e: float, tol: float) -> bool:
    if math.isinf(e) or math.isinf(v):
        return v == e
    if e == 0:
        return abs(v) <= tol
    return abs(v - e) <= tol * abs(e)


def evaluate_annotation(result: PropertyResult, annot: ResultAnnotation, *, tol: float, exact: bool = False) -> tuple[str, str]:
    """(status, reason) of one RESULT annotation against one result."""
    if annot.kind == "unknown":
        return UNSUPPORTED_STATUS, "RESULT ? has no expected value (not checked)"
    if result.error is not None:
        if annot.kind == "error":
            if not annot.error or annot.error.lower() in result.error.lower():
                return PASS, "error as expected"
            return PASS, f"error as expected (message differs from {annot.error!r})"
        if result.unsupported:
            return UNSUPPORTED_STATUS, result.error
        return FAIL, f"engine error: {result.error}"
    if annot.kind == "error":
        return FAIL, "expected an error"
    if annot.kind == "bool":
        if not isinstance(result.value, bool):
            return FAIL, "expected a Boolean"
        return (PASS, "") if result.value == annot.boolean else (FAIL, "")
    if isinstance(result.value, bool):
        return FAIL, "got a Boolean, expected a number"
    lo, hi = result.lower, result.upper
    v = float(result.value) if result.value is not None else None
    if annot.kind == "interval":
        assert annot.lower is not None and annot.upper is not None
        elo, ehi = float(annot.lower), float(annot.upper)
        slack = tol * max(abs(elo), abs(ehi), 1e-300)
        points = [x for x in ((lo, hi) if result.kind.startswith("pomdp") else (v if v is not None else lo, v if v is not None else hi)) if x is not None]
        if any(x < elo - slack or x > ehi + slack for x in points):
            return FAIL, "outside the interval"
        if len(points) < 2:
            return UNSUPPORTED_STATUS, "inconclusive: only one POMDP bound is known"
        return PASS, ""
    e = annot.number
    assert e is not None
    ef = float(e)
    if exact and result.exact is not None and isinstance(e, Fraction):
        try:
            got = Fraction(result.exact)
        except (ValueError, ZeroDivisionError):
            got = None
        if got is not None and got == e:
            return PASS, "exactly equal"
        if v is not None and _close(v, ef, tol):
            return PASS, "within tolerance (not exactly equal)"
        return FAIL, ""
    if v is not None and _close(v, ef, tol):
        return PASS, ""
    slack = tol * abs(ef) if ef != 0 else tol
    if lo is not None and hi is not None and lo - slack <= ef <= hi + slack:
        if result.kind.startswith("pomdp") and v is None:
            if _close(lo, ef, tol) and _close(hi, ef, tol):
                return PASS, "both POMDP bounds match"
            return UNSUPPORTED_STATUS, f"inconclusive: POMDP bounds {format_bounds(result)} contain {annot.text} but are wider than the tolerance"
        if result.kind == "sound-bounds":
            return PASS, "inside Storm's sound bounds"
    if result.kind in ("pomdp-lower", "pomdp-upper") and v is None:
        bound = lo if lo is not None else hi
        assert bound is not None
        consistent = (ef >= bound - slack) if lo is not None else (ef <= bound + slack)
        if consistent:
            return UNSUPPORTED_STATUS, f"inconclusive: only a POMDP {'lower' if lo is not None else 'upper'} bound {bound:.6g}"
    return FAIL, ""


def run_tests(
    *, properties: Sequence[NamedProperty], runs_by_engine: Mapping[str, Sequence[CheckRun]], tol: float, exact: bool
) -> list[TestOutcome]:
    outcomes: list[TestOutcome] = []
    used: set[tuple[str, int]] = set()
    for engine, runs in runs_by_engine.items():
        for prop in properties:
            for run in runs:
                specific = [a for a in prop.results if a.constants and a.applies_to(run.constants)]
                chosen = specific or [a for a in prop.results if not a.constants]
                try:
                    result = run.result(prop.name)
                except KeyError:
                    continue
                for a in chosen:
                    used.add((prop.name, a.line))
                    status, reason = evaluate_annotation(result, a, tol=tol, exact=exact)
                    outcomes.append(TestOutcome(status=status, property=prop.name, line=a.line, engine=engine,
                                                constants=dict(run.constants), expected=a.text,
                                                got=format_result(result, exact=exact), reason=reason))
    for prop in properties:
        for a in prop.results:
            if (prop.name, a.line) not in used:
                outcomes.append(TestOutcome(status="SKIP", property=prop.name, line=a.line, engine="-", constants=dict(a.constants),
                                            expected=a.text, got="-", reason="its constants are not in this run"))
    return outcomes


def summary_line(outcomes: Sequence[TestOutcome]) -> str:
    n = {s: sum(1 for o in outcomes if o.status == s) for s in (PASS, FAIL, UNSUPPORTED_STATUS)}
    return f"{n[PASS]} passed, {n[FAIL]} failed, {n[UNSUPPORTED_STATUS]} unsupported"


def _outcome_line(o: TestOutcome, props_file: Path) -> str:
    where = format_binding(o.constants)
    where = f" ({where})" if where else ""
    eng = f" [{o.engine}]" if o.engine != "-" else ""
    reason = f" - {o.reason}" if o.reason else ""
    if o.status == "SKIP":
        return f"SKIP {props_file}:{o.line} {o.property}{where}: RESULT {o.expected}{reason}"
    if o.status == UNSUPPORTED_STATUS and o.got.startswith("UNSUPPORTED"):
        return f"{o.status} {props_file}:{o.line} {o.property}{where}{eng}: expected {o.expected} - {o.reason.removeprefix('UNSUPPORTED: ')}"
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
            w.writerow([format_constant_value(run.constants[n]) for n in names] + [_export_value(run.result(prop.name), exact=exact)])
        blocks.append(buf.getvalue().rstrip("\n"))
    return "\n\n".join(blocks) + "\n"


def _table(properties: Sequence[NamedProperty], runs_by_engine: Mapping[str, Sequence[CheckRun]], exact: bool) -> str:
    from tabulate import tabulate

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
                row += [format_result(r, exact=exact), format_bounds(r) if r.kind != "exact" else "", r.kind if r.error is None else ""]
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


# --- the command ---------------------------------------------------------------------------


def _text(path: Any) -> str:
    try:
        return Path(path).read_text()
    except (OSError, TypeError):
        return ""


def _constant_bindings(args: argparse.Namespace, program: Any, properties: Sequence[NamedProperty]) -> list[dict[str, Any]]:
    spec = ",".join(s for s in args.const if s.strip())
    ranges = parse_constant_ranges(spec)  # HrcError with the syntax on bad input
    infos = program_constants(program)
    undefined_model = [c for c in infos if not c.defined]
    defined_model = {c.name for c in infos if c.defined}
    prop_consts: dict[str, str] = {}
    for p in properties:
        for d in p.undefined_constants():
            prop_consts.setdefault(d.name, d.type or "int")
    known = {c.name: c.type for c in undefined_model} | prop_consts
    decls = {d.name: d for p in properties for d in p.declarations if d.kind == "const"}
    for r in ranges:
        if r.name in defined_model:
            raise HrcError(f"--const {r.text}: constant {r.name} is already defined in {args.model}; only undefined constants can be set")
        if r.name in decls and decls[r.name].value is not None:
            raise HrcError(f"--const {r.text}: constant {r.name} is already defined in {args.props}:{decls[r.name].line}; only undefined constants can be set")
        if r.name not in known and r.name not in decls:
            listing = ", ".join(f"{n} ({t})" for n, t in known.items()) or "none"
            raise HrcError(f"--const {r.text}: unknown constant {r.name!r}; the undefined constants are: {listing}")
    given = {r.name for r in ranges} | set(_parametric_names(args))
    missing = [(n, t) for n, t in known.items() if n not in given]
    if missing:
        n, t = missing[0]
        where = args.model if n in {c.name for c in undefined_model} else args.props
        others = f" (also undefined: {', '.join(m for m, _ in missing[1:])})" if len(missing) > 1 else ""
        example = suggest_value(n, t, _text(where))   # inside the range the model uses
        raise HrcError(f"{where}: undefined constant {n} ({t}) needs a value: --const {n}={example}{others}; {SYNTAX_HINT}")
    order = [c.name for c in undefined_model if c.name not in _parametric_names(args)] + list(prop_consts)
    return parse_constant_spec(spec, order=order)


def _parametric_names(args: argparse.Namespace) -> list[str]:
    raw = getattr(args, "parametric", None) or ""
    return [n.strip() for n in raw.split(",") if n.strip()]


def _engines(choice: str) -> list[Engine]:
    names = ["storm", "prism"] if choice == "both" else [choice]
    engines: list[Engine] = []
    for n in names:
        e: Engine = StormEngine() if n == "storm" else PrismEngine()
        if not e.available():
            raise HrcError(f"--engine {choice}: {e.unavailable_reason()}")
        engines.append(e)
    return engines


def _execute(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    model: Path = args.model
    if not model.is_file():
        raise HrcError(f"{model}: model file not found")
    program = load_program(model)
    pfile = read_property_file(path=args.props, program=program)
    names = [n.strip() for item in args.prop for n in item.split(",") if n.strip()]
    properties = select_properties(pfile.properties, names)
    problems = reference_problems(program, properties)
    if problems:
        prop, msg = problems[0]
        raise HrcError(f"{args.props}:{prop.line}: property {prop.name}: {msg}")
    bindings = _constant_bindings(args, program, properties)
    if _parametric_names(args):
        if args.engine != "storm" or args.test:
            raise HrcError("--parametric: only with --engine storm and without --test")
        from generator.engines.storm import StormEngine

        eng = StormEngine()
        runs = [eng.check_parametric(model=model, properties=properties, constants=b,
                                     parameters=_parametric_names(args)) for b in bindings]
        runs_by_engine = {eng.name: runs}
        if args.json:
            out.write(json.dumps({"model": str(model), "properties_file": str(args.props),
                                  "runs": {eng.name: [run_to_json(r) for r in runs]}}, indent=2) + "\n")
        else:
            for line in _run_header(runs_by_engine):
                out.write(line + "\n")
            out.write(_table(properties, runs_by_engine, True) + "\n")
        return 1 if any(r.error and not r.unsupported for run in runs for r in run.results) else 0
    engines = _engines(args.engine)

    mismatch: CrossCheckMismatch | None = None
    if len(engines) > 1:
        try:
            runs_by_engine = cross_check(engines=engines, model=model, properties=properties, bindings=bindings,
                                         exact=args.exact, rel_tol=args.tol, abs_tol=args.tol * 1e-3)
        except CrossCheckMismatch as exc:
            mismatch = exc
            runs_by_engine = exc.runs  # type: ignore[attr-defined]
    else:
        e = engines[0]
        runs_by_engine = {e.name: e.check_sweep(model=model, properties=properties, bindings=bindings, exact=args.exact)}

    outcomes = run_tests(properties=properties, runs_by_engine=runs_by_engine, tol=args.tol, exact=args.exact) if args.test else []
    errored = [(eng, run, r) for eng, runs in runs_by_engine.items() for run in runs for r in run.results
               if r.error is not None and not r.unsupported]

    if args.export is not None:
        primary = next(iter(runs_by_engine.values()))
        try:
            args.export.write_text(results_csv(properties=properties, runs=primary, exact=args.exact), encoding="utf-8")
        except OSError as exc:
            raise HrcError(f"--export {args.export}: cannot write: {exc}") from None

    if args.json:
        doc: dict[str, Any] = {
            "model": str(model), "properties_file": str(args.props),
            "runs": {eng: [run_to_json(r) for r in runs] for eng, runs in runs_by_engine.items()},
        }
        if len(runs_by_engine) > 1:
            doc["cross_check"] = [
                {"property": c.property, "constants": format_binding(c.constants), "status": c.status,
                 "values": dict(c.values), "reason": c.reason}
                for c in compare_runs(runs_by_engine, rel_tol=args.tol, abs_tol=args.tol * 1e-3)
            ]
        if args.test:
            doc["tests"] = [
                {"status": o.status, "property": o.property, "line": o.line, "engine": o.engine,
                 "constants": format_binding(o.constants), "expected": o.expected, "got": o.got, "reason": o.reason}
                for o in outcomes
            ]
            doc["summary"] = summary_line(outcomes)
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        for line in _run_header(runs_by_engine):
            out.write(line + "\n")
        for note in pfile.notes:
            out.write(f"note: {note}\n")
        out.write(_table(properties, runs_by_engine, args.exact) + "\n")
        for eng, runs in runs_by_engine.items():
            for run in runs:
                for r in run.results:
                    if r.note:
                        where = format_binding(run.constants)
                        out.write(f"note: {r.name}{f' ({where})' if where else ''} [{eng}]: {r.note}\n")
        if args.test:
            out.write("\n")
            skipped = [o for o in outcomes if o.status == "SKIP"]
            for o in outcomes:
                if o.status != "SKIP":
                    out.write(_outcome_line(o, args.props) + "\n")
            for o in skipped:
                out.write(_outcome_line(o, args.props) + "\n")
            if skipped:
                out.write(f"{len(skipped)} RESULT annotation(s) skipped (constants not in this run; not counted)\n")
            out.write(summary_line(outcomes) + "\n")

    if mismatch is not None:
        err.write(f"hrc check: error: {mismatch}\n")
    for eng, run, r in errored:
        if args.test and any(o.property == r.name and o.engine == eng for o in outcomes):
            continue  # already reported as a FAIL/PASS line
        where = format_binding(run.constants)
        err.write(f"hrc check: error: {args.props}: {r.name}{f' ({where})' if where else ''} [{eng}]: {r.error}\n")
    failed = any(o.status == FAIL for o in outcomes)
    untested_errors = [x for x in errored if not (args.test and any(o.property == x[2].name and o.engine == x[0] for o in outcomes))]
    return 1 if (failed or mismatch is not None or untested_errors) else 0


def run_check(args: argparse.Namespace) -> int:
    """Run ``hrc check`` with parsed arguments; returns the exit code (never exits)."""
    try:
        return _execute(args, sys.stdout, sys.stderr)
    except HrcError as exc:
        sys.stderr.write(f"hrc check: error: {' '.join(str(exc).split())}\n")
        return 2
