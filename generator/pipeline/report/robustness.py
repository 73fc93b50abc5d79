"""Is a verdict robust to the finite model's approximation? A requirement whose quantity was
also simulated with the exact Bayes filter and continuous fatigue (the approximation table)
has a measured approximation error; a passing verdict whose margin is smaller than that error
could flip in the exact game, so the report marks it. The quantity is matched by property
text (the requirement's value formula is the same formula as the simulated metric's), read
from the records, never from a list of names."""

from __future__ import annotations

__all__ = ["Robustness", "robustness"]

from dataclasses import dataclass
from typing import Sequence

from generator.pipeline.records import Record
from generator.pipeline.report.requirements_view import RequirementView
from generator.pipeline.report.tables import ApproxRow


@dataclass(frozen=True)
class Robustness:
    requirement: str
    metric: str  # the simulated metric that is the requirement's quantity
    error: float  # largest measured |DTMC - exact simulation|
    points: int  # points it was measured at
    robots: str  # ... for these robots
    thin: tuple[str, ...]  # evidence anchors: passing verdicts with a smaller margin
    passing: int

    def sentence(self) -> str:
        return (
            f"its quantity is the simulated metric '{self.metric}': measured |DTMC − exact| "
            f"up to {self.error:.3g} ({self.points} points, robot {self.robots or '?'}); "
            f"{len(self.thin)} of "
            f"{self.passing} passing margins are smaller than that"
        )


def robustness(
    views: Sequence[RequirementView], records: Sequence[Record], approx: Sequence[ApproxRow]
) -> dict[str, Robustness]:
    by_metric = {r.metric: r for r in approx}
    out: dict[str, Robustness] = {}
    for view in views:
        metric = _metric_of(view.name, records, by_metric)
        if metric is None:
            continue
        row = by_metric[metric]
        passing = [e for e in view.evidence if e.status == "PASS" and e.margin is not None]
        out[view.name] = Robustness(
            view.name,
            metric,
            row.max_abs,
            row.points,
            row.robots,
            tuple(e.anchor for e in passing if e.margin < row.max_abs),
            len(passing),
        )
    return out


def _metric_of(requirement: str, records: Sequence[Record], by_metric: dict[str, ApproxRow]) -> str | None:
    for rec in records:
        if not rec.ok:
            continue
        text = rec.properties.get(f"{requirement}__value")
        if text is None:
            continue
        for metric in by_metric:
            if rec.properties.get(metric) == text:
                return metric
    return None
