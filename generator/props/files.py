"""Reader for PRISM property files (``.props``/``.pctl``/``.csl``), PRISM's own syntax.

One property per line, optionally named (``"steps": R{"r"}=? [ F "end" ]``); unnamed
properties get the stable name ``prop<k>`` (k = 1-based position in the file). The comment
block between the previous property (or declaration) and a property belongs to it:

* ``RESULT: v`` and ``RESULT (N=2,p=0.5): v`` anywhere in it become :class:`ResultAnnotation`
  (read as PRISM's test harness reads them: see :mod:`generator.props.results`);
* all other comment lines become the property's ``comment``.

``const``, ``label`` and ``formula`` declarations in a property file are kept as :class:`Declaration`
and attached to every property; engines that cannot take them (stormpy) inline them with
:func:`expand_property_text`. Undefined property constants (``const int T;``) are set
like model constants (``--const T=0:2:4``).

Properties are not parsed here: a property that Storm or PRISM rejects is that property's
error when it is checked, never the file's (a property with an unclosed bracket ends at its
``;`` or where the next named property starts, so it never swallows the properties after it). Problems with the file itself are a
:class:`PropertyFileError` naming ``file:line[:column]``.
"""

from __future__ import annotations

import dataclasses

import functools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from generator.props.constants import format_constant_value
from generator.props.pctl import split_name
from generator.props.prism_lexer import identifiers, tokenize
from generator.errors import PropertyFileError
from generator.props.results import RESULT_KINDS, ResultAnnotation, parse_result_value, results_in_comment

__all__ = [
    "Declaration",
    "NamedProperty",
    "PropertyFile",
    "RESULT_KINDS",
    "ResultAnnotation",
    "expand_property_text",
    "inline_formulas",
    "parse_result_value",
    "read_properties",
    "read_property_file",
    "select_properties",
    "storm_message_location",
]

_CONST_DECL = re.compile(
    r"^const\s+(?:(?P<type>int|double|bool)\s+)?(?P<name>[A-Za-z_][A-Za-z0-9_]*)\s*(?:=\s*(?P<value>[^;]+?))?\s*;?\s*$"
)
_LABEL_DECL = re.compile(r'^label\s+"(?P<name>[^"]+)"\s*=\s*(?P<expr>.+?)\s*;?\s*$')
_FORMULA_DECL = re.compile(r"^formula\s+(?P<name>[A-Za-z_][A-Za-z0-9_]*)\s*=\s*(?P<expr>.+?)\s*;?\s*$")
_NAMED_START = re.compile(r'^\s*"[^"]+"\s*:')


@dataclass(frozen=True)
class Declaration:
    """A ``const`` or ``label`` declaration in a property file."""

    kind: str  # "const" | "label" | "formula"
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
        used = set(identifiers(self.text))
        for d in self.declarations:  # labels may use constants too
            if d.kind == "label" and f'"{d.name}"' in self.text and d.value:
                used |= set(identifiers(d.value))
        return [d for d in self.declarations if d.kind == "const" and d.value is None and d.name in used]


@dataclass(frozen=True)
class PropertyFile:
    path: Path
    properties: tuple[NamedProperty, ...]
    declarations: tuple[Declaration, ...]
    notes: tuple[str, ...] = ()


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


def _depth(text: str) -> int:
    """Open brackets minus closed ones, outside string literals."""
    depth, in_str = 0, False
    for ch in text:
        if ch == '"':
            in_str = not in_str
        elif not in_str and ch in "([{":
            depth += 1
        elif not in_str and ch in ")]}":
            depth -= 1
    return depth


def _logical_lines(content: str) -> list[tuple[int, str]]:
    """(first line number, text): a property whose brackets are still open at the end of a
    line continues on the next ones, as PRISM's parser reads it."""
    lines = content.splitlines()
    out: list[tuple[int, str]] = []
    i = 0
    while i < len(lines):
        start, text = i + 1, lines[i]
        if not text.strip().startswith("//"):
            # a ';' ends a property whatever its brackets (PRISM has no ';' inside one), and so
            # does a line that starts the next named property: an unclosed bracket is that
            # property's syntax error, never a reason to swallow the rest of the file
            while (
                _depth(_strip_comment(text)) > 0
                and i + 1 < len(lines)
                and not _strip_comment(text).rstrip().endswith(";")
                and not _NAMED_START.match(lines[i + 1])
            ):
                i += 1
                nxt = lines[i]
                text = _strip_comment(text) + " " + ("" if nxt.strip().startswith("//") else nxt.strip())
        out.append((start, text))
        i += 1
    return out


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


def _substitute(text: str, labels: Mapping[str, str], consts: Mapping[str, str]) -> str:
    """Replace ``"label"`` by ``(expr)`` and constant names by values; a reward structure's
    name (``R{"r"}``) is not a label, a state filter ``{"lab"}`` after a path formula is."""
    out: list[str] = []
    pos = 0
    before: list[str] = ["", ""]  # the two tokens before the current one
    for kind, value, at in tokenize(text, strict=False):
        reward_name = before == ["R", "{"]
        if kind == "str" and value[1:-1] in labels and not reward_name:
            out += [text[pos:at], "(" + _substitute(labels[value[1:-1]], {}, consts) + ")"]
            pos = at + len(value)
        elif kind == "ident" and value in consts:
            out += [text[pos:at], f"({consts[value]})"]
            pos = at + len(value)
        before = [before[1], value]
    return "".join(out) + text[pos:]


def _closed(defs: Mapping[str, str]) -> dict[str, str]:
    """Definitions with the other definitions they name substituted, until none is left (as
    many rounds as there are definitions: enough for any chain without a cycle)."""
    out = dict(defs)
    for _ in range(len(out)):
        out = {k: _substitute(v, {}, {kk: vv for kk, vv in out.items() if kk != k}) for k, v in out.items()}
    return out


def expand_property_text(prop: NamedProperty, *, constants: Mapping[str, object] | None = None) -> str:
    """The property text with the file's labels and constants inlined (for engines without
    property-file declarations). Undefined property constants take their value from
    ``constants``; those still missing stay as names (the engine then reports them)."""
    if not prop.declarations:
        return prop.text
    given = constants or {}
    labels = {d.name: d.value or "true" for d in prop.declarations if d.kind == "label"}
    consts: dict[str, str] = {d.name: d.value for d in prop.declarations if d.kind == "formula" and d.value}
    for d in prop.declarations:
        if d.kind != "const":
            continue
        if d.name in given:
            consts[d.name] = format_constant_value(given[d.name])
        elif d.value is not None:
            consts[d.name] = d.value
    consts = _closed(consts)  # constants defined in terms of other constants
    return _substitute(prop.text, labels, consts)


def inline_formulas(prop: NamedProperty) -> NamedProperty:
    """The property with its file's ``formula`` declarations substituted into its text and
    into the labels' expressions, and dropped (PRISM 4.10 has no formula declaration in a
    property file: ``Error: Syntax error ("formula", line 1, column 1)``); its constants and
    labels stay declared. A formula is inlined in parentheses, as PRISM expands a model's."""
    formulas = {d.name: d.value for d in prop.declarations if d.kind == "formula" and d.value}
    if not formulas:
        return prop
    formulas = _closed(formulas)  # formulas defined in terms of other formulas
    decls = []
    for d in prop.declarations:
        if d.kind == "formula":
            continue
        if d.kind == "label" and d.value:
            value = _substitute(d.value, {}, formulas)
            d = dataclasses.replace(d, value=value, raw=f'label "{d.name}" = {value};')
        decls.append(d)
    return dataclasses.replace(prop, text=_substitute(prop.text, {}, formulas), declarations=tuple(decls))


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


# --- reader -------------------------------------------------------------------------------


def read_property_file(*, path: Path | str) -> PropertyFile:
    """Read a property file (the properties themselves are parsed when they are checked)."""
    path = Path(path)
    try:
        content = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PropertyFileError(f"{path}: property file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise PropertyFileError(f"{path}: cannot read property file: {exc}") from None
    return _parse_property_file(path, content)


@functools.lru_cache(maxsize=256)
def _parse_property_file(path: Path, content: str) -> PropertyFile:
    """A property file's text read (memoised on path and text: a sweep reads the same files at
    every point; a PropertyFile is immutable, and errors are not cached)."""
    declarations: list[Declaration] = []
    raw_props: list[tuple[str | None, str, int, int, list[ResultAnnotation], list[str]]] = []
    notes: list[str] = []
    pending_results: list[ResultAnnotation] = []
    pending_comment: list[str] = []

    for lineno, raw_line in _logical_lines(content):
        stripped = raw_line.strip()
        if not stripped:
            continue
        if stripped.startswith("//"):
            found = results_in_comment(stripped, line=lineno)
            if found:
                pending_results.extend(found)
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
                raise PropertyFileError(
                    f"{path}:{lineno}: bad constant declaration {body!r}: expected const [int|double|bool] NAME [= VALUE];"
                )
            declarations.append(
                Declaration(
                    kind="const",
                    name=m.group("name"),
                    line=lineno,
                    raw=body.rstrip(";") + ";",
                    type=m.group("type") or "int",
                    value=m.group("value"),
                )
            )
            pending_results, pending_comment = [], []
            continue
        if re.match(r"^label\b", body):
            m = _LABEL_DECL.match(body)
            if not m:
                raise PropertyFileError(
                    f'{path}:{lineno}: bad label declaration {body!r}: expected label "name" = EXPRESSION;'
                )
            declarations.append(
                Declaration(
                    kind="label", name=m.group("name"), line=lineno, raw=body.rstrip(";") + ";", value=m.group("expr")
                )
            )
            notes.append(
                f'{path}:{lineno}: label "{m.group("name")}" declared in the property file; inlined for stormpy'
            )
            pending_results, pending_comment = [], []
            continue
        if re.match(r"^formula\b", body):
            m = _FORMULA_DECL.match(body)
            if not m:
                raise PropertyFileError(
                    f"{path}:{lineno}: bad formula declaration {body!r}: expected formula NAME = EXPRESSION;"
                )
            declarations.append(
                Declaration(
                    kind="formula", name=m.group("name"), line=lineno, raw=body.rstrip(";") + ";", value=m.group("expr")
                )
            )
            pending_results, pending_comment = [], []
            continue
        pieces = [(off, p) for off, p in _split_top_level(body, ";") if p.strip()]
        for k, (offset, piece) in enumerate(pieces):
            lead = len(piece) - len(piece.lstrip())
            piece_text = piece.strip().removesuffix(";").rstrip()  # ';' inside open brackets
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
        notes.append(
            f"{path}:{pending_results[0].line}: RESULT comment is not followed by a property (ignored, as PRISM does)"
        )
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
            NamedProperty(
                name=final,
                text=text,
                line=lineno,
                results=tuple(results),
                comment="\n".join(comment),
                column=col,
                named=name is not None,
                declarations=decl_tuple,
                source=str(path),
            )
        )
    return PropertyFile(path=path, properties=tuple(props), declarations=decl_tuple, notes=tuple(notes))


def read_properties(*, path: Path | str) -> list[NamedProperty]:
    """The properties of a file (see :func:`read_property_file`)."""
    return list(read_property_file(path=path).properties)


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
