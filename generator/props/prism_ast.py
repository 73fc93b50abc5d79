"""The typed AST of PRISM properties and expressions, and its text (PRISM's syntax, which is
also what Storm's parser reads for the operators it has), and the exact complements that
rewrite PRISM's G, W and R for Storm. Parsed by :mod:`generator.props.prism_lang`."""

from __future__ import annotations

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
    "Query",
    "Spans",
    "StateFilter",
    "Temporal",
    "Unary",
    "complement_path",
    "complemented_query",
    "flip_relation",
    "is_temporal",
    "strip_parens",
    "to_text",
]

import re
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any, Union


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


class Spans:
    """Where each node of one parse was written: ``source(node)`` is its text as written
    (spacing, parentheses), ``span(node)`` its (start, end); None for any other node. Filled
    by the parser itself (:func:`generator.props.prism_lang.parse_property_spans`)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self._at: dict[int, tuple[Any, int, int]] = {}  # id -> (node kept alive, start, end)

    def add(self, node: Any, start: int, end: int) -> None:
        self._at.setdefault(id(node), (node, start, end))  # innermost rule first: same text

    def span(self, node: Any) -> tuple[int, int] | None:
        hit = self._at.get(id(node))
        return (hit[1], hit[2]) if hit is not None and hit[0] is node else None

    def source(self, node: Any) -> str | None:
        at = self.span(node)
        return self.text[at[0] : at[1]] if at is not None else None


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
            sf = (
                " {"
                + to_text(n.state_filter.expr)
                + "}"
                + ("{min}" if n.state_filter.want_min else "")
                + ("{max}" if n.state_filter.want_max else "")
            )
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


def flip_relation(rel: str) -> str:
    """The relation of the complement query: min <-> max, < <-> >, <= <-> >= (``=?`` kept)."""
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
    return replace(q, rel=flip_relation(q.rel), bound=bound, path=comp)
