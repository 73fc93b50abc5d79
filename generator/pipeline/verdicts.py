"""The finite model's requirement verdicts: one per (requirement, sweep point in its scope),
or one per broken requirement.

:func:`model_decision` says what the finite model's engine result supports about the
requirement: PASS / FAIL when the engine decided it and the margin (value vs bound) is larger
than the measured approximation error of its quantity at that point (finite model vs the
paper's game, pipeline/model_error.py: |model - game| plus the game's 95 % half-width);
INCONCLUSIVE when the margin lies inside that error or the engine could not decide (value at
the bound in floating point, time budget exhausted); ERROR when the requirement or its check
is broken. This is the first layer; the game's statistical verdict (issue 26) is the second,
and the one rule that combines them is :func:`generator.props.layers.combine`, applied by
:mod:`generator.pipeline.gate`. Expected failures (XFAIL) apply on top.

INCONCLUSIVE is symmetric: a FAIL inside the error is INCONCLUSIVE too. The requirement is
a statement about the paper's system; the finite model is a measured approximation of it,
so a margin smaller than that approximation supports neither claim. An accepted
INCONCLUSIVE (``--accept-inconclusive`` or an ``ACCEPT_INCONCLUSIVE`` line) stays
INCONCLUSIVE in every table and banner; it only does not fail the exit code.
"""

from __future__ import annotations

__all__ = [
    "ACCEPT_FLAG",
    "Approximation",
    "ApproximationError",
    "DECISIONS",
    "Decision",
    "ERROR",
    "FAIL",
    "INCONCLUSIVE",
    "PASS",
    "STATUSES",
    "Verdict",
    "XFAIL",
    "XPASS",
    "approximation_from",
    "counts",
    "evaluate",
    "model_decision",
]

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from generator.engines.base import PropertyResult, withdrawn_at_bound
from generator.pipeline.records import Point, Record
from generator.props.requirements import AcceptInconclusive, ExpectedFailure, Requirement

PASS, FAIL, XFAIL, XPASS, ERROR, INCONCLUSIVE = ("PASS", "FAIL", "XFAIL", "XPASS", "ERROR", "INCONCLUSIVE")
STATUSES = (ERROR, FAIL, XPASS, INCONCLUSIVE, XFAIL, PASS)  # worst first
DECISIONS = (PASS, FAIL, INCONCLUSIVE, ERROR)  # of one layer
ACCEPT_FLAG = "--accept-inconclusive"


@dataclass(frozen=True)
class ApproximationError:
    """The measured approximation error of a requirement's quantity at one point."""

    metric: str  # the approximation table's metric (same formula as the requirement's)
    difference: float  # finite model - game (the game simulated, pipeline/model_error.py)
    ci95: float  # the game's 95 % half-width

    @property
    def bound(self) -> float:
        """How far the game's value may lie from the model's: |difference| + half-width."""
        return abs(self.difference) + self.ci95


@dataclass(frozen=True)
class Decision:
    """One layer's verdict: a status of DECISIONS and why (empty for a plain PASS/FAIL)."""

    status: str
    reason: str = ""


def model_decision(holds: bool, margin: float | None, approx: ApproximationError | None) -> Decision:
    """PASS/FAIL of a decided engine result, INCONCLUSIVE when |margin| <= the error."""
    if approx is not None and margin is not None and abs(margin) <= approx.bound:
        return Decision(
            INCONCLUSIVE,
            (
                f"{'passes' if holds else 'fails'} by {abs(margin):.3g}, within the measured "
                f"approximation error of {approx.metric} here ({approx.bound:.3g} = |model - game| "
                f"{abs(approx.difference):.3g} + 95 % half-width {approx.ci95:.3g})"
            ),
        )
    return Decision(PASS if holds else FAIL)


@dataclass(frozen=True)
class Verdict:
    requirement: Requirement
    point: Point | None  # None: the requirement itself is broken
    holds: bool | None  # the engine's answer on the finite model
    value: float | None
    margin: float | None  # value vs bound, positive when it holds
    xfail: ExpectedFailure | None
    error: str | None
    model: Decision | None = None  # None: derived from holds/error (see decision)
    approximation: ApproximationError | None = None
    accepted: AcceptInconclusive | str | None = None  # the line, or ACCEPT_FLAG

    @property
    def expected_failure(self) -> str | None:
        return self.xfail.reason if self.xfail else None

    @property
    def decision(self) -> Decision:
        if self.error or self.holds is None and self.model is None:
            return Decision(ERROR, self.error or "not checked")
        return self.model or Decision(PASS if self.holds else FAIL)

    @property
    def status(self) -> str:
        s = self.decision.status
        if s == PASS:
            return XPASS if self.xfail else PASS
        if s == FAIL:
            return XFAIL if self.xfail else FAIL
        return s

    @property
    def reason(self) -> str:
        return self.decision.reason

    @property
    def is_accepted(self) -> bool:
        return self.status == INCONCLUSIVE and self.accepted is not None

    @property
    def fails_gate(self) -> bool:
        return self.status in (FAIL, ERROR, XPASS) or (self.status == INCONCLUSIVE and self.accepted is None)

    def acceptance(self) -> str:
        a = self.accepted
        if a is None:
            return ""
        return f"accepted by {a}" if isinstance(a, str) else f"accepted by {a.location} ({a.reason})"

    def message(self, acceptance: bool = True) -> str:
        """One line for the summary; an XPASS names the XFAIL line to update."""
        req, pt = self.requirement, self.point
        if pt is None:
            return f"{self.status} {self.error}"  # the error names file:line and req
        head = f"{self.status} {req.name} robot={pt.robot} x={pt.x} design_mix={pt.design_mix:g} p={pt.p:g}" + "".join(
            f" {k}={v}" for k, v in pt.overrides
        )
        if self.status == ERROR:
            return f"{head}: {req.source}:{req.line}: {self.error}"
        val = f"value={self.value:.6g}" if isinstance(self.value, (int, float)) else f"value={self.value}"
        text = f"{head}: {val}, bound {req.op} {req.bound:g}"
        if self.reason:
            text += f": {self.reason}"
        if acceptance and self.is_accepted:
            text += f"; {self.acceptance()}"
        if self.status == XPASS:
            text += (
                f"; it passes although {self.xfail.location} expects it to fail "
                f"({self.xfail.reason!r}): update or remove that XFAIL line"
            )
        return text


Approximation = Callable[[Requirement, Record], "ApproximationError | None"]


def _undecided(r: PropertyResult) -> str | None:
    if r.timed_out:
        return f"the engine ran out of its time budget ({r.error})"
    if withdrawn_at_bound(r):
        return f"the engine could not decide it ({r.error})"
    return None


def evaluate(
    requirements: Sequence[Requirement],
    records: Sequence[Record],
    approximation: Approximation | None = None,
    accept_all: bool = False,
) -> list[Verdict]:
    """A broken requirement is one ERROR verdict (first); every other requirement has one
    verdict per record in its scope, from the primary engine's results. ``approximation``
    gives the measured error of a requirement's quantity at a record's point (None: not
    measured there); ``accept_all`` is ``--accept-inconclusive``."""
    verdicts = [Verdict(req, None, None, None, None, None, req.error) for req in requirements if req.error]
    for rec in records:
        pt = rec.point
        for req in requirements:
            if req.error or not req.in_scope(pt, rec.params_file):
                continue
            xf = req.expected_failure(pt, rec.params_file)
            accepted = req.accepted(pt, rec.params_file) or (ACCEPT_FLAG if accept_all else None)
            if not rec.ok:
                verdicts.append(Verdict(req, pt, None, None, None, None, rec.error))
                continue
            r, rv = rec.result(req.name), rec.result(f"{req.name}__value")
            value = rv.value if rv is not None and rv.ok else None
            margin = None
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                margin = value - req.bound if req.op in (">=", ">") else req.bound - value
            undecided = next((u for u in (_undecided(x) for x in (r, rv) if x is not None) if u), None)
            if undecided:
                verdicts.append(
                    Verdict(
                        req, pt, None, value, margin, xf, None, Decision(INCONCLUSIVE, undecided), accepted=accepted
                    )
                )
                continue
            err = (r.error if r else None) or (rv.error if rv else None)
            if r is None or err:
                verdicts.append(Verdict(req, pt, None, None, None, None, err or f"{req.name} not checked"))
                continue
            approx = approximation(req, rec) if approximation is not None else None
            verdicts.append(
                Verdict(
                    req,
                    pt,
                    bool(r.value),
                    value,
                    margin,
                    xf,
                    None,
                    model_decision(bool(r.value), margin, approx),
                    approximation=approx,
                    accepted=accepted,
                )
            )
    return verdicts


def counts(verdicts: Sequence[Verdict]) -> dict[str, int]:
    """Verdicts by status, and ``accepted``: the INCONCLUSIVE ones that are accepted."""
    out: dict[str, int] = {s: 0 for s in STATUSES}
    for v in verdicts:
        out[v.status] += 1
    out["accepted"] = sum(1 for v in verdicts if v.is_accepted)
    return out


def approximation_from(rows: Sequence[Mapping[str, Any]]) -> Approximation:
    """The measured error of a requirement's quantity at a record's point, from the rows
    of the approximation table (pipeline/model_error.py: ``robot``, ``strategy``, ``p``,
    ``metric``, ``diff`` = model - game of the committed representation, ``ci95``). The
    quantity is the metric whose property text is the requirement's value formula (read
    from the record); the table is computed at each design mix with the sweep's parameter
    file, so a point with overrides or another task mix has no measured error (None)."""
    index = {
        (r["robot"], r["strategy"], round(float(r["p"]), 9), r["metric"]): (float(r["diff"]), float(r["ci95"]))
        for r in rows
        if "diff" in r
    }
    metrics = sorted({m for *_, m in index})

    def lookup(req: Requirement, rec: Record) -> ApproximationError | None:
        pt = rec.point
        text = rec.properties.get(f"{req.name}__value")
        if pt.overrides or round(pt.p, 9) != round(pt.design_mix, 9) or text is None:
            return None
        for metric in metrics:
            hit = index.get((pt.robot, pt.strategy, round(float(pt.p), 9), metric))
            if hit is not None and rec.properties.get(metric) == text:
                return ApproximationError(metric, hit[0], hit[1])
        return None

    return lookup
