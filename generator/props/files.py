"""Reader for PRISM property files (``.props``/``.pctl``/``.csl``), PRISM's own syntax.

One property per line, optionally named (``"steps": R{"r"}=? [ F "end" ]``); unnamed
properties get the stable name ``prop<k>`` (k = 1-based position in the file). The comment
block between the previous property (or declaration) and a property belongs to it:

* ``// RESULT: v`` and ``// RESULT (N=2,p=0.5): v`` lines become :class:`ResultAnnotation`
  (several allowed, as in PRISM's regression tests and ``prism -test``);
* all other comment lines become the property's ``comment``.

Values: numbers (``0.25``, ``1e-3``), fractions (``3/7``), ``true``/``false``,
``Infinity``/``-Infinity``, ``?`` (not checked), intervals ``[lo,hi]`` and ``Error`` or
``Error:text`` (the check is expected to fail, with ``text`` in the message).

``const`` and ``label`` declarations in a property file are kept as :class:`Declaration`
and attached to every property; engines that cannot take them (stormpy) inline them with
:func:`expand_property_text`. Undefined property constants (``const int T;``) are set
like model constants (``--const T=0:2:4``).

Every problem is a :class:`PropertyFileError` naming ``file:line[:column]``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator.props.constants import binding_matches, format_constant_value, parse_value
from generator.props.pctl import split_name
from generator.errors import PropertyFileError

RESULT_KINDS = ("number", "bool", "infinity", "unknown", "interval", "error")

_RESULT_LINE = re.compile(r"^//\s*RESULT\s*(?:\((?P<consts>[^)]*)\))?\s*:\s*(?P<value>.*?)\s*$")
_CONST_DECL = re.compile(
    r"^const\s+(?:(?P<type>int|double|bool)\s+)?(?P<name>[A-Za-z_][A-Za-z0-9_]*)\s*(?:=\s*(?P<value>[^;]+?))?\s*;?\s*$"
)
_LABEL_DECL = re.compile(r'^label\s+"(?P<name>[^"]+)"\s*=\s*(?P<expr>.+?)\s*;?\s*$')
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_PLACEHOLDER = {"int": "1", "double": "1/2", "bool": "true"}


@dataclass(frozen=True)
class ResultAnnotation:
    """An expected value from a ``// RESULT`` comment."""

    text: str  # the value as written, e.g. "0.488", "[0.8,0.9]", "Error:not observable"
    line: int
    constants: tuple[tuple[str, str], ...] = ()  # ("N", "2") from "RESULT (N=2):"
    kind: str = "number"  # one of RESULT_KINDS
    number: Fraction | float | None = None  # exact for decimals/fractions; ±inf for Infinity
    boolean: bool | None = None
    lower: Fraction | None = None  # interval bounds
    upper: Fraction | None = None
    error: str | None = None  # for kind "error": the expected message fragment ("" = any)

    def applies_to(self, binding: Mapping[str, object]) -> bool:
        """True when the annotation's constants all have these values in ``binding``."""
        return binding_matches(binding, dict(self.constants))

    def describe(self) -> str:
        where = ",".join(f"{k}={v}" for k, v in self.constants)
        return f"RESULT ({where}): {self.text}" if where else f"RESULT: {self.text}"


@dataclass(frozen=True)
class Declaration:
    """A ``const`` or ``label`` declaration in a property file."""

    kind: str  # "const" | "label"
    name: str
    line: int
    raw: str  # the declaration as written (without a trailing comment)
    type: str | None = None  # constants: "int" | "double" | "bool"
    value: str | None = None  # constants: defining expression (None = undefined); labels: the expression


@dataclass(frozen=True)
class NamedProperty:
    name: str
    text: str  # the property formula as written, without the name prefix
    line: int  # 1-based line in the file
    results: tuple[ResultAnnotation, ...] = ()
    comment: str = ""
    column: int = 1  # 1-based column where ``text`` starts
    named: bool = False  # True when the file gave the name
    declarations: tuple[Declaration, ...] = ()  # the file's const/label declarations
    source: str = ""  # the file it came from

    def undefined_constants(self) -> list[Declaration]:
        """Property-file constants without a value that this property uses."""
        used = set(_identifiers(self.text))
        for d in self.declarations:  # labels may use constants too
            if d.kind == "label" and f'"{d.name}"' in self.text and d.value:
                used |= set(_identifiers(d.value))
        return [d for d in self.declarations if d.kind == "const" and d.value is None and d.name in used]


@dataclass(frozen=True)
class PropertyFile:
    path: Path
    properties: tuple[NamedProperty, ...]
    declarations: tuple[Declaration, ...]
    notes: tuple[str, ...] = ()


# --- values -----------------------------------------------------------------------


def _exact_number(text: str) -> Fraction:
    value = parse_value(text)
    if isinstance(value, bool):
        raise ValueError(f"{text!r} is a Boolean, not a number")
    return Fraction(value)


def parse_result_value(text: str, *, line: int = 0, constants: tuple[tuple[str, str], ...] = ()) -> ResultAnnotation:
    """Parse the value part of a RESULT comment. Raises ValueError with the reason."""
    s = text.strip()
    low = s.lower()
    common = {"text": s, "line": line, "constants": constants}
    if s == "?":
        return ResultAnnotation(kind="unknown", **common)
    if low in ("true", "false"):
        return ResultAnnotation(kind="bool", boolean=(low == "true"), **common)
    if low in ("infinity", "+infinity", "inf"):
        return ResultAnnotation(kind="infinity", number=float("inf"), **common)
    if low in ("-infinity", "-inf"):
        return ResultAnnotation(kind="infinity", number=float("-inf"), **common)
    if low.startswith("error"):
        rest = s[5:].strip()
        if rest and not rest.startswith(":"):
            raise ValueError(f"expected Error or Error:text, got {s!r}")
        return ResultAnnotation(kind="error", error=rest[1:].strip() if rest else "", **common)
    if s.startswith("[") and s.endswith("]"):
        parts = s[1:-1].split(",")
        if len(parts) != 2:
            raise ValueError(f"an interval is [lo,hi], got {s!r}")
        lo, hi = _exact_number(parts[0]), _exact_number(parts[1])
        if hi < lo:
            raise ValueError(f"interval {s!r} has lo > hi")
        return ResultAnnotation(kind="interval", lower=lo, upper=hi, **common)
    try:
        return ResultAnnotation(kind="number", number=_exact_number(s), **common)
    except ValueError:
        raise ValueError(
            f"bad RESULT value {s!r}: expected a number, a fraction a/b, true/false, Infinity, ?, [lo,hi] or Error[:text]"
        ) from None


def _parse_result_constants(text: str | None) -> tuple[tuple[str, str], ...]:
    if not text or not text.strip():
        return ()
    pairs: list[tuple[str, str]] = []
    for part in text.split(","):
        name, eq, value = part.partition("=")
        if not eq or not _IDENT.fullmatch(name.strip()) or not value.strip():
            raise ValueError(f"bad RESULT constants ({text}): expected (NAME=VALUE,...)")
        pairs.append((name.strip(), value.strip()))
    return tuple(pairs)


# --- text helpers ----------------------------------------------------------------------


def _strip_comment(line: str) -> str:
    """Drop a trailing ``// ...`` that is outside string literals."""
    in_str = False
    for i, ch in enumerate(line):
        if ch == '"':
            in_str = not in_str
        elif not in_str and line.startswith("//", i):
            return line[:i]
    return line


def _split_top_level(text: str, sep: str) -> list[tuple[int, str]]:
    """Split at ``sep`` outside quotes/brackets; returns (offset, piece)."""
    pieces: list[tuple[int, str]] = []
    depth = 0
    in_str = False
    start = 0
    for i, ch in enumerate(text):
        if ch == '"':
            in_str = not in_str
        elif in_str:
            continue
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == sep and depth == 0:
            pieces.append((start, text[start:i]))
            start = i + 1
    pieces.append((start, text[start:]))
    return pieces


def _identifiers(text: str) -> list[str]:
    out: list[str] = []
    in_str = False
    i = 0
    while i < len(text):
        ch = text[i]
        if ch == '"':
            in_str = not in_str
            i += 1
            continue
        if not in_str:
            m = _IDENT.match(text, i)
            if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
                out.append(m.group(0))
                i = m.end()
                continue
        i += 1
    return out


def _substitute(text: str, labels: Mapping[str, str], consts: Mapping[str, str]) -> str:
    """Replace ``"label"`` (not ``{"reward"}``) by ``(expr)`` and constant names by values."""
    out: list[str] = []
    i = 0
    n = len(text)
    while i < n:
        ch = text[i]
        if ch == '"':
            j = text.find('"', i + 1)
            if j < 0:
                out.append(text[i:])
                break
            name = text[i + 1 : j]
            prev = text[:i].rstrip()[-1:] if text[:i].strip() else ""
            if name in labels and prev != "{":
                out.append("(" + _substitute(labels[name], {}, consts) + ")")
            else:
                out.append(text[i : j + 1])
            i = j + 1
            continue
        m = _IDENT.match(text, i)
        if m and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            word = m.group(0)
            out.append(f"({consts[word]})" if word in consts else word)
            i = m.end()
            continue
        out.append(ch)
        i += 1
    return "".join(out)


def expand_property_text(prop: NamedProperty, *, constants: Mapping[str, object] | None = None) -> str:
    """The property text with the file's labels and constants inlined (for engines without
    property-file declarations). Undefined property constants take their value from
    ``constants``; those still missing stay as names (the engine then reports them)."""
    if not prop.declarations:
        return prop.text
    given = constants or {}
    labels = {d.name: d.value or "true" for d in prop.declarations if d.kind == "label"}
    consts: dict[str, str] = {}
    for d in prop.declarations:
        if d.kind != "const":
            continue
        if d.name in given:
            consts[d.name] = format_constant_value(given[d.name])
        elif d.value is not None:
            consts[d.name] = d.value
    # constants defined in terms of other constants
    for _ in range(len(consts)):
        consts = {k: _substitute(v, {}, {kk: vv for kk, vv in consts.items() if kk != k}) for k, v in consts.items()}
    return _substitute(prop.text, labels, consts)


def _placeholder_text(prop: NamedProperty) -> str:
    """The text with undefined property constants set to a value of their type (syntax check only)."""
    fill = {d.name: _PLACEHOLDER.get(d.type or "int", "1") for d in prop.declarations if d.kind == "const" and d.value is None}
    return expand_property_text(prop, constants=fill)


# --- Storm messages ---------------------------------------------------------------------


def storm_message_location(message: str, text: str) -> tuple[int | None, str]:
    """(0-based column in ``text`` or None, one-line message) for a Storm parse error.

    Storm reports ``Parsing error at L:C: expecting ..., here:`` followed by a snippet
    and a caret line; the snippet is located in ``text`` to find the real column.
    """
    lines = message.splitlines()
    head = " ".join(lines[0].split()) if lines else message
    column: int | None = None
    if len(lines) >= 3 and "^" in lines[2]:
        snippet = lines[1][1:] if lines[1].startswith("\t") else lines[1]
        caret = lines[2][1:] if lines[2].startswith("\t") else lines[2]
        pos = text.find(snippet.rstrip()) if snippet.strip() else -1
        if pos < 0 and snippet.strip():
            pos = text.find(snippet.strip())
            caret_off = caret.index("^") - (len(snippet) - len(snippet.lstrip()))
        else:
            caret_off = caret.index("^")
        if pos >= 0:
            column = pos + max(caret_off, 0)
    if column is None:
        m = re.search(r"at \d+:(\d+)", head)
        if m:
            column = int(m.group(1)) - 1
    head = re.sub(r"^\w+Exception:\s*", "", head)
    head = re.sub(r"Parsing error at \d+:\d+:\s*", "", head).rstrip(" ,")
    head = re.sub(r",?\s*here:$", "", head)
    return column, head


def _validate_with_storm(prop: NamedProperty, program: Any, path: Path) -> None:
    import stormpy  # local: the reader works without Storm when no program is given

    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)  # errors are raised; keep stdout clean
    text = _placeholder_text(prop)
    try:
        parsed = stormpy.parse_properties(text, program)
    except Exception as exc:  # Storm raises RuntimeError, its Python wrapper StormError
        col, msg = storm_message_location(str(exc), text)
        col_txt = f":{prop.column + col}" if col is not None and text == prop.text else ""
        raise PropertyFileError(f"{path}:{prop.line}{col_txt}: {msg} (in {prop.text!r})") from None
    if len(parsed) != 1:
        raise PropertyFileError(f"{path}:{prop.line}: expected one property, Storm read {len(parsed)} in {prop.text!r}")


# --- reader -------------------------------------------------------------------------------


def read_property_file(*, path: Path | str, program: Any | None = None) -> PropertyFile:
    """Read and (when ``program`` is a stormpy PrismProgram) validate a property file."""
    path = Path(path)
    try:
        content = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PropertyFileError(f"{path}: property file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PropertyFileError(f"{path}: cannot read property file: {exc}") from None

    declarations: list[Declaration] = []
    raw_props: list[tuple[str | None, str, int, int, list[ResultAnnotation], list[str]]] = []
    notes: list[str] = []
    pending_results: list[ResultAnnotation] = []
    pending_comment: list[str] = []

    for lineno, raw_line in enumerate(content.splitlines(), start=1):
        stripped = raw_line.strip()
        if not stripped:
            continue
        if stripped.startswith("//"):
            m = _RESULT_LINE.match(stripped)
            if m:
                try:
                    consts = _parse_result_constants(m.group("consts"))
                    pending_results.append(parse_result_value(m.group("value"), line=lineno, constants=consts))
                except ValueError as exc:
                    raise PropertyFileError(f"{path}:{lineno}: {exc}") from None
            else:
                pending_comment.append(stripped[2:].strip())
            continue
        body = _strip_comment(raw_line)
        indent = len(body) - len(body.lstrip())
        body = body.strip()
        if not body:
            continue
        if re.match(r"^const\b", body):
            m = _CONST_DECL.match(body)
            if not m or m.group("name") in ("int", "double", "bool"):
                raise PropertyFileError(f"{path}:{lineno}: bad constant declaration {body!r}: expected const [int|double|bool] NAME [= VALUE];")
            declarations.append(
                Declaration(kind="const", name=m.group("name"), line=lineno, raw=body.rstrip(";") + ";",
                            type=m.group("type") or "int", value=m.group("value"))
            )
            pending_results, pending_comment = [], []
            continue
        if re.match(r"^label\b", body):
            m = _LABEL_DECL.match(body)
            if not m:
                raise PropertyFileError(f'{path}:{lineno}: bad label declaration {body!r}: expected label "name" = EXPRESSION;')
            declarations.append(
                Declaration(kind="label", name=m.group("name"), line=lineno, raw=body.rstrip(";") + ";", value=m.group("expr"))
            )
            notes.append(f'{path}:{lineno}: label "{m.group("name")}" declared in the property file; inlined for stormpy')
            pending_results, pending_comment = [], []
            continue
        if re.match(r"^formula\b", body):
            raise PropertyFileError(
                f"{path}:{lineno}: UNSUPPORTED: 'formula' declarations in property files; move it to the model"
            )
        pieces = [(off, p) for off, p in _split_top_level(body, ";") if p.strip()]
        for k, (offset, piece) in enumerate(pieces):
            lead = len(piece) - len(piece.lstrip())
            piece_text = piece.strip()
            col = indent + offset + lead + 1
            name: str | None = None
            name, rest, rest_at = split_name(piece_text)
            if name is not None:
                col += rest_at
                piece_text = rest.strip()
                if not piece_text:
                    raise PropertyFileError(f"{path}:{lineno}: property {name!r} has no formula")
            raw_props.append(
                (name, piece_text, lineno, col, pending_results if k == 0 else [], pending_comment if k == 0 else [])
            )
        pending_results, pending_comment = [], []

    if pending_results:
        raise PropertyFileError(f"{path}:{pending_results[0].line}: RESULT comment is not followed by a property")
    if not raw_props:
        raise PropertyFileError(f"{path}: no properties")

    decl_tuple = tuple(declarations)
    props: list[NamedProperty] = []
    seen: dict[str, int] = {}
    for index, (name, text, lineno, col, results, comment) in enumerate(raw_props, start=1):
        final = name if name is not None else f"prop{index}"
        if final in seen:
            raise PropertyFileError(f"{path}:{lineno}: property name {final!r} is already used on line {seen[final]}")
        seen[final] = lineno
        props.append(
            NamedProperty(name=final, text=text, line=lineno, results=tuple(results), comment="\n".join(comment),
                          column=col, named=name is not None, declarations=decl_tuple, source=str(path))
        )
    if program is not None:
        for prop in props:
            _validate_with_storm(prop, program, path)
    return PropertyFile(path=path, properties=tuple(props), declarations=decl_tuple, notes=tuple(notes))


def read_properties(*, path: Path | str, program: Any | None = None) -> list[NamedProperty]:
    """The properties of a file (see :func:`read_property_file`)."""
    return list(read_property_file(path=path, program=program).properties)


def select_properties(properties: Sequence[NamedProperty], names: Sequence[str]) -> list[NamedProperty]:
    """Keep the named properties in file order; unknown names are an error listing the known ones.

    A name may also be the 1-based index, as with PRISM's ``-prop``.
    """
    if not names:
        return list(properties)
    by_name = {p.name: p for p in properties}
    wanted: set[str] = set()
    for n in names:
        if n in by_name:
            wanted.add(n)
        elif n.isdigit() and 1 <= int(n) <= len(properties):
            wanted.add(properties[int(n) - 1].name)
        else:
            source = properties[0].source if properties else "property file"
            raise PropertyFileError(
                f"{source}: no property named {n!r}; known: {', '.join(p.name for p in properties)}"
            )
    return [p for p in properties if p.name in wanted]
