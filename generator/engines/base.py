"""The one engine interface: model + named properties + constants in, typed results out.

Engines are small frozen objects. ``check`` runs one constant binding; ``check_sweep``
runs many (the PRISM engine uses one JVM for all of them). A property that fails does
not stop the others: its :class:`PropertyResult` carries ``error`` instead of a value.
Errors that start with ``UNSUPPORTED:`` mean "this engine cannot answer this query"
(never a wrong answer, never a silent relaxation).
"""

from __future__ import annotations

__all__ = [
    "AT_BOUND",
    "CheckRun",
    "Engine",
    "PropertyResult",
    "RESULT_KINDS",
    "TIMED_OUT",
    "UNSUPPORTED",
    "error_result",
    "format_bounds",
    "format_number",
    "format_result",
    "result_to_json",
    "run_to_json",
    "timed_out_result",
    "undeclared_label",
    "withdrawn_at_bound",
]

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from generator.props.constants import format_binding, format_constant_value
from generator.props.files import NamedProperty

UNSUPPORTED = "UNSUPPORTED: "

RESULT_KINDS = (
    "exact",  # exact rational arithmetic (``exact`` holds the fraction)
    "sound-bounds",  # floating point with guaranteed lower/upper bounds (Storm's sound default)
    "numeric",  # floating point without guaranteed bounds
    "pomdp-lower",  # POMDP: only a lower bound is known
    "pomdp-upper",  # POMDP: only an upper bound is known
    "pomdp-bounds",  # POMDP: lower and upper bound (value only if they coincide)
    "estimate",  # statistical estimate (simulation); lower/upper = confidence interval
    "parametric",  # rational function in the open parameters (``exact`` holds it)
    "pareto",  # multi-objective Pareto curve: ``points`` holds its vertices (objectives in order)
)


@dataclass(frozen=True)
class PropertyResult:
    name: str
    text: str
    value: float | bool | None
    exact: str | None  # fraction text when exact ("61/25"), rational function when parametric
    lower: float | None
    upper: float | None
    kind: str  # one of RESULT_KINDS
    error: str | None
    seconds: float
    note: str | None = None  # e.g. "belief exploration incomplete", "discretisation failed: ..."
    # the engine ran out of its time budget (generator/tolerances.ENGINE_TIME_BUDGET) before
    # it decided this property: no value, ``error`` says which budget; the verdict layer
    # reads it as INCONCLUSIVE, never as PASS or FAIL
    timed_out: bool = False
    points: tuple[tuple[float, ...], ...] = ()  # kind "pareto": the Pareto curve's vertices

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def unsupported(self) -> bool:
        return self.error is not None and self.error.startswith(UNSUPPORTED)

    @property
    def exact_fraction(self) -> Fraction | None:
        if self.exact is None or self.kind != "exact":
            return None
        try:
            return Fraction(self.exact)
        except (ValueError, ZeroDivisionError):
            return None


@dataclass(frozen=True)
class CheckRun:
    engine: str
    engine_version: str
    constants: dict[str, Any]
    states: int | None
    transitions: int | None
    choices: int | None
    observations: int | None
    build_seconds: float
    results: tuple[PropertyResult, ...]
    model_type: str | None = None  # "DTMC", "CTMC", "MDP", "POMDP", ...
    notes: tuple[str, ...] = field(default=())
    precision: str | None = None  # how the numbers were computed, e.g. "PRISM -explicit -relative -epsilon 1e-10 ..."

    def result(self, name: str) -> PropertyResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(name)


@runtime_checkable
class Engine(Protocol):
    name: str

    def available(self) -> bool: ...

    def unavailable_reason(self) -> str: ...

    def version(self) -> str: ...

    def check(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        exact: bool = False,
    ) -> CheckRun: ...

    def check_sweep(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool = False,
    ) -> list[CheckRun]: ...


# An engine that withdraws a threshold verdict because the value lies at the bound (floating
# point cannot decide it, and it has no exact procedure) says so with this phrase in the error.
AT_BOUND = "too close to decide in floating point"


def withdrawn_at_bound(r: "PropertyResult") -> bool:
    """A verdict withdrawn because the value lies at the bound (see AT_BOUND)."""
    return r.error is not None and AT_BOUND in r.error


def error_result(prop: NamedProperty, message: str, *, seconds: float = 0.0) -> PropertyResult:
    """A result that carries an error instead of a value."""
    return PropertyResult(
        name=prop.name,
        text=prop.text,
        value=None,
        exact=None,
        lower=None,
        upper=None,
        kind="numeric",
        error=message,
        seconds=seconds,
    )


def undeclared_label(prop: NamedProperty, name: str) -> str:
    """PRISM's words for a label the model lacks, at its place in the property's own file:
    ``Undeclared label (""dnoe"", line 1, column 9)`` (PRISM doubles the quotes). Both
    engines say it so (PRISM's own line would count in the file hrc writes for it)."""
    at = prop.text.find(f'"{name}"')
    where = ""
    if at >= 0:
        before = prop.text[:at]
        line = prop.line + before.count("\n")
        column = prop.column + at if "\n" not in before else at - before.rfind("\n")
        where = f", line {line}, column {column}"
    return f'Undeclared label (""{name}""{where})'


TIMED_OUT = "timed out: "


def timed_out_result(prop: NamedProperty, budget: float, why: str, *, seconds: float = 0.0) -> PropertyResult:
    """A result for a property the engine did not decide within its time budget."""
    return replace(
        error_result(
            prop, f"{TIMED_OUT}{why} (time budget {budget:g} s per property; --budget raises it)", seconds=seconds
        ),
        timed_out=True,
    )


def format_number(x: float) -> str:
    if math.isinf(x):
        return "Infinity" if x > 0 else "-Infinity"
    if math.isnan(x):
        return "NaN"
    return f"{x:.10g}"


def format_result(result: PropertyResult, *, exact: bool = False) -> str:
    """Human-readable value: ``0.488``, ``61/25``, ``true``, ``[0.8, 0.865]``, ``Error: ...``."""
    if result.error is not None:
        return result.error if result.unsupported else f"Error: {result.error}"
    if isinstance(result.value, bool):
        return "true" if result.value else "false"
    if result.kind == "parametric" and result.exact is not None:
        return result.exact
    if result.kind == "pareto":
        return "[" + ",".join("(" + ",".join(format_number(x) for x in pt) + ")" for pt in result.points) + "]"
    if exact and result.exact is not None:
        return result.exact
    if result.kind.startswith("pomdp"):
        lo = format_number(result.lower) if result.lower is not None else "?"
        hi = format_number(result.upper) if result.upper is not None else "?"
        if result.value is not None:
            return format_number(result.value)
        return f"[{lo}, {hi}]"
    if result.value is None:
        return "-"
    return format_number(result.value)


def format_bounds(result: PropertyResult) -> str:
    if result.lower is None and result.upper is None:
        return ""
    lo = format_number(result.lower) if result.lower is not None else "?"
    hi = format_number(result.upper) if result.upper is not None else "?"
    return f"[{lo}, {hi}]"


def _json_value(v: object) -> object:
    if isinstance(v, bool) or v is None or isinstance(v, (int, str)):
        return v
    if isinstance(v, float):
        return v if math.isfinite(v) else ("Infinity" if v > 0 else "-Infinity" if v < 0 else "NaN")
    if isinstance(v, Fraction):
        return format_constant_value(v)
    return str(v)


def result_to_json(result: PropertyResult) -> dict[str, object]:
    return {
        "name": result.name,
        "text": result.text,
        "value": _json_value(result.value),
        "exact": result.exact,
        "lower": _json_value(result.lower),
        "upper": _json_value(result.upper),
        "kind": result.kind,
        "error": result.error,
        "seconds": result.seconds,
        "note": result.note,
        "timed_out": result.timed_out,
    }


def run_to_json(run: CheckRun) -> dict[str, object]:
    return {
        "engine": run.engine,
        "engine_version": run.engine_version,
        "constants": {k: _json_value(v) for k, v in run.constants.items()},
        "constants_text": format_binding(run.constants),
        "model_type": run.model_type,
        "states": run.states,
        "transitions": run.transitions,
        "choices": run.choices,
        "observations": run.observations,
        "build_seconds": run.build_seconds,
        "results": [result_to_json(r) for r in run.results],
        "notes": list(run.notes),
        "precision": run.precision,
    }
