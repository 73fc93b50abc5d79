"""Requirements: bounded properties of properties/requirements.props with their rationale,
scope, expected failures and accepted inconclusive verdicts. Their verdicts are
:mod:`generator.pipeline.verdicts`; the coverage of a sweep by them is
:mod:`generator.props.coverage`.

Comment conventions above a property (see the file's header):
    // RATIONALE: one line
    // SCOPE: x=0,1,2 robot=high,low
    // XFAIL (x=0,p=0.9): reason
    // ACCEPT_INCONCLUSIVE (robot=high,x=2): reason    (no parentheses: every point)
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

__all__ = [
    "AcceptInconclusive",
    "Condition",
    "ExpectedFailure",
    "OutOfScope",
    "PARAMS_KEY",
    "POINT_KEYS",
    "Requirement",
    "RequirementFile",
    "read_requirement_file",
    "read_requirements",
]

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from generator.errors import PropertyFileError
from generator.paths import REQUIREMENTS_FILE, ROOT
from generator.props.files import NamedProperty, expand_property_text, read_properties
from generator.props.pctl import bound_of, classify
from generator.props.prism_lang import PrismSyntaxError, Query, parse_property
from generator.tolerances import same_float

if TYPE_CHECKING:  # annotations only: records are the pipeline's (a layer above)
    from generator.pipeline.records import Point

POINT_KEYS = ("robot", "x", "strategy", "design_mix", "p")
PARAMS_KEY = "params"  # the record's parameter file (not a coordinate of the point)
_XFAIL = re.compile(r"^XFAIL\s*\(([^)]*)\)\s*:\s*(.*)$")
_ACCEPT = re.compile(r"^ACCEPT_INCONCLUSIVE\s*(?:\(([^)]*)\))?\s*:\s*(.*)$")
_OUT_OF_SCOPE = re.compile(r"^OUT_OF_SCOPE\b\s*(.*?)\s*:\s*(.*)$")
_COMMENT = re.compile(r"^\s*//\s?(.*)$")


@dataclass(frozen=True)
class Condition:
    """A conjunction of ``key=v1,v2`` alternatives on a sweep point."""

    items: tuple[tuple[str, tuple[str, ...]], ...]

    def matches(self, point: Point, params_file: str | None = None) -> bool:
        """Whether the point (of a sweep that read ``params_file``) meets every item; a
        ``params`` item never matches a point whose parameter file is unknown."""
        return all(
            any(
                _params_matches(params_file, a) if k == PARAMS_KEY else _matches(_point_value(point, k), a)
                for a in allowed
            )
            for k, allowed in self.items
        )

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
class AcceptInconclusive(_ConditionLine):
    """One ``// ACCEPT_INCONCLUSIVE (key=value,...): reason`` line above a requirement: its
    INCONCLUSIVE verdicts at these points (no condition: every point) do not fail verify;
    the report lists them as accepted, with this reason and location."""


@dataclass(frozen=True)
class Requirement:
    name: str
    text: str
    rationale: str
    scope: dict[str, tuple[str, ...]]  # {} = every point
    xfail: tuple[tuple[dict[str, str], str], ...]  # (condition, reason) per XFAIL line
    op: str
    bound: float
    source: str = ""
    line: int = 0
    expected_failures: tuple[ExpectedFailure, ...] = ()  # the XFAIL lines, with locations
    error: str | None = None  # "file:line[:col]: ...": does not parse, bad bound
    accept_inconclusive: tuple[AcceptInconclusive, ...] = ()

    def in_scope(self, point: Point, params_file: str | None = None) -> bool:
        return Condition(tuple(self.scope.items())).matches(point, params_file)

    def expected_failure(self, point: Point, params_file: str | None = None) -> ExpectedFailure | None:
        for xf in self.expected_failures:
            if xf.condition.matches(point, params_file):
                return xf
        return None

    def accepted(self, point: Point, params_file: str | None = None) -> AcceptInconclusive | None:
        return next((a for a in self.accept_inconclusive if a.condition.matches(point, params_file)), None)


@dataclass(frozen=True)
class RequirementFile:
    path: Path
    requirements: tuple[Requirement, ...]
    out_of_scope: tuple[OutOfScope, ...]


def _point_value(point: Point, key: str) -> Any:
    try:
        return point.field(key)
    except KeyError:  # an override the point does not have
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
    if sep == ",":  # XFAIL (k=v,k=v): one value per key, keys separated by commas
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
                f"(e.g. fatigue.k_work)"
            )
        vals = tuple(s.strip() for s in v.split(",")) if sep == " " else (v.strip(),)
        items.append((k, vals))
    return Condition(tuple(items))


def _rel(path: Path) -> str:
    p = path.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def _problem(prop: NamedProperty, source: str) -> tuple[tuple[str, float, str] | None, str | None]:
    """(bound, None) of a requirement; (None, "file:line[:col]: message") when it does not
    parse or its bound is not a number; (None, None) for a property without a bound (a
    ``=?`` query or a state formula: not a requirement)."""
    text = expand_property_text(prop)
    try:
        tree = parse_property(text)
    except PrismSyntaxError as exc:
        col = f":{prop.column + exc.column}" if text == prop.text else ""
        return None, f"{source}:{prop.line}{col}: {prop.name}: syntax error: {exc}"
    b, q = bound_of(text), classify(text)
    if b is None:
        if q.is_operator and q.comparison not in (None, "=?"):
            return None, (
                f"{source}:{prop.line}: {prop.name}: the bound {q.threshold!r} is not a number (an undefined constant?)"
            )
        return None, None
    if isinstance(tree, Query) and tree.kind == "P" and not 0 <= b[1] <= 1:
        return None, f"{source}:{prop.line}: {prop.name}: probability bound {b[1]:g} is outside [0, 1]"
    return b, None


def read_requirement_file(path: Path = REQUIREMENTS_FILE) -> RequirementFile:
    """The bounded properties of ``path`` with their RATIONALE / SCOPE / XFAIL /
    ACCEPT_INCONCLUSIVE lines, and the file's OUT_OF_SCOPE declarations. A property without
    a bound is not a requirement; one that does not parse (or whose bound is not a number)
    is, with its ``error`` set: verify reports it as an ERROR verdict."""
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
                raise PropertyFileError(
                    f"{source}:{i}: expected '// OUT_OF_SCOPE key=value ...: reason', got {raw.strip()!r}"
                )
            out_of_scope.append(OutOfScope(_condition(o.group(1), f"{source}:{i}"), o.group(2).strip(), source, i))
    reqs = []
    for prop in read_properties(path=path):
        b, error = _problem(prop, source)
        if b is None and error is None:
            continue
        rationale, scope, xfail, accept = "", Condition(()), [], []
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
            elif line.startswith(("XFAIL", "ACCEPT_INCONCLUSIVE")):
                kind = "XFAIL" if line.startswith("XFAIL") else "ACCEPT_INCONCLUSIVE"
                m = (_XFAIL if kind == "XFAIL" else _ACCEPT).match(line)
                if not m or not m.group(2).strip():
                    raise PropertyFileError(f"{where}: expected '// {kind} (key=value,...): reason', got {line!r}")
                cls = ExpectedFailure if kind == "XFAIL" else AcceptInconclusive
                (xfail if kind == "XFAIL" else accept).append(
                    cls(_condition(m.group(1) or "", where, sep=","), m.group(2).strip(), source, i)
                )
        op, bound = (b[0], b[1]) if b is not None else ("", float("nan"))
        reqs.append(
            Requirement(
                prop.name,
                prop.text,
                rationale,
                dict(scope.items),
                tuple(({k: v[0] for k, v in x.condition.items}, x.reason) for x in xfail),
                op,
                bound,
                source,
                prop.line,
                tuple(xfail),
                error,
                tuple(accept),
            )
        )
    return RequirementFile(path, tuple(reqs), tuple(out_of_scope))


def read_requirements(path: Path = REQUIREMENTS_FILE) -> list[Requirement]:
    return list(read_requirement_file(path).requirements)
