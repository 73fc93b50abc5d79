"""The gate over both layers: each finite-model verdict (pipeline/verdicts.Verdict) with its
game verdict (pipeline/game_verdicts.py) and the requirement's layer, combined by the one
rule of props/layers.combine; expected failures (XFAIL) apply to the combined verdict.

A GatedVerdict answers what the report and the CLI ask of a verdict (requirement, point,
value, margin, xfail, error, status, message), so it stands wherever a Verdict did."""

from __future__ import annotations

__all__ = ["GatedVerdict", "gate"]

from dataclasses import dataclass
from typing import Sequence

from generator.pipeline.game_verdicts import GameVerdict
from generator.pipeline.records import Point
from generator.props.layers import GameEvidence, combine
from generator.pipeline.verdicts import Verdict
from generator.props.requirements import AcceptInconclusive, ExpectedFailure


@dataclass(frozen=True)
class GatedVerdict:
    finite: Verdict
    game: GameEvidence | None
    layer: str = "both"

    requirement = property(lambda self: self.finite.requirement)
    point = property(lambda self: self.finite.point)
    value = property(lambda self: self.finite.value)
    margin = property(lambda self: self.finite.margin)
    holds = property(lambda self: self.finite.holds)

    @property
    def xfail(self) -> ExpectedFailure | None:
        return self.finite.xfail

    @property
    def expected_failure(self) -> str | None:
        return self.finite.expected_failure

    @property
    def finite_status(self) -> str:
        """The finite model's own status before expected failures."""
        s = self.finite.status
        return {"XPASS": "PASS", "XFAIL": "FAIL"}.get(s, s)

    @property
    def combined(self) -> tuple[str, str]:
        return combine(self.finite_status, self.game, self.layer)

    @property
    def error(self) -> str | None:
        status, why = self.combined
        return (self.finite.error or why) if status == "ERROR" else None

    @property
    def reason(self) -> str:
        return self.combined[1]

    @property
    def status(self) -> str:
        s = self.combined[0]
        if s == "PASS":
            return "XPASS" if self.xfail else "PASS"
        if s == "FAIL":
            return "XFAIL" if self.xfail else "FAIL"
        return s

    @property
    def accepted(self) -> AcceptInconclusive | str | None:
        """The ACCEPT_INCONCLUSIVE line (or the --accept-inconclusive flag) covering it."""
        return self.finite.accepted

    @property
    def is_accepted(self) -> bool:
        """INCONCLUSIVE after both layers, and accepted explicitly."""
        return self.status == "INCONCLUSIVE" and self.finite.accepted is not None

    @property
    def fails_gate(self) -> bool:
        return self.status in ("FAIL", "ERROR", "XPASS") or (self.status == "INCONCLUSIVE" and not self.is_accepted)

    def acceptance(self) -> str:
        return self.finite.acceptance() if self.is_accepted else ""

    def message(self) -> str:
        if self.point is None:  # a broken requirement: its file:line and why
            return self.finite.message()
        head = self.finite.message(acceptance=False).split(" ", 1)[1]
        tail = f"; {self.acceptance()}" if self.is_accepted else ""
        return f"{self.status} {head}; {self.reason}{tail}"


def gate(verdicts: Sequence[Verdict], game: Sequence[GameVerdict], layers: dict[str, str]) -> list[GatedVerdict]:
    """Each finite verdict with its game verdict (by requirement and point)."""
    index: dict[tuple[str, Point], GameEvidence] = {(g.requirement, g.point): g.evidence for g in game}
    return [
        GatedVerdict(v, index.get((v.requirement.name, v.point)), layers.get(v.requirement.name, "both"))
        for v in verdicts
    ]
