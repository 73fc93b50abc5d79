"""Coverage of a sweep by its requirements: which requirements apply to every swept
configuration (robot, strategy, design mix, parameter set), and which configurations no
requirement covers (UNCOVERED, failing verify) or covers on purpose (OUT_OF_SCOPE lines of
the requirements file, :mod:`generator.props.requirements`)."""

from __future__ import annotations

__all__ = ["Configuration", "ConfigurationCoverage", "Coverage", "coverage"]

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

from generator.props.requirements import OutOfScope, RequirementFile

if TYPE_CHECKING:  # annotations only: records are the pipeline's (a layer above)
    from generator.pipeline.records import Point, Record


@dataclass(frozen=True)
class Configuration:
    """A swept configuration: robot, strategy, design mix and parameter set (the task mixes
    p it was evaluated at are its points)."""

    robot: str
    strategy: str
    design_mix: float
    params: tuple[tuple[str, Any], ...]
    params_file: str | None = None  # the sweep's parameter file (a `params=` key)

    def label(self) -> str:
        extra = "".join(f" {k}={v}" for k, v in self.params)
        return f"robot={self.robot} strategy={self.strategy} design_mix={self.design_mix:g}{extra}"


@dataclass(frozen=True)
class ConfigurationCoverage:
    configuration: Configuration
    ps: tuple[float, ...]  # the task mixes swept for it
    requirements: tuple[str, ...]  # requirements in scope at some of its points
    uncovered_ps: tuple[float, ...]  # task mixes with no requirement in scope
    out_of_scope: OutOfScope | None  # the declaration that excuses the uncovered ps

    @property
    def status(self) -> str:
        if not self.uncovered_ps:
            return "COVERED"
        return "OUT_OF_SCOPE" if self.out_of_scope else "UNCOVERED"

    def message(self) -> str:
        c = self.configuration.label()
        ps = ", ".join(f"{p:g}" for p in self.uncovered_ps)
        if self.status == "UNCOVERED":
            return (
                f"UNCOVERED {c} (p={ps}): no requirement in scope; widen a SCOPE line or "
                f"declare '// OUT_OF_SCOPE ...: reason' in the requirements file"
            )
        if self.status == "OUT_OF_SCOPE":
            return f"OUT_OF_SCOPE {c} (p={ps}): {self.out_of_scope.reason} ({self.out_of_scope.location})"
        return f"COVERED {c}: {', '.join(self.requirements)}"


@dataclass(frozen=True)
class Coverage:
    configurations: tuple[ConfigurationCoverage, ...]

    def with_status(self, status: str) -> list[ConfigurationCoverage]:
        return [c for c in self.configurations if c.status == status]

    @property
    def uncovered(self) -> list[ConfigurationCoverage]:
        return self.with_status("UNCOVERED")

    @property
    def out_of_scope(self) -> list[ConfigurationCoverage]:
        return self.with_status("OUT_OF_SCOPE")

    @property
    def ok(self) -> bool:
        return not self.uncovered

    def rows(self) -> list[dict[str, Any]]:
        """One row per configuration (for the report)."""
        out = []
        for c in self.configurations:
            cf = c.configuration
            out.append(
                {
                    "robot": cf.robot,
                    "strategy": cf.strategy,
                    "design_mix": cf.design_mix,
                    "params": " ".join(f"{k}={v}" for k, v in cf.params),
                    "p": " ".join(f"{p:g}" for p in c.ps),
                    "coverage": c.status,
                    "requirements": ", ".join(c.requirements),
                    "note": (
                        f"{c.out_of_scope.reason} ({c.out_of_scope.location})"
                        if c.out_of_scope and c.uncovered_ps
                        else ""
                    ),
                }
            )
        return out


def coverage(req_file: RequirementFile, records: Sequence[Record]) -> Coverage:
    """Which requirements apply to every swept configuration (from the points' coordinates,
    whether or not the point succeeded: a failed point is an ERROR verdict, not a gap)."""
    groups: dict[Configuration, list[Point]] = {}
    for rec in records:
        pt = rec.point
        cfg = Configuration(pt.robot, pt.strategy, float(pt.design_mix), tuple(pt.overrides), rec.params_file)
        groups.setdefault(cfg, []).append(pt)
    out = []
    for cfg, pts in groups.items():
        names: list[str] = []
        uncovered: list[Point] = []
        for pt in pts:
            in_scope = [r.name for r in req_file.requirements if r.in_scope(pt, cfg.params_file)]
            names += [n for n in in_scope if n not in names]
            if not in_scope:
                uncovered.append(pt)
        # excused only when every uncovered point is declared out of scope
        excuses = [
            next((o for o in req_file.out_of_scope if o.condition.matches(pt, cfg.params_file)), None)
            for pt in uncovered
        ]
        excuse = excuses[0] if excuses and all(excuses) else None
        out.append(
            ConfigurationCoverage(
                cfg,
                tuple(sorted({float(p.p) for p in pts}, reverse=True)),
                tuple(names),
                tuple(sorted({float(p.p) for p in uncovered}, reverse=True)),
                excuse,
            )
        )
    return Coverage(tuple(out))
