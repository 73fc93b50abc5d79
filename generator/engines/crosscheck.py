"""Run the same query on two (or more) engines and insist they agree.

Two results agree when their value ranges overlap within the tolerance: a point value is
``[v, v]``, sound or POMDP bounds are ``[lower, upper]``, a lone POMDP lower bound is
``[lower, +inf]``. Booleans must be equal; exact fractions (both ``exact``) must be equal.

A value on one side and an error (or no result at all) on the other is a **mismatch**:
an engine that fails where the other answers is not "incomparable". The one exception is
a property an engine declares it cannot answer (its error starts with ``UNSUPPORTED:``,
e.g. PRISM's exact engine has no bounded until): that is counted and reported as
``unsupported``, never silently dropped. Both sides erroring is ``both-error`` (reported;
there is no value to compare).

The tolerance is stated once, :data:`TOLERANCE` (from generator/tolerances.py): relative
1e-6, absolute 1e-9 near zero.
Both engines are asked for 1e-10 relative (Storm: sound, PRISM: its relative convergence
criterion), so any difference above 1e-6 is a difference in the models or the engines'
semantics, not in the solvers' rounding.
"""

from __future__ import annotations

__all__ = [
    "Comparison",
    "CrossCheckOutcome",
    "STATUSES",
    "TOLERANCE",
    "Tolerance",
    "assert_runs_agree",
    "compare_results",
    "compare_runs",
    "cross_check",
    "raise_on_mismatch",
]

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator.engines.base import CheckRun, Engine, PropertyResult, format_result
from generator.errors import CrossCheckMismatch
from generator.props.constants import format_binding
from generator.props.files import NamedProperty
from generator.tolerances import CROSS_CHECK_ABS, CROSS_CHECK_REL


@dataclass(frozen=True)
class Tolerance:
    rel: float
    abs: float

    def text(self) -> str:
        return f"relative {self.rel:g} (absolute {self.abs:g} near 0)"


TOLERANCE = Tolerance(rel=CROSS_CHECK_REL, abs=CROSS_CHECK_ABS)  # generator/tolerances.py

STATUSES = ("agree", "mismatch", "unsupported", "both-error")


@dataclass(frozen=True)
class Comparison:
    property: str
    constants: dict[str, object]
    values: tuple[tuple[str, str], ...]  # (engine, formatted value)
    status: str  # one of STATUSES
    reason: str = ""
    rel_diff: float | None = (
        None  # |a - b| / max(|a|, |b|) of two numbers (0 when they overlap as ranges; None when both are within the absolute tolerance of 0)
    )

    def describe(self) -> str:
        where = format_binding(self.constants) or "no constants"
        vals = ", ".join(f"{e}={v}" for e, v in self.values)
        return f"{self.property} at {where}: {vals}" + (f"; {self.reason}" if self.reason else "")

    def to_json(self) -> dict[str, Any]:
        return {
            "property": self.property,
            "constants": format_binding(self.constants),
            "values": dict(self.values),
            "status": self.status,
            "reason": self.reason,
            "rel_diff": self.rel_diff,
        }


@dataclass(frozen=True)
class CrossCheckOutcome:
    """What a cross-check found: the typed place for it in records and summaries."""

    engines: tuple[str, ...]
    tolerance: Tolerance
    comparisons: tuple[Comparison, ...] = field(default=())

    def of(self, status: str) -> list[Comparison]:
        return [c for c in self.comparisons if c.status == status]

    @property
    def mismatches(self) -> list[Comparison]:
        return self.of("mismatch")

    @property
    def ok(self) -> bool:
        return not self.mismatches

    @property
    def properties(self) -> int:
        return len({c.property for c in self.comparisons})

    @property
    def max_rel_diff(self) -> float:
        diffs = [c.rel_diff for c in self.comparisons if c.rel_diff is not None and c.status == "agree"]
        return max(diffs, default=0.0)

    def to_json(self) -> dict[str, Any]:
        return {
            "engines": list(self.engines),
            "tolerance": {"rel": self.tolerance.rel, "abs": self.tolerance.abs},
            "status": "agree" if self.ok else "mismatch",
            "compared": len(self.comparisons),
            "agree": len(self.of("agree")),
            "max_rel_diff": self.max_rel_diff,
            "mismatches": [c.to_json() for c in self.mismatches],
            "unsupported": [c.to_json() for c in self.of("unsupported")],
            "both_error": [c.to_json() for c in self.of("both-error")],
        }

    def message(self, model: Path | str) -> str:
        bad = self.mismatches
        if not bad:
            return ""
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        return f"{model}: engines disagree on {bad[0].describe()}{more}"


def _range(r: PropertyResult) -> tuple[float, float] | None:
    point = float(r.value) if isinstance(r.value, (int, float)) and not isinstance(r.value, bool) else None
    if point is not None and r.lower is None and r.upper is None:
        return point, point
    lo = r.lower if r.lower is not None else point
    hi = r.upper if r.upper is not None else point
    if lo is None and hi is None:
        return None
    return (lo if lo is not None else -math.inf), (hi if hi is not None else math.inf)


def compare_results(
    a: PropertyResult, b: PropertyResult, *, rel_tol: float = TOLERANCE.rel, abs_tol: float = TOLERANCE.abs
) -> tuple[str, str, float | None]:
    """(status, reason, relative difference) of two engines' results for one property."""
    if a.error is not None or b.error is not None:
        if a.error is not None and b.error is not None:
            return "both-error", "both engines report an error", None
        failed = a if a.error is not None else b
        if failed.unsupported:
            return "unsupported", failed.error or "", None
        return "mismatch", f"one engine errs: {failed.error}", None
    if isinstance(a.value, bool) or isinstance(b.value, bool):
        if isinstance(a.value, bool) and isinstance(b.value, bool):
            return ("agree", "", 0.0) if a.value == b.value else ("mismatch", "Boolean results differ", None)
        return "mismatch", "one result is Boolean, the other is not", None
    if a.kind == "exact" and b.kind == "exact" and a.exact and b.exact:
        try:
            same = Fraction(a.exact) == Fraction(b.exact)
        except (ValueError, ZeroDivisionError):
            same = a.exact == b.exact
        return ("agree", "", 0.0) if same else ("mismatch", "exact values differ", None)
    ra, rb = _range(a), _range(b)
    if ra is None or rb is None:
        return "mismatch", "an engine returned no value", None
    if all(math.isinf(x) for x in (*ra, *rb)) and ra[0] == rb[0] and ra[1] == rb[1]:
        return "agree", "", 0.0
    finite = [abs(x) for x in (*ra, *rb) if math.isfinite(x)]
    scale = max(finite) if finite else 0.0
    tol = max(abs_tol, rel_tol * scale)
    gap = max(ra[0], rb[0]) - min(ra[1], rb[1])
    if math.isnan(gap) or (math.isinf(gap) and gap > 0):
        return "mismatch", "infinite vs finite", None
    # a relative difference only means something above the absolute floor: two values
    # within abs_tol of 0 (1e-17 vs -1e-17) have no relative difference (None)
    rel = max(gap, 0.0) / scale if scale > abs_tol else None
    if gap <= tol:
        return "agree", "", rel
    return "mismatch", f"differ by {gap:.3g} (tolerance {tol:.3g})", rel


def compare_runs(
    runs_by_engine: Mapping[str, Sequence[CheckRun]], *, tolerance: Tolerance = TOLERANCE
) -> CrossCheckOutcome:
    """Compare the first engine's runs with every other engine's, binding by binding and
    property by property (the union of both sides' property names)."""
    names = list(runs_by_engine)
    out: list[Comparison] = []
    ref = names[0] if names else ""
    for other in names[1:]:
        runs_a, runs_b = list(runs_by_engine[ref]), list(runs_by_engine[other])
        for k in range(max(len(runs_a), len(runs_b))):
            run_a = runs_a[k] if k < len(runs_a) else None
            run_b = runs_b[k] if k < len(runs_b) else None
            consts = dict((run_a or run_b).constants)  # type: ignore[union-attr]
            res_a = {r.name: r for r in run_a.results} if run_a else {}
            res_b = {r.name: r for r in run_b.results} if run_b else {}
            for name in list(res_a) + [n for n in res_b if n not in res_a]:
                ra, rb = res_a.get(name), res_b.get(name)
                if ra is None or rb is None:
                    have, lacking = (ref, other) if ra is not None else (other, ref)
                    shown = format_result(ra if ra is not None else rb)  # type: ignore[arg-type]
                    out.append(
                        Comparison(
                            name,
                            consts,
                            ((have, shown), (lacking, "(missing)")),
                            "mismatch",
                            f"{lacking} has no result for it",
                        )
                    )
                    continue
                status, reason, rel = compare_results(ra, rb, rel_tol=tolerance.rel, abs_tol=tolerance.abs)
                out.append(
                    Comparison(
                        name, consts, ((ref, format_result(ra)), (other, format_result(rb))), status, reason, rel
                    )
                )
    return CrossCheckOutcome(tuple(names), tolerance, tuple(out))


def raise_on_mismatch(model: Path | str, outcome: CrossCheckOutcome, runs: Mapping[str, Sequence[CheckRun]]) -> None:
    """Raise :class:`CrossCheckMismatch` (with ``.outcome``, ``.mismatches``, ``.runs``)."""
    if outcome.ok:
        return
    exc = CrossCheckMismatch(outcome.message(model))
    exc.outcome = outcome  # type: ignore[attr-defined]
    exc.mismatches = outcome.mismatches  # type: ignore[attr-defined]
    exc.runs = dict(runs)  # type: ignore[attr-defined]
    exc.comparisons = list(outcome.comparisons)  # type: ignore[attr-defined]
    raise exc


def assert_runs_agree(
    a: CheckRun, b: CheckRun, *, model: Path | str = "model", tolerance: Tolerance = TOLERANCE
) -> CrossCheckOutcome:
    """Compare two runs of the same binding (different engines); raise on a difference."""
    runs = {a.engine: [a], b.engine if b.engine != a.engine else f"{b.engine}#2": [b]}
    outcome = compare_runs(runs, tolerance=tolerance)
    raise_on_mismatch(model, outcome, runs)
    return outcome


def cross_check(
    *,
    engines: Sequence[Engine],
    model: Path,
    properties: Sequence[NamedProperty],
    bindings: Sequence[Mapping[str, object]],
    exact: bool = False,
    tolerance: Tolerance = TOLERANCE,
) -> dict[str, list[CheckRun]]:
    """Run every engine on every binding; raise :class:`CrossCheckMismatch` naming property,
    constants and both values when any differ (or one side errs or lacks the property)."""
    runs = {e.name: e.check_sweep(model=model, properties=properties, bindings=bindings, exact=exact) for e in engines}
    raise_on_mismatch(model, compare_runs(runs, tolerance=tolerance), runs)
    return runs
