"""stormpy programs: parsing (with PRISM's model language normalised), constants, errors."""

from __future__ import annotations

__all__ = [
    "ConstantInfo",
    "constant_values",
    "instantiate",
    "load_program",
    "model_kind",
    "program_constants",
    "property_error",
    "storm_error_text",
    "stormpy_module",
    "undefined_constants",
]

import re
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator.engines.base import UNSUPPORTED
from generator.errors import EngineError, EngineUnavailable, InvalidModel
from generator.props.constants import format_binding
from generator.props.files import NamedProperty
from generator.render.normalise import ModelTextError, normalise_model_text


def stormpy_module() -> Any:
    try:  # stormpy loads on first use: heavy, kept off hrc's start-up
        import stormpy
        import stormpy.logic  # noqa: F401
        import stormpy.pomdp  # noqa: F401
    except ImportError as exc:  # pragma: no cover - stormpy is a hard dependency
        raise EngineUnavailable(f"stormpy is not importable ({exc}); run `make setup`") from None
    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
    return stormpy


def storm_error_text(exc: BaseException) -> str:
    """One line from a Storm exception (C++ errors arrive as RuntimeError with the class name first)."""
    msg = getattr(exc, "message", None) or str(exc) or type(exc).__name__
    msg = msg.removeprefix("Storm: ")
    first = msg.strip().splitlines()[0] if msg.strip() else msg
    return " ".join(first.split())


def property_error(exc: BaseException) -> str:
    """A per-property error; Storm's "not supported/implemented" become UNSUPPORTED."""
    text = storm_error_text(exc)
    if text.startswith(("NotSupportedException", "NotImplementedException")):
        return f"{UNSUPPORTED}Storm: {text.split(':', 1)[1].strip() or text}"
    return text


# words of PRISM's model language that are not identifiers a model declares
_KEYWORDS = frozenset(
    """A bool clock const ctmc ctmdp double dtmc E endinit endinvariant endmodule
    endobservables endrewards endsystem false formula filter func global init invariant int label
    max mdp min module nondeterministic observable observables pomdp popta probabilistic prob pta
    rate rewards stochastic system true floor ceil round pow mod log multi""".split()
)


def _declared(model_text: str) -> set[str]:
    """Names a PRISM model declares: variables, constants, formulas, modules (and renamings)."""
    body = re.sub(r"//[^\n]*", "", model_text)
    names = set(re.findall(r"\b([A-Za-z_]\w*)\s*:\s*(?:\[|bool\b|int\b|double\b|clock\b)", body))
    names |= set(re.findall(r"\bconst\s+(?:int\s+|double\s+|bool\s+)?([A-Za-z_]\w*)", body))
    names |= set(re.findall(r"\b(?:formula|module)\s+([A-Za-z_]\w*)", body))
    for renaming in re.findall(r"\bmodule\s+\w+\s*=\s*\w+\s*\[([^\]]*)\]", body):
        names |= set(re.findall(r"=\s*([A-Za-z_]\w*)", renaming))
    return names


def undeclared_identifier(model_text: str, line: int, column: int) -> tuple[str, int, int] | None:
    """(name, line, column) of the undeclared identifier where Storm's parser stopped (it
    reports the position before the word, often its leading blank), else None."""
    lines = model_text.splitlines()
    if not 1 <= line <= len(lines):
        return None
    row, col = line, max(1, column)
    while row <= len(lines):
        rest = lines[row - 1][col - 1 :]
        if rest.strip():
            col += len(rest) - len(rest.lstrip())
            break
        row, col = row + 1, 1
    else:
        return None
    m = re.match(r"[A-Za-z_]\w*", lines[row - 1][col - 1 :])
    if m is None or m.group(0) in _KEYWORDS or m.group(0) in _declared(model_text):
        return None
    return m.group(0), row, col


def _model_error(path: Path, exc: BaseException, model_text: str = "") -> EngineError:
    text = str(exc)
    m = re.search(r"Parsing error at (\d+):(\d+):\s*(.*)", text)
    if m:
        word = undeclared_identifier(model_text, int(m.group(1)), int(m.group(2)))
        if word is not None:  # PRISM's words for it, whatever the engine
            return InvalidModel(f'{path}: Undeclared identifier ("{word[0]}", line {word[1]}, column {word[2]})')
        detail = " ".join(m.group(3).split()).removesuffix(", here:").removesuffix("here:").rstrip(", ")
        return EngineError(f"{path}:{m.group(1)}:{m.group(2)}: {detail} (Storm parse error)")
    if "FileIoException" in text or "Could not open file" in text:
        return EngineError(f"{path}: model file not found or not readable")
    return EngineError(f"{path}: {storm_error_text(exc)}")


# --- programs and constants ------------------------------------------------------------


@dataclass(frozen=True)
class ConstantInfo:
    name: str
    type: str  # "int" | "double" | "bool"
    defined: bool


def load_program(path: Path | str, *, model_type: str | None = None) -> Any:
    """Parse a PRISM model (PRISM compatibility mode); errors name ``file:line:column``.

    PRISM's model language where Storm's parser is stricter is rewritten first (see
    :mod:`generator.render.normalise`; line numbers are kept); ``model_type`` overrides the
    file's keyword like PRISM's ``-dtmc``/``-ctmc``/``-mdp``."""
    stormpy = stormpy_module()
    path = Path(path)
    if not path.is_file():
        raise EngineError(f"{path}: model file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise EngineError(f"{path}: cannot read the model: {exc}") from None
    try:
        norm = normalise_model_text(text, path=str(path), model_type=model_type)
    except ModelTextError as exc:
        raise EngineError(str(exc)) from None
    try:
        if not norm.changes:
            return stormpy.parse_prism_program(str(path), prism_compatibility=True)
        with tempfile.TemporaryDirectory(prefix="hrc-model-") as tmp:
            copy = Path(tmp) / path.name
            copy.write_text(norm.text, encoding="utf-8")
            return stormpy.parse_prism_program(str(copy), prism_compatibility=True)
    except Exception as exc:  # RuntimeError from C++, StormError from the wrapper
        raise _model_error(path, exc, text) from None


def _type_name(storm_type: Any) -> str:
    t = str(storm_type)
    if t in ("int", "integer"):
        return "int"
    if t in ("bool", "boolean"):
        return "bool"
    return "double"


def program_constants(program: Any) -> list[ConstantInfo]:
    """The model's constants in declaration order."""
    return [ConstantInfo(name=c.name, type=_type_name(c.type), defined=bool(c.defined)) for c in program.constants]


def undefined_constants(program: Any) -> list[ConstantInfo]:
    return [c for c in program_constants(program) if not c.defined]


def _storm_constant(stormpy: Any, name: str, kind: str, value: object, path: Path) -> object:
    if kind == "bool":
        if not isinstance(value, bool):
            raise EngineError(f"{path}: constant {name} is bool; got {value!r} (use true/false)")
        return value
    if isinstance(value, bool):
        raise EngineError(f"{path}: constant {name} is {kind}; got the Boolean {value}")
    if isinstance(value, float):
        frac = Fraction(repr(value))
    else:
        try:
            frac = Fraction(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise EngineError(f"{path}: constant {name} is {kind}; got {value!r}") from None
    if kind == "int":
        if frac.denominator != 1:
            raise EngineError(f"{path}: constant {name} is int; got {value!r}")
        return int(frac)
    return stormpy.Rational(f"{frac.numerator}/{frac.denominator}")


def _property_constant_names(properties: Sequence[NamedProperty]) -> set[str]:
    names: set[str] = set()
    for p in properties:
        names |= {d.name for d in p.declarations if d.kind == "const"}
    return names


def instantiate(
    program: Any,
    *,
    constants: Mapping[str, object],
    path: Path,
    properties: Sequence[NamedProperty] = (),
    leave_open: Sequence[str] = (),
) -> Any:
    """Define the model's undefined constants; names that are neither model nor property
    constants, defined model constants and missing values are errors."""
    stormpy = stormpy_module()
    infos = {c.name: c for c in program_constants(program)}
    prop_consts = _property_constant_names(properties)
    model_values: dict[str, object] = {}
    for name, value in constants.items():
        if name in infos:
            if infos[name].defined:
                raise EngineError(
                    f"{path}: constant {name} is already defined in the model; only undefined constants can be set"
                )
            model_values[name] = _storm_constant(stormpy, name, infos[name].type, value, path)
        elif name not in prop_consts:
            known = ", ".join(c.name for c in infos.values() if not c.defined) or "none"
            raise EngineError(f"{path}: unknown constant {name!r} (undefined constants: {known})")
    missing = [c for c in infos.values() if not c.defined and c.name not in model_values and c.name not in leave_open]
    if missing:
        names = ", ".join(f"{c.name} ({c.type})" for c in missing)
        example = ",".join(f"{c.name}={'true' if c.type == 'bool' else '1'}" for c in missing)
        raise EngineError(
            f"{path}: undefined constant{'s' if len(missing) > 1 else ''} {names}: give values with --const {example}"
        )
    if not model_values:
        return program
    try:
        prog, _ = stormpy.instantiate_constants(program, model_values)
    except Exception as exc:
        raise EngineError(
            f"{path}: cannot set constants {format_binding(constants)}: {storm_error_text(exc)}"
        ) from None
    return prog


# --- property preparation -------------------------------------------------------------


def constant_values(program: Any) -> dict[str, object]:
    """Values of the program's defined constants (after instantiation): int, bool or Fraction."""
    out: dict[str, object] = {}
    for c in program.constants:
        if not c.defined:
            continue
        kind = _type_name(c.type)
        try:
            expr = c.definition
            if kind == "bool":
                out[c.name] = bool(expr.evaluate_as_bool())
            elif kind == "int":
                out[c.name] = int(expr.evaluate_as_int())
            else:
                out[c.name] = (
                    Fraction(str(expr.evaluate_as_rational()))
                    if hasattr(expr, "evaluate_as_rational")
                    else Fraction(repr(expr.evaluate_as_double()))
                )
        except Exception:  # noqa: BLE001 - a constant Storm cannot evaluate here is simply not offered
            continue
    return out


def model_kind(program: Any) -> str:
    """ "DTMC", "CTMC", "MDP", "POMDP", ... from a PrismProgram."""
    return str(program.model_type).split(".")[-1]
