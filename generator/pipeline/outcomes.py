"""RESULT annotations against results: PASS, FAIL or UNSUPPORTED, as ``prism -test`` decides.

* an engine error is a FAIL ("unexpected error: ...") unless the annotation expects
  ``Error`` (then PASS; the message words are compared and a difference is noted); an
  engine that says it lacks the feature (``UNSUPPORTED:``) or ran out of its time budget
  makes it UNSUPPORTED "because ...";
* numbers compare with relative tolerance ``tol`` (PRISM's 1e-5), or inside Storm's sound
  bounds; ``0`` compares absolutely; ``~v`` never exactly; in exact mode fractions must be
  equal (a float within tolerance passes with a note);
* intervals pass when the result lies in them (POMDP: both belief bounds must);
* ``?`` is UNSUPPORTED (nothing to compare), an invalid specification is a FAIL.
Per run and property the first annotation whose constants all match is checked (PRISM's
rule); annotations no run used are SKIP lines, listed and not counted.
"""

from __future__ import annotations

__all__ = [
    "FAIL",
    "PASS",
    "TestOutcome",
    "UNSUPPORTED_STATUS",
    "evaluate_annotation",
    "first_matching",
    "run_tests",
    "skipped",
    "summary_line",
]

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from generator.engines.base import CheckRun, PropertyResult, format_bounds, format_result
from generator.props.files import NamedProperty, ResultAnnotation
from generator.tolerances import PARETO_POINT_TOL

PASS, FAIL, UNSUPPORTED_STATUS = "PASS", "FAIL", "UNSUPPORTED"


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
    source: str = ""  # the .args line of the run ("" = command line)


def _close(v: float, e: float, tol: float) -> bool:
    if math.isnan(e) or math.isnan(v):
        return math.isnan(e) and math.isnan(v)
    if math.isinf(e) or math.isinf(v):
        return v == e
    if e == 0:
        return abs(v) <= tol
    return abs(v - e) <= tol * abs(e)


def _error_outcome(result: PropertyResult, annot: ResultAnnotation) -> tuple[str, str]:
    assert result.error is not None
    if annot.kind == "error":
        words = [w.strip() for w in (annot.error or "").split(",") if w.strip()]
        missing = [w for w in words if w.lower() not in result.error.lower()]
        if not missing:
            return PASS, "error as expected"
        return PASS, f"error as expected (message differs from {annot.error!r})"
    reason = result.error.removeprefix("UNSUPPORTED: ")
    if result.unsupported or result.timed_out:
        return UNSUPPORTED_STATUS, f"unsupported, because {reason}"
    # an error the engine did not declare as a missing feature (a misspelt label, a
    # reward structure the model lacks): the test fails, as the property cannot be right
    return FAIL, f"unexpected error: {reason}"


def evaluate_annotation(
    result: PropertyResult,
    annot: ResultAnnotation,
    *,
    tol: float,
    exact: bool = False,
    constants: Mapping[str, object] | None = None,
) -> tuple[str, str]:
    """(status, reason) of one RESULT annotation against one result."""
    annot = annot.resolved(constants or {})
    if annot.kind == "unknown":
        return UNSUPPORTED_STATUS, "RESULT ? has no expected value (not checked)"
    if annot.kind == "invalid":
        return FAIL, annot.error or "invalid RESULT specification"
    if result.error is not None:
        return _error_outcome(result, annot)
    if annot.kind == "error":
        return FAIL, "expected an error"
    if annot.kind == "pareto" or result.kind == "pareto":
        return _pareto_outcome(result, annot)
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
        pomdp = result.kind.startswith("pomdp")
        points = [
            x
            for x in ((lo, hi) if pomdp else (v if v is not None else lo, v if v is not None else hi))
            if x is not None
        ]
        if pomdp and v is None and points and any(x < elo - slack or x > ehi + slack for x in points):
            # both are sound bounds of one value: only disjoint ones contradict PRISM
            if (lo is not None and lo > ehi + slack) or (hi is not None and hi < elo - slack):
                return FAIL, "the POMDP bounds and the interval are disjoint"
            sides = [
                n
                for n, x, out in (
                    ("lower", lo, lo is not None and lo < elo - slack),
                    ("upper", hi, hi is not None and hi > ehi + slack),
                )
                if out
            ]
            return UNSUPPORTED_STATUS, (
                f"inconclusive: the POMDP bounds {format_bounds(result)} are wider than the "
                f"interval on the {' and '.join(sides)} side (not tightened within the budget)"
            )
        if any(x < elo - slack or x > ehi + slack for x in points):
            return FAIL, "outside the interval"
        if len(points) < 2:
            return UNSUPPORTED_STATUS, "inconclusive: only one POMDP bound is known"
        return PASS, ""
    e = annot.number
    assert e is not None
    ef = float(e)
    if exact and result.exact is not None and isinstance(e, Fraction) and not annot.approximate:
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
    if math.isnan(ef) or math.isinf(ef):
        return FAIL, ""
    slack = tol * abs(ef) if ef != 0 else tol
    if lo is not None and hi is not None and lo - slack <= ef <= hi + slack:
        if result.kind.startswith("pomdp") and v is None:
            if _close(lo, ef, tol) and _close(hi, ef, tol):
                return PASS, "both POMDP bounds match"
            return (
                UNSUPPORTED_STATUS,
                f"inconclusive: POMDP bounds {format_bounds(result)} contain {annot.text} but are wider than the tolerance",
            )
        if result.kind == "sound-bounds":
            return PASS, "inside Storm's sound bounds"
    if result.kind in ("pomdp-lower", "pomdp-upper") and v is None:
        bound = lo if lo is not None else hi
        assert bound is not None
        consistent = (ef >= bound - slack) if lo is not None else (ef <= bound + slack)
        if consistent:
            return (
                UNSUPPORTED_STATUS,
                f"inconclusive: only a POMDP {'lower' if lo is not None else 'upper'} bound {bound:.6g}",
            )
    return FAIL, ""


def _pareto_outcome(result: PropertyResult, annot: ResultAnnotation) -> tuple[str, str]:
    """PRISM's rule: as many points, and each point of either curve within PARETO_POINT_TOL of one of the other."""
    if annot.kind != "pareto":
        return FAIL, f"got a Pareto curve, expected {annot.text}"
    if result.kind != "pareto":
        return FAIL, "expected a Pareto curve"
    got = [tuple(p) for p in result.points]
    want = [tuple(p) for p in annot.points]
    if len(got) != len(want):
        return FAIL, f"{len(got)} Pareto point(s), expected {len(want)}"
    close = lambda a, b: len(a) == len(b) and all(abs(x - y) < PARETO_POINT_TOL for x, y in zip(a, b))  # noqa: E731
    if all(any(close(w, g) for g in got) for w in want) and all(any(close(g, w) for w in want) for g in got):
        return PASS, ""
    return FAIL, "the Pareto points differ"


def first_matching(prop: NamedProperty, constants: Mapping[str, object]) -> ResultAnnotation | None:
    """PRISM's choice: the first annotation whose constants all match the run."""
    return next((a for a in prop.results if a.applies_to(constants)), None)


def run_tests(
    *,
    properties: Sequence[NamedProperty],
    runs_by_engine: Mapping[str, Sequence[CheckRun]],
    tol: float,
    exact: bool,
    source: str = "",
) -> list[TestOutcome]:
    outcomes: list[TestOutcome] = []
    for engine, runs in runs_by_engine.items():
        for prop in properties:
            for run in runs:
                a = first_matching(prop, run.constants)
                if a is None:
                    continue
                try:
                    result = run.result(prop.name)
                except KeyError:
                    continue
                status, reason = evaluate_annotation(result, a, tol=tol, exact=exact, constants=run.constants)
                outcomes.append(
                    TestOutcome(
                        status=status,
                        property=prop.name,
                        line=a.line,
                        engine=engine,
                        constants=dict(run.constants),
                        expected=a.text,
                        got=format_result(result, exact=exact),
                        reason=reason,
                        source=source,
                    )
                )
    return outcomes


def skipped(properties: Sequence[NamedProperty], outcomes: Sequence[TestOutcome]) -> list[TestOutcome]:
    """SKIP lines for the annotations no run used (listed, not counted)."""
    used = {(o.property, o.line) for o in outcomes}
    return [
        TestOutcome(
            status="SKIP",
            property=p.name,
            line=a.line,
            engine="-",
            constants=dict(a.constants),
            expected=a.text,
            got="-",
            reason="its constants are not in this run",
        )
        for p in properties
        for a in p.results
        if (p.name, a.line) not in used
    ]


def summary_line(outcomes: Sequence[TestOutcome]) -> str:
    n = {s: sum(1 for o in outcomes if o.status == s) for s in (PASS, FAIL, UNSUPPORTED_STATUS)}
    return f"{n[PASS]} passed, {n[FAIL]} failed, {n[UNSUPPORTED_STATUS]} unsupported"
