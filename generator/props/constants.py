"""PRISM-style constant specifications: ``N=3,p=0.1:0.2:0.9,T=0:4``.

The syntax is that of PRISM's ``-const`` switch:

* parts are separated by commas, one part per constant;
* ``NAME=VALUE`` is a single value, ``NAME=LO:HI`` a range with step 1 and
  ``NAME=LO:STEP:HI`` a range with an explicit (positive) step;
* values are integers, decimals (``0.25``, ``1e-3``), fractions (``3/7``) or
  ``true``/``false`` (no ranges for Booleans).

Range arithmetic is exact (:class:`fractions.Fraction`, like PRISM's ``-exact`` mode), so
``p=0.1:0.1:0.9`` has exactly nine points and the last one is exactly ``9/10``.

The bindings are the cartesian product in PRISM's order: the *last* constant varies
fastest. PRISM orders constants by their declaration in the model file (then the
property file), not by their order in the switch; pass ``order=`` to reproduce that.
"""

from __future__ import annotations

__all__ = [
    "ConstantRange",
    "ConstantValue",
    "SYNTAX_HINT",
    "binding_matches",
    "format_binding",
    "format_constant_value",
    "parse_constant_ranges",
    "parse_constant_spec",
    "parse_value",
    "suggest_value",
    "values_equal",
]

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import product

from generator.tolerances import same_float
from generator.errors import HrcError

ConstantValue = int | float | bool | Fraction

SYNTAX_HINT = "expected NAME=VALUE, NAME=LO:HI or NAME=LO:STEP:HI separated by commas, e.g. N=3,p=0.1:0.1:0.9"

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_INT = re.compile(r"[+-]?\d+\Z")
_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\Z")


@dataclass(frozen=True)
class ConstantRange:
    """One part of a spec: a constant and the values it takes, in order."""

    name: str
    values: tuple[ConstantValue, ...]
    text: str  # the part as written, e.g. "p=0.1:0.2:0.9"


def _error(spec: str, problem: str) -> HrcError:
    return HrcError(f"bad constant spec {spec!r}: {problem}; {SYNTAX_HINT}")


def parse_value(text: str) -> ConstantValue:
    """One value: ``3`` → 3, ``0.1`` → Fraction(1, 10), ``3/7`` → Fraction(3, 7), ``true`` → True.

    Raises ValueError (without context) when ``text`` is not a value.
    """
    s = text.strip()
    if s == "true":
        return True
    if s == "false":
        return False
    if _INT.match(s):
        return int(s)
    if _DECIMAL.match(s):
        return Fraction(s)
    if s.count("/") == 1:
        num, den = s.split("/")
        if (_INT.match(num.strip()) or _DECIMAL.match(num.strip())) and (
            _INT.match(den.strip()) or _DECIMAL.match(den.strip())
        ):
            d = Fraction(den.strip())
            if d == 0:
                raise ValueError(f"division by zero in {text!r}")
            value = Fraction(num.strip()) / d
            return int(value) if value.denominator == 1 and "." not in s else value
    raise ValueError(f"{text!r} is not a number, fraction or Boolean")


def _parse_part(spec: str, part: str) -> ConstantRange:
    if "=" not in part:
        raise _error(spec, f"{part!r} has no '='")
    name, _, rhs = part.partition("=")
    name = name.strip()
    if not _NAME.match(name):
        raise _error(spec, f"{name!r} is not a constant name")
    pieces = [p.strip() for p in rhs.split(":")]
    if not 1 <= len(pieces) <= 3 or any(p == "" for p in pieces):
        raise _error(spec, f"{part!r} is not VALUE, LO:HI or LO:STEP:HI")
    try:
        parsed = [parse_value(p) for p in pieces]
    except ValueError as exc:
        raise _error(spec, f"in {part!r}: {exc}") from None
    if len(parsed) == 1:
        return ConstantRange(name=name, values=(parsed[0],), text=part.strip())
    if any(isinstance(v, bool) for v in parsed):
        raise _error(spec, f"{part!r}: Boolean constants cannot range")
    if len(parsed) == 2:
        lo, step, hi = parsed[0], 1, parsed[1]
    else:
        lo, step, hi = parsed
    if hi < lo:
        raise _error(spec, f"{part!r}: low value {pieces[0]} is higher than high value {pieces[-1]}")
    if step <= 0:
        raise _error(spec, f"{part!r}: step must be positive")
    all_int = all(isinstance(v, int) for v in (lo, step, hi))
    flo, fstep, fhi = Fraction(lo), Fraction(step), Fraction(hi)
    values: list[ConstantValue] = []
    k = 0
    while flo + k * fstep <= fhi:
        v = flo + k * fstep
        values.append(int(v) if all_int else v)
        k += 1
    return ConstantRange(name=name, values=tuple(values), text=part.strip())


def parse_constant_ranges(spec: str) -> list[ConstantRange]:
    """The parts of a spec, in the order written. An empty spec has no parts."""
    ranges: list[ConstantRange] = []
    seen: set[str] = set()
    for part in spec.split(","):
        if not part.strip():
            continue
        rng = _parse_part(spec, part)
        if rng.name in seen:
            raise _error(spec, f"constant {rng.name!r} is defined twice")
        seen.add(rng.name)
        ranges.append(rng)
    return ranges


def parse_constant_spec(spec: str, *, order: Sequence[str] | None = None) -> list[dict[str, ConstantValue]]:
    """All bindings of a spec: the cartesian product, last constant fastest.

    ``order`` (e.g. the model's undefined constants in declaration order) decides the
    nesting; constants not named in ``order`` come after, in spec order. An empty spec
    gives one empty binding.
    """
    ranges = parse_constant_ranges(spec)
    if order is not None:
        rank = {name: i for i, name in enumerate(order)}
        ranges.sort(key=lambda r: rank.get(r.name, len(rank)))  # stable: keeps spec order otherwise
    names = [r.name for r in ranges]
    return [dict(zip(names, combo)) for combo in product(*(r.values for r in ranges))]


def format_constant_value(value: object) -> str:
    """``Fraction(1, 10)`` → ``0.1``, ``Fraction(1, 3)`` → ``1/3``, ``True`` → ``true``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, Fraction):
        if value.denominator == 1:
            return str(value.numerator)
        den = value.denominator
        twos = fives = 0
        while den % 2 == 0:
            den //= 2
            twos += 1
        while den % 5 == 0:
            den //= 5
            fives += 1
        if den == 1:  # a terminating decimal: write it exactly
            digits = max(twos, fives)
            scaled = value * 10**digits
            sign = "-" if scaled < 0 else ""
            n = abs(scaled.numerator)
            whole, frac = divmod(n, 10**digits)
            return f"{sign}{whole}.{str(frac).rjust(digits, '0').rstrip('0')}"
        return f"{value.numerator}/{value.denominator}"
    return str(value)


def format_binding(binding: Mapping[str, object]) -> str:
    """``{"N": 3, "p": Fraction(1, 10)}`` → ``N=3,p=0.1`` (empty binding → empty string)."""
    return ",".join(f"{k}={format_constant_value(v)}" for k, v in binding.items())


def values_equal(a: object, b: object) -> bool:
    """Numeric equality across int/float/Fraction/str forms (``"0.1" == Fraction(1, 10)``)."""
    if isinstance(a, str):
        try:
            a = parse_value(a)
        except ValueError:
            return a == (format_constant_value(b) if not isinstance(b, str) else b)
    if isinstance(b, str):
        try:
            b = parse_value(b)
        except ValueError:
            return False
    if isinstance(a, bool) or isinstance(b, bool):
        return isinstance(a, bool) and isinstance(b, bool) and a == b
    try:
        if isinstance(a, float) or isinstance(b, float):
            fa, fb = float(a), float(b)  # type: ignore[arg-type]
            return same_float(fa, fb)
        return Fraction(a) == Fraction(b)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False


def binding_matches(binding: Mapping[str, object], wanted: Mapping[str, object]) -> bool:
    """True when every constant in ``wanted`` has the same value in ``binding``."""
    return all(name in binding and values_equal(binding[name], value) for name, value in wanted.items())


_NUMBER = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
_OPS = r"(?:=|!=|<=|>=|<|>)"


def suggest_value(name: str, kind: str, model_text: str = "") -> str:
    """An example value for an undefined constant, inside the range the model gives it.

    The model's text says which values matter: the numbers it compares the constant with
    (``x=0``, ``x=1``, ``x=2`` in guards or formulas: suggest the smallest, 0, not an
    arbitrary 3 outside 0..2) or the bounds of a variable declared with it (``[0..x]``).
    Without such a hint: ``true`` (bool), ``0.5`` (double) or ``1`` (int).
    """
    if kind == "bool":
        return "true"
    text = re.sub(r"//[^\n]*", "", model_text)
    n = re.escape(name)
    seen: list[float] = []
    for m in re.finditer(rf"(?<![\w.]){n}\s*{_OPS}\s*({_NUMBER})", text):
        seen.append(float(m.group(1)))
    for m in re.finditer(rf"({_NUMBER})\s*{_OPS}\s*{n}(?![\w.])", text):
        if not re.search(r"[\w.]$", text[: m.start()]):  # a whole number, not the end of a name
            seen.append(float(m.group(1)))
    for m in re.finditer(rf"\[\s*({_NUMBER})\s*\.\.\s*{n}\s*\]", text):
        seen.append(max(float(m.group(1)), 1.0))  # a range lo..x needs x >= lo
    if seen:
        v = min(seen)
        if kind == "int":
            return str(int(v)) if v == int(v) else str(int(v) + 1)
        return f"{v:g}"
    return "0.5" if kind == "double" else "1"
