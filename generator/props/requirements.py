"""Requirements: bounded properties of properties/requirements.props with their rationale,
scope and expected failures, evaluated against sweep records; and the coverage of a sweep
by them (which requirements apply to every swept configuration).

Comment conventions above a property (see the file's header):
    // RATIONALE: one line
    // SCOPE: x=0,1,2 robot=high,low
    // XFAIL (x=0,p=0.9): reason
and, anywhere in the file, a configuration left out of every requirement on purpose:
    // OUT_OF_SCOPE robot=medium: reason

Keys of SCOPE / XFAIL / OUT_OF_SCOPE: ``robot``, ``x``, ``strategy``, ``design_mix``, ``p``,
``params`` (the parameter file the sweep read, by its name with or without ``.toml``:
``params=paper`` scopes a line to the default set, so a second parameter set such as the
calibrated one carries its own expectations) and any swept parameter by its dotted name
(``fatigue.k_work=0.2``); values are comma-separated alternatives. An unknown key or a malformed line is a
:class:`PropertyFileError` naming ``file:line`` (a typo must not silently empty a scope).

Strict expected failures: a point that an XFAIL line covers but that *passes* is an XPASS,
and verify fails on it naming the XFAIL line (its reason no longer describes the system).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from generator.errors import PropertyFileError
from generator.paths import REQUIREMENTS_FILE, ROOT
from generator.props.files import read_properties
from generator.props.pctl import bound_of
from generator.tolerances import same_float

if TYPE_CHECKING:   # annotations only: records are the pipeline's (a layer above)
    from generator.pipeline.records import Point, Record

POINT_KEYS = ("robot", "x", "strategy", "design_mix", "p")
PARAMS_KEY = "params"      # the record's parameter file (not a coordinate of the point)
_XFAIL = re.compile(r"^XFAIL\s*\(([^)]*)\)\s*:\s*(.*)$")
_OUT_OF_SCOPE = re.compile(r"^OUT_OF_SCOPE\b\s*(.*?)\s*:\s*(.*)$")
_COMMENT = re.compile(r"^\s*//\s?(.*)$")


@dataclass(frozen=True)
class Condition:
    """A conjunction of ``key=v1,v2`` alternatives on a sweep point."""

    items: tuple[tuple[str, tuple[str, ...]], ...]

    def matches(self, point: Point, params_file: str | None = None) -> bool:
        """Whether the point (of a sweep that read ``params_file``) meets every item; a
        ``params`` item never matches a point whose parameter file is unknown."""
        return all(any(_params_matches(params_file, a) if k == PARAMS_KEY
                       else _matches(_point_value(point, k), a) for a in allowed)
                   for k, allowed in self.items)

    def text(self) -> str:
        return " ".join(f"{k}={','.join(v)}" for k, v in self.items)


@dataclass(frozen=True)
class _ConditionLine:
    """A comment line of the requirement file that names points and gives a reason."""

    condition: Condition
    reason: str
    source: str
    line: int

    @property
    def location(self) -> str:
        return f"{self.source}:{self.line}"


@dataclass(frozen=True)
class ExpectedFailure(_ConditionLine):
    """One XFAIL line: where it is, which points it covers, and why they fail."""


@dataclass(frozen=True)
class OutOfScope(_ConditionLine):
    """One OUT_OF_SCOPE line: configurations no requirement is meant to cover."""


@dataclass(frozen=True)
class Requirement:
    name: str
    text: str
    rationale: str
    scope: dict[str, tuple[str, ...]]                 # {} = every point
    xfail: tuple[tuple[dict[str, str], str], ...]     # (condition, reason) per XFAIL line
    op: str
    bound: float
    source: str = ""
    line: int = 0
    expected_failures: tuple[ExpectedFailure, ...] = ()   # the XFAIL lines, with locations

    def in_scope(self, point: Point, params_file: str | None = None) -> bool:
        return Condition(tuple(self.scope.items())).matches(point, params_file)

    def expected_failure(self, point: Point, params_file: str | None = None
                         ) -> ExpectedFailure | None:
        for xf in self.expected_failures:
            if xf.condition.matches(point, params_file):
                return xf
        return None


@dataclass(frozen=True)
class RequirementFile:
    path: Path
    requirements: tuple[Requirement, ...]
    out_of_scope: tuple[OutOfScope, ...]


def _point_value(point: Point, key: str) -> Any:
    try:
        return point.field(key)
    except KeyError:        # an override the point does not have
        return None


def _params_matches(params_file: str | None, wanted: str) -> bool:
    """``paper`` or ``paper.toml`` names .../paper.toml (the file name, not its folder)."""
    if not params_file:
        return False
    name = Path(params_file).name
    return wanted in (name, Path(name).stem)


def _matches(value: Any, wanted: str) -> bool:
    if isinstance(value, bool) or value is None:
        return str(value) == wanted
    if isinstance(value, (int, float)):
        try:
            return same_float(float(value), float(wanted))
        except ValueError:
            return False
    return str(value) == wanted


def _condition(text: str, where: str, sep: str = " ") -> Condition:
    """``robot=high,low x=0`` (or ``x=0,p=0.9`` inside XFAIL parentheses) as a Condition."""
    items: list[tuple[str, tuple[str, ...]]] = []
    if sep == ",":   # XFAIL (k=v,k=v): one value per key, keys separated by commas
        parts = [p for p in (s.strip() for s in text.split(",")) if p]
    else:
        parts = text.split()
    for part in parts:
        k, eq, v = part.partition("=")
        k = k.strip()
        if not eq or not k or not v.strip():
            raise PropertyFileError(f"{where}: expected key=value, got {part!r}")
        if k not in POINT_KEYS + (PARAMS_KEY,) and "." not in k:
            raise PropertyFileError(
                f"{where}: unknown key {k!r}; expected one of "
                f"{', '.join(POINT_KEYS + (PARAMS_KEY,))} or a dotted parameter name "
                f"(e.g. fatigue.k_work)")
        vals = tuple(s.strip() for s in v.split(",")) if sep == " " else (v.strip(),)
        items.append((k, vals))
    return Condition(tuple(items))


def _rel(path: Path) -> str:
    p = path.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def read_requirement_file(path: Path = REQUIREMENTS_FILE) -> RequirementFile:
    """The bounded properties of ``path`` with their RATIONALE / SCOPE / XFAIL lines, and
    the file's OUT_OF_SCOPE declarations. Properties without a bound are not requirements."""
    path = Path(path)
    source = _rel(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise PropertyFileError(f"{path}: cannot read requirements ({exc.strerror})") from None
    out_of_scope = []
    for i, raw in enumerate(lines, 1):
        m = _COMMENT.match(raw)
        if not m:
            continue
        body = m.group(1).strip()
        if body.startswith("OUT_OF_SCOPE"):
            o = _OUT_OF_SCOPE.match(body)
            if not o or not o.group(1) or not o.group(2).strip():
                raise PropertyFileError(f"{source}:{i}: expected "
                                        f"'// OUT_OF_SCOPE key=value ...: reason', got {raw.strip()!r}")
            out_of_scope.append(OutOfScope(_condition(o.group(1), f"{source}:{i}"),
                                           o.group(2).strip(), source, i))
    reqs = []
    for prop in read_properties(path=path):
        b = bound_of(prop.text)
        if b is None:
            continue
        rationale, scope, xfail = "", Condition(()), []
        # the comment block directly above the property, with its line numbers
        j = prop.line - 1
        block: list[tuple[int, str]] = []
        while j >= 1 and _COMMENT.match(lines[j - 1]):
            block.insert(0, (j, _COMMENT.match(lines[j - 1]).group(1).strip()))
            j -= 1
        for i, line in block:
            where = f"{source}:{i}"
            if line.startswith("RATIONALE:"):
                rationale = line.split(":", 1)[1].strip()
            elif line.startswith("SCOPE:"):
                scope = _condition(line.split(":", 1)[1], where)
            elif line.startswith("XFAIL"):
                m = _XFAIL.match(line)
                if not m or not m.group(2).strip():
                    raise PropertyFileError(f"{where}: expected '// XFAIL (key=value,...): "
                                            f"reason', got {line!r}")
                xfail.append(ExpectedFailure(_condition(m.group(1), where, sep=","),
                                             m.group(2).strip(), source, i))
        reqs.append(Requirement(
            prop.name, prop.text, rationale, dict(scope.items),
            tuple(({k: v[0] for k, v in x.condition.items}, x.reason) for x in xfail),
            b[0], b[1], source, prop.line, tuple(xfail)))
    return RequirementFile(path, tuple(reqs), tuple(out_of_scope))


def read_requirements(path: Path = REQUIREMENTS_FILE) -> list[Requirement]:
    return list(read_requirement_file(path).requirements)


@dataclass(frozen=True)
class Verdict:
    requirement: Requirement
    point: Point
    holds: bool | None
    value: float | None
    margin: float | None
    xfail: ExpectedFailure | None
    error: str | None

    @property
    def expected_failure(self) -> str | None:
        return self.xfail.reason if self.xfail else None

    @property
    def status(self) -> str:
        if self.error or self.holds is None:
            return "ERROR"
        if self.holds:
            return "XPASS" if self.xfail else "PASS"
        return "XFAIL" if self.xfail else "FAIL"

    def message(self) -> str:
        """One line for the summary; an XPASS names the XFAIL line to update."""
        pt = self.point
        head = (f"{self.status} {self.requirement.name} robot={pt.robot} x={pt.x} "
                f"design_mix={pt.design_mix:g} p={pt.p:g}"
                + "".join(f" {k}={v}" for k, v in pt.overrides))
        if self.status == "ERROR":
            return f"{head}: {self.error}"
        val = f"value={self.value:.6g}" if isinstance(self.value, (int, float)) else \
            f"value={self.value}"
        text = f"{head}: {val}, bound {self.requirement.op} {self.requirement.bound:g}"
        if self.status == "XPASS":
            text += (f"; it passes although {self.xfail.location} expects it to fail "
                     f"({self.xfail.reason!r}): update or remove that XFAIL line")
        return text


def evaluate(requirements: Sequence[Requirement], records: Sequence[Record]) -> list[Verdict]:
    """One verdict per (record, requirement in scope), from the primary engine's results."""
    verdicts = []
    for rec in records:
        pt = rec.point
        for req in requirements:
            if not req.in_scope(pt, rec.params_file):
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
                                    req.expected_failure(pt, rec.params_file), None))
    return verdicts


# --- coverage ---------------------------------------------------------------------


@dataclass(frozen=True)
class Configuration:
    """A swept configuration: robot, strategy, design mix and parameter set (the task mixes
    p it was evaluated at are its points)."""

    robot: str
    strategy: str
    design_mix: float
    params: tuple[tuple[str, Any], ...]
    params_file: str | None = None      # the sweep's parameter file (a `params=` key)

    def label(self) -> str:
        extra = "".join(f" {k}={v}" for k, v in self.params)
        return f"robot={self.robot} strategy={self.strategy} design_mix={self.design_mix:g}{extra}"


@dataclass(frozen=True)
class ConfigurationCoverage:
    configuration: Configuration
    ps: tuple[float, ...]                    # the task mixes swept for it
    requirements: tuple[str, ...]            # requirements in scope at some of its points
    uncovered_ps: tuple[float, ...]          # task mixes with no requirement in scope
    out_of_scope: OutOfScope | None          # the declaration that excuses the uncovered ps

    @property
    def status(self) -> str:
        if not self.uncovered_ps:
            return "COVERED"
        return "OUT_OF_SCOPE" if self.out_of_scope else "UNCOVERED"

    def message(self) -> str:
        c = self.configuration.label()
        ps = ", ".join(f"{p:g}" for p in self.uncovered_ps)
        if self.status == "UNCOVERED":
            return (f"UNCOVERED {c} (p={ps}): no requirement in scope; widen a SCOPE line or "
                    f"declare '// OUT_OF_SCOPE ...: reason' in the requirements file")
        if self.status == "OUT_OF_SCOPE":
            return (f"OUT_OF_SCOPE {c} (p={ps}): {self.out_of_scope.reason} "
                    f"({self.out_of_scope.location})")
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
            out.append({"robot": cf.robot, "strategy": cf.strategy, "design_mix": cf.design_mix,
                        "params": " ".join(f"{k}={v}" for k, v in cf.params),
                        "p": " ".join(f"{p:g}" for p in c.ps), "coverage": c.status,
                        "requirements": ", ".join(c.requirements),
                        "note": (f"{c.out_of_scope.reason} ({c.out_of_scope.location})"
                                 if c.out_of_scope and c.uncovered_ps else "")})
        return out


def coverage(req_file: RequirementFile, records: Sequence[Record]) -> Coverage:
    """Which requirements apply to every swept configuration (from the points' coordinates,
    whether or not the point succeeded: a failed point is an ERROR verdict, not a gap)."""
    groups: dict[Configuration, list[Point]] = {}
    for rec in records:
        pt = rec.point
        cfg = Configuration(pt.robot, pt.strategy, float(pt.design_mix), tuple(pt.overrides),
                            rec.params_file)
        groups.setdefault(cfg, []).append(pt)
    out = []
    for cfg, pts in groups.items():
        names: list[str] = []
        uncovered: list[Point] = []
        for pt in pts:
            in_scope = [r.name for r in req_file.requirements
                        if r.in_scope(pt, cfg.params_file)]
            names += [n for n in in_scope if n not in names]
            if not in_scope:
                uncovered.append(pt)
        # excused only when every uncovered point is declared out of scope
        excuses = [next((o for o in req_file.out_of_scope
                         if o.condition.matches(pt, cfg.params_file)), None)
                   for pt in uncovered]
        excuse = excuses[0] if excuses and all(excuses) else None
        out.append(ConfigurationCoverage(
            cfg, tuple(sorted({float(p.p) for p in pts}, reverse=True)), tuple(names),
            tuple(sorted({float(p.p) for p in uncovered}, reverse=True)), excuse))
    return Coverage(tuple(out))
