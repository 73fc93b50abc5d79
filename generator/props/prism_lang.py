"""PRISM's property language: a parser to a small typed AST and a renderer to Storm's syntax.

The grammar and the operator precedence follow PRISM's own parser (``PrismParser.jj``),
loosest first: temporal binary ``U W R`` < temporal unary ``X F G`` < ``? :`` < ``=>`` <
``<=>`` < ``|`` < ``&`` < ``!`` < ``= !=`` < ``< <= > >=`` < ``+ -`` < ``* /`` < unary ``-``.
Property operators: ``P``/``R``/``S`` (``=?``, ``min=?``, ``max=?`` or a bound), ``E``/``A``,
``filter(op, φ[, states])``, labels, and the in-query state filter ``[ ... {φ}{min}{max} ]``.

Nothing here evaluates a property: see :mod:`generator.engines.storm.evaluate`. The
renderer (:func:`to_text`) writes Storm-parsable text, and :func:`storm_ready` rewrites the
PRISM-only path operators Storm lacks by exact complements (``G``, ``W``, ``R``).
"""

from __future__ import annotations

import functools
import re
import sys
import threading
from contextlib import contextmanager
from fractions import Fraction
from typing import Any, Callable, Iterator, TypeVar

from generator.props.prism_lexer import PrismSyntaxError, identifiers, tokenize
from generator.props.prism_ast import (
    Binary,
    Bound,
    Filter,
    Func,
    Ident,
    Ite,
    Label,
    Lit,
    Node,
    PathQuant,
    Query,
    Spans,
    StateFilter,
    Temporal,
    Unary,
    complement_path,
    complemented_query,
    is_temporal,
    strip_parens,
    to_text,
)

__all__ = [
    "Binary",
    "Bound",
    "Filter",
    "Func",
    "Ident",
    "Ite",
    "Label",
    "Lit",
    "Node",
    "PathQuant",
    "PrismSyntaxError",
    "Query",
    "Spans",
    "StateFilter",
    "Temporal",
    "Unary",
    "complement_path",
    "complemented_query",
    "identifiers",
    "is_temporal",
    "parse_expression",
    "parse_property",
    "parse_property_spans",
    "strip_parens",
    "to_text",
    "tokenize",
]

FILTER_OPS = (
    "min",
    "max",
    "argmin",
    "argmax",
    "count",
    "sum",
    "+",
    "avg",
    "first",
    "range",
    "forall",
    "&",
    "exists",
    "|",
    "state",
    "print",
    "printall",
)
_R = TypeVar("_R")


def _rule(method: Callable[..., _R]) -> Callable[..., _R]:
    """A grammar rule; with ``spans`` given, the text it consumed is recorded for its node."""

    @functools.wraps(method)
    def rule(self: "_Parser", *args: Any) -> _R:
        if self.spans is None:
            return method(self, *args)
        start = self.peek()[2]
        node = method(self, *args)
        if node is not None and self.i > 0:
            _, value, pos = self.toks[self.i - 1]
            self.spans.add(node, start, pos + len(value))
        return node

    return rule


# --- parser ----------------------------------------------------------------------------------


class _Parser:
    def __init__(self, text: str, spans: Spans | None = None) -> None:
        self.text = text
        self.toks = tokenize(text)
        self.i = 0
        self.spans = spans

    def peek(self, k: int = 0) -> tuple[str, str, int]:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def at(self, value: str, k: int = 0) -> bool:
        t = self.peek(k)
        return t[1] == value and t[0] in ("op", "ident")

    def take(self) -> tuple[str, str, int]:
        t = self.toks[self.i]
        self.i += 1
        return t

    def expect(self, value: str) -> None:
        if not self.at(value):
            self.fail(f"expecting {value!r}")
        self.take()

    def fail(self, msg: str) -> None:
        kind, val, pos = self.peek()
        found = "end of property" if kind == "eof" else repr(val)
        raise PrismSyntaxError(f"{msg}, found {found}", pos)

    # Expression = TemporalBinary
    @_rule
    def expression(self, path: bool) -> Node:
        left = self.temporal_unary(path)
        if path and self.peek()[0] == "ident" and self.peek()[1] in ("U", "W", "R"):
            op = self.take()[1]
            bound = self.time_bound()
            right = self.temporal_unary(path)
            return Temporal(op, left, right, bound)
        return left

    @_rule
    def temporal_unary(self, path: bool) -> Node:
        if path and self.peek()[0] == "ident" and self.peek()[1] in ("X", "F", "G"):
            op = self.take()[1]
            bound = self.time_bound()
            return Temporal(op, None, self.temporal_unary(path), bound)
        return self.ite(path)

    @_rule
    def time_bound(self) -> Bound | None:
        t = self.peek()
        if t[0] != "op":
            return None
        if t[1] in ("<=", "<", ">=", ">"):
            self.take()
            value = self.bound_value()
            if t[1] in ("<=", "<"):
                return Bound(upper=value, upper_strict=t[1] == "<")
            return Bound(lower=value, lower_strict=t[1] == ">")
        if t[1] == "=":
            self.take()
            value = self.bound_value()
            return Bound(lower=value, upper=value, equal=True)
        if t[1] == "[":
            self.take()
            lo = self.expression(False)
            self.expect(",")
            hi = self.expression(False)
            self.expect("]")
            return Bound(lower=lo, upper=hi)
        return None

    @_rule
    def bound_value(self) -> Node:
        # PRISM: "F<=t (b)" is the bound t followed by (b), not a call t(b)
        if self.peek()[0] == "ident" and self.at("(", 1):
            return Ident(self.take()[1])
        return self.plus_minus(False)

    @_rule
    def ite(self, path: bool) -> Node:
        cond = self.binary_chain(path, 0)
        if self.at("?"):
            self.take()
            then = self.binary_chain(path, 0)
            self.expect(":")
            return Ite(cond, then, self.ite(path))
        return cond

    _LEVELS: tuple[tuple[str, ...], ...] = (("=>",), ("<=>",), ("|",), ("&",))

    @_rule
    def binary_chain(self, path: bool, level: int) -> Node:
        if level == len(self._LEVELS):
            return self.negation(path)
        left = self.binary_chain(path, level + 1)
        while self.peek()[0] == "op" and self.peek()[1] in self._LEVELS[level]:
            op = self.take()[1]
            if op == "=>":  # PRISM reads a => b => c as a => (b => c)
                return Binary(op, left, self.binary_chain(path, level))
            left = Binary(op, left, self.binary_chain(path, level + 1))
        return left

    @_rule
    def negation(self, path: bool) -> Node:
        if self.at("!"):
            self.take()
            return Unary("!", self.negation(path))
        return self.equality(path)

    @_rule
    def equality(self, path: bool) -> Node:
        left = self.relop(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("=", "!="):
            op = self.take()[1]
            left = Binary(op, left, self.relop(path))
        return left

    @_rule
    def relop(self, path: bool) -> Node:
        left = self.plus_minus(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("<", "<=", ">", ">="):
            op = self.take()[1]
            left = Binary(op, left, self.plus_minus(path))
        return left

    @_rule
    def plus_minus(self, path: bool) -> Node:
        left = self.times(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            left = Binary(op, left, self.times(path))
        return left

    @_rule
    def times(self, path: bool) -> Node:
        left = self.unary_minus(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            left = Binary(op, left, self.unary_minus(path))
        return left

    @_rule
    def unary_minus(self, path: bool) -> Node:
        if self.at("-"):
            self.take()
            return Unary("-", self.unary_minus(path))
        return self.basic(path)

    @_rule
    def basic(self, path: bool) -> Node:
        kind, val, pos = self.peek()
        if kind == "num":
            self.take()
            if re.fullmatch(r"\d+", val):
                return Lit(int(val), val)
            return Lit(Fraction(val), val)
        if kind == "str":
            self.take()
            return Label(val[1:-1])
        if kind == "op" and val == "(":
            self.take()
            inner = self.expression(path)
            self.expect(")")
            return Unary("()", inner)
        if kind != "ident":
            self.fail("expecting an expression")
        if val in ("true", "false"):
            self.take()
            return Lit(val == "true", val)
        if val == "filter" and self.at("(", 1):
            return self.filter_expr(path)
        if val in ("P", "Pmin", "Pmax", "R", "Rmin", "Rmax", "S") and self.query_follows():
            return self.query()
        if val in ("E", "A") and self.at("[", 1):
            self.take()
            self.take()
            inner = self.expression(True)
            self.expect("]")
            return PathQuant(val, inner)
        self.take()
        if self.at("("):
            self.take()
            args = [self.expression(path)]
            while self.at(","):
                self.take()
                args.append(self.expression(path))
            self.expect(")")
            if val == "func" and args and isinstance(args[0], Ident):  # PRISM's older func(mod, a, b) = mod(a, b)
                return Func(args[0].name, tuple(args[1:]))
            return Func(val, tuple(args))
        return Ident(val)

    def query_follows(self) -> bool:
        nxt = self.peek(1)
        return (
            nxt[0] == "op"
            and nxt[1] in ("=", "<", "<=", ">", ">=", "{")
            or (nxt[0] == "ident" and nxt[1] in ("min", "max"))
        )

    @_rule
    def filter_expr(self, path: bool) -> Node:
        self.take()
        self.expect("(")
        kind, op, _ = self.take()
        if op not in FILTER_OPS:
            raise PrismSyntaxError(f"unknown filter operator {op!r}", self.toks[self.i - 1][2])
        self.expect(",")
        expr = self.expression(path)
        states = None
        if self.at(","):
            self.take()
            states = self.expression(path)
        self.expect(")")
        return Filter({"+": "sum", "&": "forall", "|": "exists"}.get(op, op), expr, states)

    @_rule
    def query(self) -> Node:
        head = self.take()[1]
        kind = head[0]
        rel_prefix = head[1:]  # "min"/"max"/""
        reward: str | Node | None = None
        if kind == "R" and not rel_prefix and self.at("{"):
            self.take()
            if self.peek()[0] == "str":
                reward = self.take()[1][1:-1]
            else:
                reward = self.expression(False)
            self.expect("}")
        if not rel_prefix and self.peek()[0] == "ident" and self.peek()[1] in ("min", "max"):
            rel_prefix = self.take()[1]
        bound: Node | None = None
        if self.at("=") and self.at("?", 1):
            self.take()
            self.take()
            rel = f"{rel_prefix}=?"
        elif self.peek()[0] == "op" and self.peek()[1] in ("<", "<=", ">", ">="):
            rel = rel_prefix + self.take()[1]  # "Pmax>=p" is Storm's extension; PRISM writes P>=p
            bound = self.expression(False)
        else:
            self.fail(f"expecting =? or a bound after {head}")
            raise AssertionError
        if rel_prefix and kind == "S":
            self.fail("S takes no min/max")
        self.expect("[")
        if kind == "R":
            path = self.reward_contents()
        elif kind == "S":
            path = self.expression(False)
        else:
            path = self.expression(True)
        sf = None
        if self.at("{"):
            self.take()
            fexpr = self.expression(False)
            self.expect("}")
            want_min = want_max = False
            while self.at("{"):
                self.take()
                word = self.take()[1]
                if word not in ("min", "max"):
                    self.fail("expecting {min} or {max}")
                want_min |= word == "min"
                want_max |= word == "max"
                self.expect("}")
            sf = StateFilter(fexpr, want_min, want_max)
        self.expect("]")
        return Query(kind, rel, bound, path, reward, sf)

    @_rule
    def reward_contents(self) -> Node:
        kind, val, _ = self.peek()
        if kind == "ident" and val == "C" and self.at("<=", 1):
            self.take()
            self.take()
            return Temporal("C", None, None, Bound(upper=self.expression(False)))
        if kind == "ident" and val == "C" and (self.at("]", 1) or self.at("{", 1)):
            self.take()
            return Temporal("C", None, None, None)
        if kind == "ident" and val == "I" and self.at("=", 1):
            self.take()
            self.take()
            value = self.expression(False)
            return Temporal("I", None, None, Bound(lower=value, upper=value, equal=True))
        if kind == "ident" and val == "S" and (self.at("]", 1) or self.at("{", 1)):
            self.take()
            return Temporal("S", None, None, None)
        return self.expression(True)


# Recursive descent spends about 30 Python frames per nesting level (15 rules, each through
# `_rule`), and rendered models nest `c ? a : (c' ? b : ...)` 70 deep and more (the spells'
# curve tables), past CPython's default limit of 1000 frames. Python >= 3.11 runs Python-to-Python calls without growing
# the C stack, so a higher limit while parsing is safe; it is raised once for all threads
# that parse at the same time and restored when the last one is done.
PARSE_RECURSION_LIMIT = 60_000  # ~2000 nesting levels
_limit_lock = threading.Lock()
_limit_users = 0
_limit_saved = 0


@contextmanager
def _room_to_recurse() -> Iterator[None]:
    global _limit_users, _limit_saved
    with _limit_lock:
        if _limit_users == 0:
            _limit_saved = sys.getrecursionlimit()
            sys.setrecursionlimit(max(_limit_saved, PARSE_RECURSION_LIMIT))
        _limit_users += 1
    try:
        yield
    finally:
        with _limit_lock:
            _limit_users -= 1
            if _limit_users == 0:
                sys.setrecursionlimit(_limit_saved)


@functools.lru_cache(maxsize=4096)
def parse_property(text: str) -> Node:
    """Parse one PRISM property (without its ``"name":`` prefix). Memoised on the text: the
    tree is immutable (frozen nodes), and a sweep reads the same texts at every point (the
    validity check parses a model's command expressions once per point: 0.12 CPU s of each
    paper point, 63 % of them texts it had read before). A text that does not parse raises
    each time."""
    return _parse(_Parser(text))


def parse_property_spans(text: str) -> tuple[Node, Spans]:
    """:func:`parse_property`, and where each node was written (``spans.source(node)``), for
    code that prints parts of a property back as the user wrote them."""
    spans = Spans(text)
    return _parse(_Parser(text, spans)), spans


def _parse(p: _Parser) -> Node:
    with _room_to_recurse():
        try:
            node = p.expression(False)
        except RecursionError:
            p.fail(f"expression nested more than ~{PARSE_RECURSION_LIMIT // 30} levels deep")
    if p.peek()[0] != "eof":
        p.fail("unexpected text after the property")
    return node


def parse_expression(text: str) -> Node:
    """Parse a plain PRISM expression (e.g. a RESULT value such as ``3+2/5``)."""
    return parse_property(text)
