"""The sweep's two cross-checks, summarised from its records.

* :func:`cross_check_summary` -- storm against PRISM on every point (the records'
  ``cross_check`` comparisons, engine ``both``);
* :func:`reference_summary` -- the batched engine's values checked again by Storm's
  per-property engine on the same model (engines/batched/engine.py ``reference``): how many
  were compared, at how many points, how many of the batched properties were compared at
  some point, and how many differed (a difference is that property's ERROR at its point).
"""

from __future__ import annotations

__all__ = ["CrossCheckSummary", "ReferenceSummary", "cross_check_summary", "reference_summary"]

from collections.abc import Sequence
from dataclasses import dataclass

from generator.engines.batched.engine import NOTE as BATCHED_NOTE
from generator.engines.batched.engine import REFERENCE_DIFFERS, REFERENCE_NOTE
from generator.engines.prism import PrismEngine
from generator.pipeline.records import Record
from generator.tolerances import BATCHED_ABS, BATCHED_REL, CROSS_CHECK_ABS


@dataclass(frozen=True)
class CrossCheckSummary:
    """The cross-check over a sweep's records (their ``cross_check`` fields)."""

    points: int  # records that carry a cross-check (both engines ran)
    properties: int  # distinct properties compared
    max_rel_diff: float  # largest relative difference among agreeing values
    mismatches: int  # (point, property) pairs that disagree
    unsupported: int  # (point, property) pairs one engine declared unsupported
    failed_points: int  # points with an engine run missing (an engine failed outright)
    engines: tuple[str, ...]

    def line(self) -> str:
        if not self.points and not self.failed_points:
            return "cross-check: not run (one engine per point" + (
                "; PRISM not found: install it or set PRISM=/path/to/bin/prism)"
                if not PrismEngine().available()
                else ")"
            )
        extra = f", {self.unsupported} unsupported" if self.unsupported else ""
        extra += f", {self.failed_points} points without both runs" if self.failed_points else ""
        return (
            f"cross-check: {self.points} points, {self.properties} properties, max rel. diff "
            f"{self.max_rel_diff:.2g} (values above {CROSS_CHECK_ABS:g} in magnitude), "
            f"{self.mismatches} mismatches{extra} ({' vs '.join(self.engines)})"
        )


def cross_check_summary(records: Sequence[Record], engine: str = "") -> CrossCheckSummary:
    """Over the records' cross-check comparisons; with ``engine`` "both", a point that has
    no second run (an engine failed outright) is counted as well."""
    checked = [r for r in records if r.cross_check]
    failed = [r for r in records if engine == "both" and not r.cross_check and not r.ok]
    comps = [c for r in checked for c in r.cross_check]
    return CrossCheckSummary(
        points=len(checked),
        properties=len({c.property for c in comps}),
        max_rel_diff=max((c.rel_diff for c in comps if c.status == "agree" and c.rel_diff is not None), default=0.0),
        mismatches=sum(1 for c in comps if c.status == "mismatch"),
        unsupported=sum(1 for c in comps if c.status == "unsupported"),
        failed_points=len(failed),
        engines=tuple(dict.fromkeys(e for c in comps for e, _ in c.values)),
    )


@dataclass(frozen=True)
class ReferenceSummary:
    """Batched values checked again by Storm per property, over a sweep's records."""

    compared: int  # (point, property) values compared
    points: int  # points with at least one comparison
    batched: int  # distinct batched properties
    covered: int  # of those, compared at some point
    differences: int  # compared values that differ (each an ERROR of its property)

    def line(self) -> str:
        if not self.batched:
            return "batched vs Storm per property: no batched values"
        if not self.compared and not self.differences:
            return (
                f"batched vs Storm per property: not compared ({self.batched} batched properties; "
                f"--reference sample or all compares them)"
            )
        return (
            f"batched vs Storm per property: {self.compared} values at {self.points} points, "
            f"{self.covered} of {self.batched} batched properties compared at some point, "
            f"{self.differences} differences (BATCHED_REL {BATCHED_REL:g}, BATCHED_ABS {BATCHED_ABS:g})"
        )


def reference_summary(records: Sequence[Record]) -> ReferenceSummary:
    """Over the primary runs' results: a batched result carries NOTE, a compared one
    REFERENCE_NOTE, a differing one an error that starts with REFERENCE_DIFFERS."""
    compared = differences = 0
    points: set[str] = set()
    batched: set[str] = set()
    covered: set[str] = set()
    for rec in records:
        for r in rec.runs[0].results if rec.runs else ():
            differs = r.error is not None and r.error.startswith(REFERENCE_DIFFERS)
            if BATCHED_NOTE not in (r.note or "") and not differs:
                continue
            batched.add(r.name)
            if differs or REFERENCE_NOTE in (r.note or ""):
                compared += 1
                differences += differs
                points.add(rec.label)
                covered.add(r.name)
    return ReferenceSummary(compared, len(points), len(batched), len(covered), differences)
