"""Run the same query on two (or more) engines and insist they agree.

Two results agree when their value ranges overlap within the tolerance: a point value is
``[v, v]``, sound or POMDP bounds are ``[lower, upper]``, a lone POMDP lower bound is
``[lower, +inf]``. Booleans must be equal; exact fractions (both ``exact``) must be equal.
A property that errors on one engine is *not comparable* (reported, not a mismatch).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from generator.tolerances import CROSS_CHECK_ABS, CROSS_CHECK_REL
from generator.props.constants import format_binding
from generator.errors import CrossCheckMismatch
from generator.props.files import NamedProperty
from generator.engines.base import CheckRun, Engine, PropertyResult, format_result


@dataclass(frozen=True)
class Comparison:
    property: str
    constants: dict[str, object]
    values: tuple[tuple[str, str], ...]  # (engine, formatted value)
    status: str  # "agree" | "mismatch" | "incomparable"
    reason: str = ""


def _range(r: PropertyResult) -> tuple[float, float] | None:
    if r.value is not None and not isinstance(r.value, bool) and r.lower is None and r.upper is None:
        return float(r.value), float(r.value)
    lo = r.lower if r.lower is not None else (float(r.value) if isinstance(r.value, (int, float)) and not isinstance(r.value, bool) else None)
    hi = r.upper if r.upper is not None else (float(r.value) if isinstance(r.value, (int, float)) and not isinstance(r.value, bool) else None)
    if lo is None and hi is None:
        return None
    return (lo if lo is not None else -math.inf), (hi if hi is not None else math.inf)


def compare_results(a: PropertyResult, b: PropertyResult, *, rel_tol: float, abs_tol: float) -> tuple[str, str]:
    """("agree" | "mismatch" | "incomparable", reason)."""
    if a.error is not None or b.error is not None:
        return "incomparable", "an engine reported an error"
    if isinstance(a.value, bool) or isinstance(b.value, bool):
        if isinstance(a.value, bool) and isinstance(b.value, bool):
            return ("agree", "") if a.value == b.value else ("mismatch", "Boolean results differ")
        return "mismatch", "one result is Boolean, the other is not"
    if a.kind == "exact" and b.kind == "exact" and a.exact and b.exact:
        try:
            same = Fraction(a.exact) == Fraction(b.exact)
        except (ValueError, ZeroDivisionError):
            same = a.exact == b.exact
        return ("agree", "") if same else ("mismatch", "exact values differ")
    ra, rb = _range(a), _range(b)
    if ra is None or rb is None:
        return "incomparable", "no value"
    if all(math.isinf(x) for x in (*ra, *rb)) and ra[0] == rb[0] and ra[1] == rb[1]:
        return "agree", ""
    scale = max(abs(x) for x in (*ra, *rb) if math.isfinite(x)) if any(math.isfinite(x) for x in (*ra, *rb)) else 0.0
    tol = max(abs_tol, rel_tol * scale)
    gap = max(ra[0], rb[0]) - min(ra[1], rb[1])
    if math.isnan(gap):
        return "mismatch", "infinite vs finite"
    return ("agree", "") if gap <= tol else ("mismatch", f"differ by {gap:.3g} (tolerance {tol:.3g})")


def compare_runs(
    runs_by_engine: Mapping[str, Sequence[CheckRun]], *, rel_tol: float, abs_tol: float
) -> list[Comparison]:
    """Compare the first engine's runs with every other engine's, binding by binding."""
    names = list(runs_by_engine)
    if len(names) < 2:
        return []
    out: list[Comparison] = []
    ref = names[0]
    for other in names[1:]:
        for run_a, run_b in zip(runs_by_engine[ref], runs_by_engine[other]):
            for ra in run_a.results:
                try:
                    rb = run_b.result(ra.name)
                except KeyError:
                    continue
                status, reason = compare_results(ra, rb, rel_tol=rel_tol, abs_tol=abs_tol)
                out.append(Comparison(property=ra.name, constants=dict(run_a.constants),
                                      values=((ref, format_result(ra)), (other, format_result(rb))),
                                      status=status, reason=reason))
    return out


def _raise_mismatch(model: Path | str, comparisons: Sequence[Comparison], runs: Mapping[str, Sequence[CheckRun]]) -> None:
    bad = [c for c in comparisons if c.status == "mismatch"]
    if not bad:
        return
    first = bad[0]
    vals = ", ".join(f"{e}={v}" for e, v in first.values)
    where = format_binding(first.constants) or "no constants"
    more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
    exc = CrossCheckMismatch(f"{model}: engines disagree on {first.property} at {where}: {vals}; {first.reason}{more}")
    exc.mismatches = bad  # type: ignore[attr-defined]
    exc.runs = dict(runs)  # type: ignore[attr-defined]
    exc.comparisons = list(comparisons)  # type: ignore[attr-defined]
    raise exc


def assert_runs_agree(
    a: CheckRun, b: CheckRun, *, model: Path | str = "model", rel_tol: float = CROSS_CHECK_REL, abs_tol: float = CROSS_CHECK_ABS
) -> list[Comparison]:
    """Compare two runs of the same binding (different engines); raise CrossCheckMismatch on a difference."""
    runs = {a.engine: [a], b.engine if b.engine != a.engine else f"{b.engine}#2": [b]}
    comparisons = compare_runs(runs, rel_tol=rel_tol, abs_tol=abs_tol)
    _raise_mismatch(model, comparisons, runs)
    return comparisons


def cross_check(
    *,
    engines: Sequence[Engine],
    model: Path,
    properties: Sequence[NamedProperty],
    bindings: Sequence[Mapping[str, object]],
    exact: bool = False,
    rel_tol: float = CROSS_CHECK_REL,
    abs_tol: float = CROSS_CHECK_ABS,
) -> dict[str, list[CheckRun]]:
    """Run every engine on every binding; raise :class:`CrossCheckMismatch` (with
    ``.mismatches`` and ``.runs``) naming property, constants and both values when any differ."""
    runs = {e.name: e.check_sweep(model=model, properties=properties, bindings=bindings, exact=exact) for e in engines}
    comparisons = compare_runs(runs, rel_tol=rel_tol, abs_tol=abs_tol)
    _raise_mismatch(model, comparisons, runs)
    return runs
