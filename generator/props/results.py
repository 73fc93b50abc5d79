"""``// RESULT`` annotations, read the way PRISM's test harness reads them.

PRISM (``Property.getExpectedResultString``) finds ``RESULT[ (c=v,...)]: value`` anywhere in
a property's comment and takes the value as the first whitespace-free token after the colon,
so ``5/6 = 0.833333``, ``1.2 // = 1+(...)`` and ``[2.8496,2.8750] (grid resolution 16)``
mean ``5/6``, ``1.2`` and ``[2.8496,2.8750]``. The first annotation whose constants all match
the run is the one checked. A value is one of: ``?`` (not checked), ``Error`` /
``Error:word1,word2`` (an error whose message contains the words), ``true``/``false``,
``Infinity``/``-Infinity``/``NaN``, a decimal or ``a/b``, an interval ``[lo,hi]``,
``~value`` (approximate: never compared exactly), or any PRISM expression over numbers and
the run's constants (``3+2/5+7+5/7``, ``1-1/N``), evaluated when the run is known.
"""

from __future__ import annotations

__all__ = [
    "RESULT_KINDS",
    "RESULT_PATTERN",
    "ResultAnnotation",
    "apply_binary",
    "apply_function",
    "evaluate_constant_expression",
    "parse_result_constants",
    "parse_result_value",
    "results_in_comment",
]

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from generator.props.constants import binding_matches
from generator.props.prism_lang import Binary, Func, Ident, Lit, Node, PrismSyntaxError, Unary, Ite, parse_expression

RESULT_KINDS = ("number", "bool", "infinity", "nan", "unknown", "interval", "error", "expression", "invalid", "pareto")

# PRISM's own pattern: RESULT[ \t]*(\(([^\)]+)\))?[ \t]*:[ \t]*([^ \t\n\r]+)
RESULT_PATTERN = re.compile(r"RESULT[ \t]*(?:\((?P<consts>[^)]+)\))?[ \t]*:[ \t]*(?P<value>[^ \t\n\r]+)")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_FRACTION = re.compile(r"-?\d+/\d+")


@dataclass(frozen=True)
class ResultAnnotation:
    """An expected value from a ``// RESULT`` comment."""

    text: str  # the value token as written, e.g. "0.488", "[0.8,0.9]", "Error:not observable"
    line: int
    constants: tuple[tuple[str, str], ...] = ()  # ("N", "2") from "RESULT (N=2):"
    kind: str = "number"  # one of RESULT_KINDS
    number: Fraction | float | None = None  # exact for decimals/fractions; ±inf for Infinity
    boolean: bool | None = None
    lower: Fraction | None = None  # interval bounds
    upper: Fraction | None = None
    error: str | None = None  # kind "error": the expected message words ("" = any); "invalid": why
    approximate: bool = False  # "~value"
    points: tuple[tuple[float, float], ...] = ()  # kind "pareto": [(x1,y1),(x2,y2),...]

    def applies_to(self, binding: Mapping[str, object]) -> bool:
        """True when the annotation's constants all have these values in ``binding``."""
        return binding_matches(binding, dict(self.constants))

    def describe(self) -> str:
        where = ",".join(f"{k}={v}" for k, v in self.constants)
        return f"RESULT ({where}): {self.text}" if where else f"RESULT: {self.text}"

    def resolved(self, constants: Mapping[str, object]) -> "ResultAnnotation":
        """An ``expression`` annotation evaluated with the run's constants (others unchanged)."""
        if self.kind != "expression":
            return self
        try:
            value = evaluate_constant_expression(parse_expression(self.text.lstrip("~")), constants)
        except (PrismSyntaxError, ValueError, ZeroDivisionError, KeyError) as exc:
            why = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            return _invalid(self, f"invalid RESULT specification {self.text!r}: {why}")
        if isinstance(value, bool):
            return ResultAnnotation(
                text=self.text, line=self.line, constants=self.constants, kind="bool", boolean=value
            )
        return ResultAnnotation(
            text=self.text,
            line=self.line,
            constants=self.constants,
            kind="number",
            number=value,
            approximate=self.approximate,
        )


def _invalid(a: ResultAnnotation, why: str) -> ResultAnnotation:
    return ResultAnnotation(text=a.text, line=a.line, constants=a.constants, kind="invalid", error=why)


def parse_result_value(text: str, *, line: int = 0, constants: tuple[tuple[str, str], ...] = ()) -> ResultAnnotation:
    """The annotation for one value token (never raises: a bad value is kind ``invalid``)."""
    s = text.strip()
    common: dict[str, Any] = {"text": s, "line": line, "constants": constants}
    low = s.lower()
    if s == "?":
        return ResultAnnotation(kind="unknown", **common)
    if s.startswith("Error"):
        rest = s[5:]
        if rest and not rest.startswith(":"):
            return ResultAnnotation(
                kind="invalid", error=f"bad RESULT value {s!r}: expected Error or Error:words", **common
            )
        return ResultAnnotation(kind="error", error=rest[1:].strip() if rest else "", **common)
    approx = s.startswith("~")
    body = s[1:] if approx else s
    if low in ("true", "false"):
        return ResultAnnotation(kind="bool", boolean=low == "true", **common)
    if body in ("Infinity", "+Infinity", "-Infinity"):
        return ResultAnnotation(
            kind="infinity", number=float("-inf") if body.startswith("-") else float("inf"), **common
        )
    if body == "NaN":
        return ResultAnnotation(kind="nan", number=float("nan"), **common)
    if re.fullmatch(r"\[\s*\(.*\)\s*\]", body):  # a Pareto curve, PRISM's checkParetoAgainstExpectedResultString
        try:
            pts = tuple((float(a), float(b)) for a, b in re.findall(r"\(([^,]*),([^)]*)\)", body))
        except ValueError:
            pts = ()
        if not pts:
            return ResultAnnotation(
                kind="invalid", error=f"bad RESULT Pareto curve {s!r}: expected [(x,y),...]", **common
            )
        return ResultAnnotation(kind="pareto", points=pts, **common)
    m = re.fullmatch(r"\[([^,]+),([^,]+)\]", body)
    if m:
        try:
            lo, hi = Fraction(m.group(1).strip()), Fraction(m.group(2).strip())
        except ValueError:
            return ResultAnnotation(kind="invalid", error=f"bad RESULT interval {s!r}", **common)
        return ResultAnnotation(kind="interval", lower=lo, upper=hi, **common)
    if _FRACTION.fullmatch(body) or _DECIMAL.fullmatch(body):
        try:
            return ResultAnnotation(kind="number", number=Fraction(body), approximate=approx, **common)
        except ZeroDivisionError:
            return ResultAnnotation(kind="invalid", error=f"bad RESULT value {s!r}: division by zero", **common)
    try:
        parse_expression(body)
    except PrismSyntaxError as exc:
        return ResultAnnotation(kind="invalid", error=f"bad RESULT value {s!r}: {exc}", **common)
    return ResultAnnotation(kind="expression", approximate=approx, **common)


def parse_result_constants(text: str | None) -> tuple[tuple[str, str], ...]:
    """``N=2,p=0.5`` → (("N","2"),("p","0.5")); ValueError when malformed (PRISM: 'Badly formed')."""
    if not text or not text.strip():
        return ()
    pairs: list[tuple[str, str]] = []
    for part in text.split(","):
        if not part.strip():
            continue
        name, eq, value = part.partition("=")
        if not eq or not _IDENT.fullmatch(name.strip()) or not value.strip() or "=" in value:
            raise ValueError(f"bad RESULT constants ({text}): expected (NAME=VALUE,...)")
        pairs.append((name.strip(), value.strip()))
    return tuple(pairs)


def results_in_comment(comment: str, *, line: int) -> list[ResultAnnotation]:
    """Every RESULT annotation in one comment line (PRISM searches the whole comment)."""
    out = []
    for m in RESULT_PATTERN.finditer(comment):
        try:
            consts = parse_result_constants(m.group("consts"))
        except ValueError as exc:
            out.append(ResultAnnotation(text=m.group("value"), line=line, kind="invalid", error=str(exc)))
            continue
        out.append(parse_result_value(m.group("value"), line=line, constants=consts))
    return out


# --- constant expressions (RESULT values) --------------------------------------------------------


def _number(v: object) -> Fraction | float | bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, float):
        return Fraction(repr(v)) if math.isfinite(v) else v
    if isinstance(v, (int, Fraction)):
        return Fraction(v)
    if isinstance(v, str):
        low = v.strip().lower()
        if low in ("true", "false"):
            return low == "true"
        return Fraction(v.strip())
    raise ValueError(f"not a number: {v!r}")


def evaluate_constant_expression(node: Node, constants: Mapping[str, object]) -> Fraction | float | bool:
    """Value of a PRISM expression over literals and constants (exact where possible)."""
    ev = lambda n: evaluate_constant_expression(n, constants)  # noqa: E731
    if isinstance(node, Lit):
        return node.value if isinstance(node.value, bool) else Fraction(node.value)
    if isinstance(node, Ident):
        if node.name not in constants:
            raise KeyError(f"unknown constant {node.name!r}")
        return _number(constants[node.name])
    if isinstance(node, Unary):
        a = ev(node.arg)
        if node.op == "()":
            return a
        if node.op == "!":
            return not a
        return -a
    if isinstance(node, Ite):
        return ev(node.then) if ev(node.cond) else ev(node.other)
    if isinstance(node, Binary):
        a, b = ev(node.left), ev(node.right)
        return apply_binary(node.op, a, b)
    if isinstance(node, Func):
        args = [ev(a) for a in node.args]
        return apply_function(node.name, args)
    raise ValueError(f"not a constant expression: {type(node).__name__}")


def apply_binary(op: str, a: Any, b: Any) -> Any:
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return Fraction(a) / Fraction(b) if not isinstance(a, float) and not isinstance(b, float) else a / b
    if op == "&":
        return bool(a) and bool(b)
    if op == "|":
        return bool(a) or bool(b)
    if op == "=>":
        return (not a) or bool(b)
    if op == "<=>":
        return bool(a) == bool(b)
    return {"=": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[op]


def apply_function(name: str, args: list[Any]) -> Any:
    if name == "min":
        return min(args)
    if name == "max":
        return max(args)
    if name == "floor" and len(args) == 1:
        return Fraction(math.floor(args[0]))
    if name == "ceil" and len(args) == 1:
        return Fraction(math.ceil(args[0]))
    if name == "round" and len(args) == 1:
        return Fraction(math.floor(args[0] + Fraction(1, 2)))
    if name == "pow" and len(args) == 2:
        base, exp = args
        if isinstance(exp, Fraction) and exp.denominator == 1 and not isinstance(base, float):
            return Fraction(base) ** int(exp)
        return float(base) ** float(exp)
    if name == "mod" and len(args) == 2:
        return Fraction(int(args[0]) % int(args[1]))
    if name == "log" and len(args) == 2:
        return math.log(float(args[0])) / math.log(float(args[1]))
    raise ValueError(f"unknown function {name}/{len(args)}")
