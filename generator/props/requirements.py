"""Requirements: bounded properties of properties/requirements.props with their rationale,
scope and expected failures, evaluated against sweep records.

Comment conventions above a property (see the file's header):
    // RATIONALE: one line
    // SCOPE: x=0,1,2 robot=high,low
    // XFAIL (x=0,p=0.9): reason
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from generator.paths import REQUIREMENTS_FILE
from generator.props.files import read_properties
from generator.props.pctl import bound_of
from generator.tolerances import same_float

if TYPE_CHECKING:   # annotations only: records are the pipeline's (a layer above)
    from generator.pipeline.records import Point, Record
_XFAIL = re.compile(r"XFAIL\s*\(([^)]*)\)\s*:\s*(.*)")


@dataclass(frozen=True)
class Requirement:
    name: str
    text: str
    rationale: str
    scope: dict[str, tuple[str, ...]]
    xfail: tuple[tuple[dict[str, str], str], ...]
    op: str
    bound: float

    def in_scope(self, point: Point) -> bool:
        return all(any(_matches(_field(point, k), a) for a in allowed)
                   for k, allowed in self.scope.items())

    def expected_failure(self, point: Point) -> str | None:
        for cond, reason in self.xfail:
            if all(_matches(_field(point, k), v) for k, v in cond.items()):
                return reason
        return None


def _field(point: Point, name: str) -> Any:
    try:
        return point.field(name)
    except KeyError:
        return None


def _matches(value: Any, wanted: str) -> bool:
    if isinstance(value, float):
        try:
            return same_float(value, float(wanted))
        except ValueError:
            return False
    return str(value) == wanted


@dataclass(frozen=True)
class Verdict:
    requirement: Requirement
    point: Point
    holds: bool | None
    value: float | None
    margin: float | None
    expected_failure: str | None
    error: str | None

    @property
    def status(self) -> str:
        if self.error or self.holds is None:
            return "ERROR"
        if self.holds:
            return "XPASS" if self.expected_failure else "PASS"
        return "XFAIL" if self.expected_failure else "FAIL"


def read_requirements(path: Path = REQUIREMENTS_FILE) -> list[Requirement]:
    out = []
    for prop in read_properties(path=path):
        b = bound_of(prop.text)
        if b is None:
            continue
        rationale, scope, xfail = "", {}, []
        for line in prop.comment.splitlines():
            line = line.strip().lstrip("/").strip()
            if line.startswith("RATIONALE:"):
                rationale = line.split(":", 1)[1].strip()
            elif line.startswith("SCOPE:"):
                for part in line.split(":", 1)[1].split():
                    k, _, v = part.partition("=")
                    scope[k] = tuple(v.split(","))
            else:
                m = _XFAIL.match(line)
                if m:
                    cond = dict(kv.split("=", 1) for kv in m.group(1).split(",") if "=" in kv)
                    xfail.append(({k.strip(): v.strip() for k, v in cond.items()}, m.group(2)))
        out.append(Requirement(prop.name, prop.text, rationale, scope, tuple(xfail), b[0], b[1]))
    return out


def evaluate(requirements: Sequence[Requirement], records: Sequence[Record]) -> list[Verdict]:
    """One verdict per (record, requirement in scope), from the primary engine's results."""
    verdicts = []
    for rec in records:
        pt = rec.point
        for req in requirements:
            if not req.in_scope(pt):
                continue
            if not rec.ok:
                verdicts.append(Verdict(req, pt, None, None, None, None, rec.error))
                continue
            r, rv = rec.result(req.name), rec.result(f"{req.name}__value")
            err = (r.error if r else None) or (rv.error if rv else None)
            if r is None or err:
                verdicts.append(Verdict(req, pt, None, None, None, None,
                                        err or f"{req.name} not checked"))
                continue
            value = rv.value if rv else None
            margin = None
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                margin = value - req.bound if req.op in (">=", ">") else req.bound - value
            verdicts.append(Verdict(req, pt, bool(r.value), value, margin,
                                    req.expected_failure(pt), None))
    return verdicts
