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

import re
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Union

from generator.errors import PropertyFileError


class PrismSyntaxError(PropertyFileError):
    """A property that does not parse; ``column`` is 0-based within the property text."""

    def __init__(self, message: str, column: int) -> None:
        super().__init__(message)
        self.column = column


# --- AST -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Lit:
    value: Union[bool, int, Fraction]
    text: str


@dataclass(frozen=True)
class Ident:
    name: str


@dataclass(frozen=True)
class Label:
    name: str


@dataclass(frozen=True)
class Unary:
    op: str  # "!", "-", "()"
    arg: "Node"


@dataclass(frozen=True)
class Binary:
    op: str
    left: "Node"
    right: "Node"


@dataclass(frozen=True)
class Ite:
    cond: "Node"
    then: "Node"
    other: "Node"


@dataclass(frozen=True)
class Func:
    name: str
    args: tuple["Node", ...]


@dataclass(frozen=True)
class Bound:
    lower: "Node | None" = None
    lower_strict: bool = False
    upper: "Node | None" = None
    upper_strict: bool = False
    equal: bool = False  # "=k" (both bounds k)


@dataclass(frozen=True)
class Temporal:
    op: str  # X F G U W R (path) or C I S (reward contents; "C" with upper = C<=k, without = total)
    left: "Node | None"
    right: "Node | None"
    bound: Bound | None = None


@dataclass(frozen=True)
class StateFilter:
    expr: "Node"
    want_min: bool = False
    want_max: bool = False


@dataclass(frozen=True)
class Query:
    kind: str  # "P", "R", "S"
    rel: str  # "=?", "min=?", "max=?", or one of < <= > >=
    bound: "Node | None"  # the threshold for a Boolean query
    path: "Node"
    reward: "str | Node | None" = None  # R{"name"} (str) or R{index expression}
    state_filter: StateFilter | None = None


@dataclass(frozen=True)
class PathQuant:
    kind: str  # "E" or "A"
    path: "Node"


@dataclass(frozen=True)
class Filter:
    op: str
    expr: "Node"
    states: "Node | None"


Node = Union[Lit, Ident, Label, Unary, Binary, Ite, Func, Temporal, Query, PathQuant, Filter]

# --- tokenizer -------------------------------------------------------------------------------

_TOKEN = re.compile(r"""
    (?P<ws>\s+)
  | (?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<str>"[^"]*")
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op><=>|=>|<=|>=|!=|[-+*/!&|=<>?:,()\[\]{}])
""", re.X)

_KEYWORDS_PATH = {"X", "F", "G", "U", "W", "R"}
FILTER_OPS = ("min", "max", "argmin", "argmax", "count", "sum", "+", "avg", "first", "range", "forall", "&",
              "exists", "|", "state", "print", "printall")


def tokenize(text: str) -> list[tuple[str, str, int]]:
    out: list[tuple[str, str, int]] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m:
            raise PrismSyntaxError(f"unexpected character {text[pos]!r}", pos)
        kind = m.lastgroup or ""
        if kind != "ws":
            out.append((kind, m.group(0), pos))
        pos = m.end()
    out.append(("eof", "", len(text)))
    return out


# --- parser ----------------------------------------------------------------------------------


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks = tokenize(text)
        self.i = 0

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
    def expression(self, path: bool) -> Node:
        left = self.temporal_unary(path)
        if path and self.peek()[0] == "ident" and self.peek()[1] in ("U", "W", "R"):
            op = self.take()[1]
            bound = self.time_bound()
            right = self.temporal_unary(path)
            return Temporal(op, left, right, bound)
        return left

    def temporal_unary(self, path: bool) -> Node:
        if path and self.peek()[0] == "ident" and self.peek()[1] in ("X", "F", "G"):
            op = self.take()[1]
            bound = self.time_bound()
            return Temporal(op, None, self.temporal_unary(path), bound)
        return self.ite(path)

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

    def bound_value(self) -> Node:
        # PRISM: "F<=t (b)" is the bound t followed by (b), not a call t(b)
        if self.peek()[0] == "ident" and self.at("(", 1):
            return Ident(self.take()[1])
        return self.plus_minus(False)

    def ite(self, path: bool) -> Node:
        cond = self.binary_chain(path, 0)
        if self.at("?"):
            self.take()
            then = self.binary_chain(path, 0)
            self.expect(":")
            return Ite(cond, then, self.ite(path))
        return cond

    _LEVELS: tuple[tuple[str, ...], ...] = (("=>",), ("<=>",), ("|",), ("&",))

    def binary_chain(self, path: bool, level: int) -> Node:
        if level == len(self._LEVELS):
            return self.negation(path)
        left = self.binary_chain(path, level + 1)
        while self.peek()[0] == "op" and self.peek()[1] in self._LEVELS[level]:
            op = self.take()[1]
            left = Binary(op, left, self.binary_chain(path, level + 1))
        return left

    def negation(self, path: bool) -> Node:
        if self.at("!"):
            self.take()
            return Unary("!", self.negation(path))
        return self.equality(path)

    def equality(self, path: bool) -> Node:
        left = self.relop(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("=", "!="):
            op = self.take()[1]
            left = Binary(op, left, self.relop(path))
        return left

    def relop(self, path: bool) -> Node:
        left = self.plus_minus(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("<", "<=", ">", ">="):
            op = self.take()[1]
            left = Binary(op, left, self.plus_minus(path))
        return left

    def plus_minus(self, path: bool) -> Node:
        left = self.times(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            left = Binary(op, left, self.times(path))
        return left

    def times(self, path: bool) -> Node:
        left = self.unary_minus(path)
        while self.peek()[0] == "op" and self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            left = Binary(op, left, self.unary_minus(path))
        return left

    def unary_minus(self, path: bool) -> Node:
        if self.at("-"):
            self.take()
            return Unary("-", self.unary_minus(path))
        return self.basic(path)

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
            return Func(val, tuple(args))
        return Ident(val)

    def query_follows(self) -> bool:
        nxt = self.peek(1)
        return nxt[0] == "op" and nxt[1] in ("=", "<", "<=", ">", ">=", "{") or (
            nxt[0] == "ident" and nxt[1] in ("min", "max"))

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


def parse_property(text: str) -> Node:
    """Parse one PRISM property (without its ``"name":`` prefix)."""
    p = _Parser(text)
    node = p.expression(False)
    if p.peek()[0] != "eof":
        p.fail("unexpected text after the property")
    return node


def parse_expression(text: str) -> Node:
    """Parse a plain PRISM expression (e.g. a RESULT value such as ``3+2/5``)."""
    return parse_property(text)


# --- rendering ---------------------------------------------------------------------------------


def _bound_text(b: Bound | None) -> str:
    if b is None:
        return ""
    if b.equal:
        return f"={to_text(b.lower)}"  # type: ignore[arg-type]
    if b.lower is not None and b.upper is not None:
        return f"[{to_text(b.lower)},{to_text(b.upper)}]"
    if b.upper is not None:
        return f"{'<' if b.upper_strict else '<='}{to_text(b.upper)}"
    if b.lower is not None:
        return f"{'>' if b.lower_strict else '>='}{to_text(b.lower)}"
    return ""


def to_text(n: Node) -> str:
    """PRISM text of a node (also what Storm's parser reads for the operators it knows)."""
    if isinstance(n, Lit):
        return n.text
    if isinstance(n, Ident):
        return n.name
    if isinstance(n, Label):
        return f'"{n.name}"'
    if isinstance(n, Unary):
        return f"({to_text(n.arg)})" if n.op == "()" else f"{n.op}{to_text(n.arg)}"
    if isinstance(n, Binary):
        return f"{to_text(n.left)} {n.op} {to_text(n.right)}"
    if isinstance(n, Ite):
        return f"({to_text(n.cond)} ? {to_text(n.then)} : {to_text(n.other)})"
    if isinstance(n, Func):
        return f"{n.name}({', '.join(to_text(a) for a in n.args)})"
    if isinstance(n, Temporal):
        if n.op in ("C", "I", "S") and n.left is None and n.right is None:
            return n.op + _bound_text(n.bound)
        right = f"({to_text(n.right)})" if n.right is not None else ""
        if n.left is None:
            return f"{n.op}{_bound_text(n.bound)} {right}"
        return f"({to_text(n.left)}) {n.op}{_bound_text(n.bound)} {right}"
    if isinstance(n, Query):
        head = n.kind
        if n.reward is not None:
            head += "{" + (f'"{n.reward}"' if isinstance(n.reward, str) else to_text(n.reward)) + "}"
        rel = n.rel if n.bound is None else f"{n.rel}{to_text(n.bound)}"
        sf = ""
        if n.state_filter is not None:
            sf = " {" + to_text(n.state_filter.expr) + "}" + ("{min}" if n.state_filter.want_min else "") + (
                "{max}" if n.state_filter.want_max else "")
        return f"{head}{rel} [ {to_text(n.path)}{sf} ]"
    if isinstance(n, PathQuant):
        return f"{n.kind} [ {to_text(n.path)} ]"
    if isinstance(n, Filter):
        states = f", {to_text(n.states)}" if n.states is not None else ""
        return f"filter({n.op}, {to_text(n.expr)}{states})"
    raise TypeError(n)


def strip_parens(n: Node) -> Node:
    while isinstance(n, Unary) and n.op == "()":
        n = n.arg
    return n


def is_temporal(n: Node) -> bool:
    """True when the node contains a path operator outside any nested query."""
    n = strip_parens(n)
    if isinstance(n, Temporal):
        return True
    if isinstance(n, Unary):
        return is_temporal(n.arg)
    if isinstance(n, Binary):
        return is_temporal(n.left) or is_temporal(n.right)
    return False


def _not(n: Node) -> Node:
    n = strip_parens(n)
    if isinstance(n, Unary) and n.op == "!":
        return n.arg
    return Unary("!", Unary("()", n))


def complement_path(path: Node) -> Node | None:
    """A path formula ψ with ``path ≡ ¬ψ`` for PRISM's G, W and R (None when not needed).

    ``G[b] φ ≡ ¬ F[b] ¬φ``;  ``φ W[b] ψ ≡ ¬ (¬ψ U[b] (¬φ ∧ ¬ψ))``;  ``φ R[b] ψ ≡ ¬ (¬φ U[b] ¬ψ)``.
    """
    p = strip_parens(path)
    if not isinstance(p, Temporal) or p.right is None or is_temporal(p.right) or (p.left and is_temporal(p.left)):
        return None
    if p.op == "G":
        return Temporal("F", None, _not(p.right), p.bound)
    if p.op == "W" and p.left is not None:
        return Temporal("U", _not(p.right), Binary("&", _not(p.left), _not(p.right)), p.bound)
    if p.op == "R" and p.left is not None:
        return Temporal("U", _not(p.left), _not(p.right), p.bound)
    return None


_FLIP = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "min": "max", "max": "min", "=?": "=?", "": ""}


def _flip(rel: str) -> str:
    m = re.fullmatch(r"(min|max|)(=\?|<=|<|>=|>)", rel)
    assert m, rel
    return _FLIP[m.group(1)] + _FLIP[m.group(2)]


def complemented_query(q: Query) -> Query | None:
    """``P⋈p [ψ']`` for ``P [ψ]`` with ψ ≡ ¬ψ' (1 - value, min ↔ max, bounds flipped)."""
    if q.kind != "P":
        return None
    comp = complement_path(q.path)
    if comp is None:
        return None
    bound = None if q.bound is None else Binary("-", Lit(1, "1"), Unary("()", q.bound))
    return replace(q, rel=_flip(q.rel), bound=bound, path=comp)
