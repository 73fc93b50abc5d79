"""The translated fragment, read from the tree of PRISM's grammar (:mod:`generator.props.prism_lang`).

A property is parsed once, by the parser ``hrc check`` uses, and normalised here into the
shapes the rules of :mod:`.translate` work on, all of them :mod:`generator.props.prism_ast`
nodes:

* an operator is a ``Query`` of kind P or R (a named reward; ``=?`` or a number threshold);
* its path is a ``Temporal`` ``U`` (``F φ`` is ``true U φ``, ``X φ`` is ``true U[1,1] φ``),
  ``G``, ``C`` or ``I`` with integer step bounds (:func:`until`, :func:`window`, :func:`steps`);
* a state formula is ``true``/``false``, a label, ``!``, ``& | => <=>``, a nested operator or
  an *atom*: any other expression (a comparison, a Boolean variable or formula), kept as
  parsed and printed as written (:meth:`Fragment.show`, from :func:`generator.props.prism_lang.parse_property_spans`).

Anything else (LTL, filters, a state filter, a conditional, label or function inside an
expression, a bound that is not a constant integer, ...) raises :class:`Untranslatable`.
"""

from __future__ import annotations

__all__ = [
    "BOOL_OPS",
    "FALSE",
    "Fragment",
    "TRUE",
    "Untranslatable",
    "boolean",
    "cumulative",
    "globally",
    "instant",
    "is_bool",
    "read",
    "shape",
    "state_parts",
    "steps",
    "until",
    "window",
]

import functools
import re
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Mapping

from generator.render.prism import ROUND_VAR
from generator.props.pctl import split_name
from generator.props.prism_lang import (
    Binary,
    Bound,
    Ident,
    Label,
    Lit,
    Node,
    PrismSyntaxError,
    Query,
    Temporal,
    Unary,
    strip_parens,
    to_text,
)
from generator.props.prism_lang import Spans, parse_property_spans

BOOL_OPS = frozenset({"&", "|", "=>", "<=>"})
_CMP_FLIP = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "=": "=", "!=": "!="}
_NUMBER = re.compile(r"[0-9.eE+-]+")
_PLAIN_ATOM = re.compile(r"[\w.]+\s*(?:<=|>=|!=|=|<|>)\s*[\w.]+")
TRUE, FALSE = Lit(True, "true"), Lit(False, "false")


class Untranslatable(Exception):
    """The property is outside the translated fragment (check it on the full model)."""


def boolean(value: bool) -> Lit:
    return TRUE if value else FALSE


def is_bool(n: Node, value: bool | None = None) -> bool:
    return isinstance(n, Lit) and isinstance(n.value, bool) and (value is None or n.value is value)


def shape(n: Node) -> str:
    """What a normalised state formula is: bool, label, not, binop, operator or atom."""
    if is_bool(n):
        return "bool"
    if isinstance(n, Label):
        return "label"
    if isinstance(n, Unary) and n.op == "!":
        return "not"
    if isinstance(n, Binary) and n.op in BOOL_OPS:
        return "binop"
    return "operator" if isinstance(n, Query) else "atom"


# --- normalised path formulas --------------------------------------------------------------------


def _lit(k: int) -> Lit:
    return Lit(k, str(k))


def until(left: Node, right: Node, lo: int = 0, hi: int | None = None) -> Temporal:
    return Temporal("U", left, right, Bound(lower=_lit(lo), upper=None if hi is None else _lit(hi)))


def globally(arg: Node, lo: int = 0, hi: int | None = None) -> Temporal:
    return Temporal("G", None, arg, Bound(lower=_lit(lo), upper=None if hi is None else _lit(hi)))


def cumulative(k: int) -> Temporal:
    return Temporal("C", None, None, Bound(upper=_lit(k)))


def instant(k: int) -> Temporal:
    return Temporal("I", None, None, Bound(lower=_lit(k), upper=_lit(k), equal=True))


def _int(n: Node | None) -> int:
    assert isinstance(n, Lit) and isinstance(n.value, int), n
    return n.value


def window(t: Temporal) -> tuple[int, int | None]:
    """(lo, hi) steps of a normalised ``U``/``G`` (hi None: unbounded)."""
    assert t.bound is not None
    return _int(t.bound.lower), None if t.bound.upper is None else _int(t.bound.upper)


def steps(t: Temporal) -> int:
    """k of a normalised ``C<=k`` / ``I=k``."""
    assert t.bound is not None
    return _int(t.bound.upper)


def state_parts(path: Node) -> list[Node]:
    """The state formulas of a normalised path formula."""
    assert isinstance(path, Temporal)
    return [n for n in (path.left, path.right) if n is not None]


# --- reading -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Fragment:
    """One parsed property: where its atoms were written, and the integer constants known."""

    spans: Spans
    constants: Mapping[str, int]

    def operator(self, n: Node) -> Query:
        """The normalised P/R operator ``n`` (Untranslatable outside the fragment)."""
        if not isinstance(n, Query) or n.kind not in ("P", "R"):
            raise Untranslatable("not a P or R operator")
        if n.state_filter is not None:
            raise Untranslatable("state filter")
        if n.kind == "R" and not isinstance(n.reward, str):
            raise Untranslatable("unnamed reward structure")
        bound = None
        if n.bound is not None:
            text = self.spans.source(n.bound) or ""
            try:
                if not _NUMBER.fullmatch(text):
                    raise ValueError(text)
                float(text)
                value = Fraction(text)
            except ValueError:
                raise Untranslatable("threshold is not a number") from None
            bound = Lit(value, text)
        return replace(n, bound=bound, path=self._path(n.kind, n.path))

    def _path(self, kind: str, p: Node) -> Temporal:
        if not isinstance(p, Temporal):
            raise Untranslatable("path formula")
        b = p.bound
        if kind == "P" and p.op in ("F", "U") and p.right is not None:
            left = TRUE if p.op == "F" else self.state(p.left)
            return until(left, self.state(p.right), *self._window(b))
        if kind == "P" and p.op == "G" and p.right is not None:
            return globally(self.state(p.right), *self._window(b))
        if kind == "P" and p.op == "X" and p.right is not None and b is None:
            return until(TRUE, self.state(p.right), 1, 1)
        if kind == "R" and p.op == "C" and b is not None and b.upper is not None and not b.upper_strict:
            return cumulative(self.bound_value(b.upper))
        if kind == "R" and p.op == "I" and b is not None:
            return instant(self.bound_value(b.lower))
        if kind == "R" and p.op == "F" and b is None and p.right is not None:
            return until(TRUE, self.state(p.right))
        raise Untranslatable(f"path formula {p.op}")

    def _window(self, b: Bound | None) -> tuple[int, int | None]:
        """(lo, hi) steps of a path bound (``<=k``, ``<k``, ``>=k``, ``>k``, ``[a,b]``)."""
        if b is None:
            return 0, None
        if b.equal:
            raise Untranslatable("bound =k on a path formula")
        if b.lower is not None and b.upper is not None:
            return self.bound_value(b.lower), self.bound_value(b.upper)
        if b.upper is not None:
            return 0, self.bound_value(b.upper) - (1 if b.upper_strict else 0)
        return self.bound_value(b.lower) + (1 if b.lower_strict else 0), None

    def bound_value(self, n: Node | None) -> int:
        v = None if n is None else self.const(n)
        if v is None or v < 0:
            raise Untranslatable("time bound is not a constant integer")
        return v

    def const(self, n: Node) -> int | None:
        """Value of an integer expression of literals, known constants, + - * and ()."""
        if isinstance(n, Lit):
            return n.value if type(n.value) is int else None
        if isinstance(n, Ident):
            return self.constants.get(n.name)
        if isinstance(n, Unary) and n.op in ("()", "-"):
            v = self.const(n.arg)
            return None if v is None else (v if n.op == "()" else -v)
        if isinstance(n, Binary) and n.op in ("+", "-", "*"):
            a, b = self.const(n.left), self.const(n.right)
            if a is None or b is None:
                return None
            return a + b if n.op == "+" else a - b if n.op == "-" else a * b
        return None

    def state(self, n: Node | None) -> Node:
        """The normalised state formula ``n`` (parentheses of the Boolean structure dropped)."""
        if n is None:
            raise Untranslatable("missing state formula")
        n = strip_parens(n)
        s = shape(n)
        if s in ("bool", "label"):
            return n
        if s == "not":
            assert isinstance(n, Unary)
            return Unary("!", self.state(n.arg))
        if s == "binop":
            assert isinstance(n, Binary)
            return Binary(n.op, self.state(n.left), self.state(n.right))
        if s == "operator":
            return self.operator(n)
        self._check_atom(n)
        return n

    def _check_atom(self, n: Node) -> None:
        if isinstance(n, (Unary, Binary)):
            for sub in (n.arg,) if isinstance(n, Unary) else (n.left, n.right):
                self._check_atom(sub)
        elif isinstance(n, Temporal):
            raise Untranslatable("temporal operator inside a state formula (LTL)")
        elif is_bool(n) or not isinstance(n, (Ident, Lit)):
            raise Untranslatable("conditional, label, function or query inside an expression")

    # -- atoms
    def idents(self, n: Node) -> frozenset[str]:
        if isinstance(n, Ident):
            return frozenset({n.name})
        if isinstance(n, Unary):
            return self.idents(n.arg)
        if isinstance(n, Binary):
            return self.idents(n.left) | self.idents(n.right)
        return frozenset()

    def rcmp(self, n: Node) -> tuple[str, int] | None:
        """``("<", 10)`` for ``r<10`` / ``10>r`` (r OP a constant integer expression), else None."""
        if not isinstance(n, Binary) or n.op not in _CMP_FLIP:
            return None
        r = Ident(ROUND_VAR)
        if n.left == r or n.right == r:
            c = self.const(n.right if n.left == r else n.left)
            return None if c is None else (n.op if n.left == r else _CMP_FLIP[n.op], c)
        return None

    # -- printing
    def show(self, n: Node) -> str:
        """PRISM text of a normalised formula: atoms as written, the structure parenthesised."""
        s = shape(n)
        if s == "bool":
            return "true" if is_bool(n, True) else "false"
        if isinstance(n, Label):
            return f'"{n.name}"'
        if isinstance(n, Unary) and s == "not":
            inner = self.show(n.arg)
            bare = shape(n.arg) in ("bool", "label", "binop") or (shape(n.arg) == "atom" and inner[0] == "(")
            return f"!{inner}" if bare else f"!({inner})"
        if isinstance(n, Binary) and s == "binop":
            return f"({self.show(n.left)} {n.op} {self.show(n.right)})"
        if isinstance(n, Query):
            head = n.kind + (f'{{"{n.reward}"}}' if n.kind == "R" else "")
            rel = n.rel if n.bound is None else f"{n.rel}{to_text(n.bound)}"
            return f"{head}{rel} [ {self.show(n.path)} ]"
        if isinstance(n, Temporal):
            return self._show_path(n)
        text = self.spans.source(n)
        assert text is not None, n  # every atom comes from the parse
        return text if _PLAIN_ATOM.fullmatch(text) else f"({text})"

    def _show_path(self, t: Temporal) -> str:
        if t.op == "C":
            return f"C<={steps(t)}"
        if t.op == "I":
            return f"I={steps(t)}"
        lo, hi = window(t)
        b = ("" if lo == 0 else f">={lo}") if hi is None else (f"<={hi}" if lo == 0 else f"[{lo},{hi}]")
        assert t.right is not None
        if t.op == "G":
            return f"G{b} {self.show(t.right)}"
        assert t.left is not None
        if is_bool(t.left, True):
            return f"F{b} {self.show(t.right)}"
        return f"{self.show(t.left)} U{b} {self.show(t.right)}"


@functools.lru_cache(maxsize=4096)
def _parsed(body: str) -> tuple[Node, Spans]:
    """The parse of a property body (read-only afterwards; a sweep reads the same texts at
    every point)."""
    return parse_property_spans(body)


def read(text: str, constants: Mapping[str, int]) -> tuple[Query, Fragment]:
    """The normalised top-level P or R operator of a property (``"name":`` allowed), and its
    fragment (Untranslatable otherwise)."""
    _, body, _ = split_name(text)
    return _read(body, tuple(sorted(constants.items())))


@functools.lru_cache(maxsize=4096)
def _read(body: str, constants: tuple[tuple[str, int], ...]) -> tuple[Query, Fragment]:
    """:func:`read`, memoised on the body and the constants (a sweep reads the same texts
    with the same constants at every point; the nodes are frozen and nothing writes to a
    fragment; Untranslatable is raised, not cached)."""
    try:
        node, spans = _parsed(body)
    except PrismSyntaxError as e:
        raise Untranslatable(str(e)) from None
    frag = Fragment(spans, dict(constants))
    return frag.operator(node), frag
