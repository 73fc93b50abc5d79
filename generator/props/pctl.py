"""The one classifier of a property's *shape*: every room that asks "is this an
``R{"r"}=? [ F "end" ]``?" asks :func:`classify` instead of keeping its own regex.

The property is parsed by PRISM's grammar (:mod:`generator.props.prism_lang`, the one
reader), and the shape is read off its tree, as PRISM asks ``ExpressionTemporal.hasBounds()``
or collects labels with a ``GetAllLabels`` visitor: the operator (``P`` or ``R``), the reward
structure, ``min``/``max``, ``=?`` or a threshold, the path formula (``F G U W X C I`` and
``LRA``/``S`` with their step/time bounds), its target and left state formulas (as written,
from the parser's spans, and as tree nodes), and ``multi(...)`` / ``filter(...)`` with their
arguments. Anything else is kind ``other`` (state formulas, arithmetic over queries,
``S=?``, text that does not parse, ...). Nothing is evaluated and no engine is needed.

    >>> q = classify('"acc": R{"c_rate"}>=0.9 [ F "end" ]')
    >>> (q.name, q.kind, q.reward, q.comparison, q.threshold, q.path.kind, q.path.target)
    ('acc', 'R', 'c_rate', '>=', '0.9', 'F', '"end"')
    >>> q.value_text()
    'R{"c_rate"}=? [ F "end" ]'
"""

from __future__ import annotations

import functools
import re
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field

from generator.props.prism_lang import (
    Binary,
    Filter,
    Func,
    Ident,
    Ite,
    Label,
    Node,
    PathQuant,
    PrismSyntaxError,
    Query as Operator,
    Spans,
    Temporal,
    Unary,
    identifiers,
    parse_property,
    parse_property_spans,
)

__all__ = [
    "COMPARISONS",
    "KINDS",
    "OPERATOR_HEADS",
    "PATH_KINDS",
    "PathFormula",
    "Query",
    "bound_of",
    "children",
    "classify",
    "has_reward_operator",
    "has_unnamed_reward",
    "identifiers",
    "labels",
    "reward_names",
    "split_name",
    "with_default_reward",
]

KINDS = ("P", "R", "multi", "filter", "other")
PATH_KINDS = ("F", "G", "U", "W", "X", "C", "I", "LRA", "S", "other")
COMPARISONS = ("=?", "<=", "<", ">=", ">")
OPERATOR_HEADS = ("P", "Pmin", "Pmax", "R", "Rmin", "Rmax")

_NAME_PREFIX = re.compile(r'^\s*"(?P<name>[^"]+)"\s*:\s*')
_NUMBER_LITERAL = re.compile(r"[0-9.eE+-]+")


# --- the records ------------------------------------------------------------------------


@dataclass(frozen=True)
class PathFormula:
    """The path formula inside ``P...[ ]`` / ``R...[ ]``.

    ``bound`` is the step/time bound as written (``"<=10"``, ``"[3,3]"``, ``"=100"``;
    None when unbounded); ``lower``/``upper`` are its ends as text (None when open).
    ``left`` is the left operand of ``U``/``W``; ``target`` the (right) state formula of
    ``F G U W X`` (None for ``C I LRA S``); ``terms`` are its top-level ``&`` operands as
    tree nodes and ``conjuncts`` the same as written.
    """

    kind: str  # one of PATH_KINDS
    text: str  # the whole path formula as written
    bound: str | None = None
    lower: str | None = None
    upper: str | None = None
    left: str | None = None
    target: str | None = None
    terms: tuple[Node, ...] = field(default=(), repr=False, compare=False)
    conjuncts: tuple[str, ...] = field(default=(), repr=False, compare=False)

    @property
    def unbounded(self) -> bool:
        """F, G, U or W with no step/time bound (not C, I, X, LRA, S)."""
        return self.kind in ("F", "G", "U", "W") and self.bound is None


@dataclass(frozen=True)
class Query:
    """The shape of one property (see the module docstring)."""

    text: str  # the formula without the name prefix, as given
    name: str | None = None
    kind: str = "other"  # one of KINDS
    reward: str | None = None  # R{"r"}: "r" (None: no name given)
    direction: str | None = None  # "min" | "max" | None
    comparison: str | None = None  # "=?" or a threshold operator (COMPARISONS)
    threshold: str | None = None  # the threshold as written ("0.9", "p")
    path: PathFormula | None = None
    filter_op: str | None = None  # filter(op, φ[, states])
    filter_states: str | None = None  # None when the 2-argument form is used
    arguments_text: tuple[str, ...] = ()  # multi/filter: the arguments as written
    arguments: tuple["Query", ...] = ()  # multi: the objectives; filter: (φ,)
    _head: str = field(default="", repr=False)  # text up to the end of the operator head
    _bracket: str = field(default="", repr=False)  # text from "[" to the end

    @property
    def is_operator(self) -> bool:
        return self.kind in ("P", "R")

    @property
    def is_value_query(self) -> bool:
        return self.comparison == "=?"

    @property
    def threshold_value(self) -> float | None:
        """The threshold as a float when it is a number literal (not a constant)."""
        if self.threshold is None or not _NUMBER_LITERAL.fullmatch(self.threshold):
            return None
        try:
            return float(self.threshold)
        except ValueError:
            return None

    def value_text(self, direction: str | None = None) -> str | None:
        """The same query with ``=?`` instead of its numeric threshold (None when it has none);
        ``direction`` ("min"/"max") is written after an operator that has none (``P>=0.9 [..]``
        on an MDP is ``Pmin=? [..] >= 0.9``)."""
        if not self.is_operator or self.threshold_value is None:
            return None
        if direction is not None and direction not in ("min", "max"):
            raise ValueError(f"direction must be 'min' or 'max', got {direction!r}")
        add = direction if direction is not None and self.direction is None else ""
        return f"{self._head}{add}=? {self._bracket}"

    def target_terms(self) -> tuple[Node, ...]:
        """The top-level ``&`` operands of the path target, as tree nodes."""
        return self.path.terms if self.path is not None else ()

    def target_conjuncts(self) -> tuple[str, ...]:
        """The top-level ``&`` operands of the path target as written (``'"end" & fa=2'`` → 2 parts)."""
        return self.path.conjuncts if self.path is not None else ()

    def mentions(self, names: Collection[str]) -> bool:
        """True when a variable/constant in ``names`` occurs (outside quoted labels)."""
        return any(word in names for word in identifiers(self.text))


# --- questions asked of the tree -------------------------------------------------------------


def children(n: Node) -> Iterator[Node]:
    """The direct sub-nodes of ``n`` (bounds, reward indices and state filters included)."""
    if isinstance(n, Unary):
        yield n.arg
    elif isinstance(n, Binary):
        yield from (n.left, n.right)
    elif isinstance(n, Func):
        yield from n.args
    elif isinstance(n, Temporal):
        if n.left is not None:
            yield n.left
        if n.bound is not None:
            yield from (b for b in (n.bound.lower, n.bound.upper) if b is not None)
        if n.right is not None:
            yield n.right
    elif isinstance(n, Operator):
        if not isinstance(n.reward, (str, type(None))):
            yield n.reward
        if n.bound is not None:
            yield n.bound
        yield n.path
        if n.state_filter is not None:
            yield n.state_filter.expr
    elif isinstance(n, Filter):
        yield n.expr
        if n.states is not None:
            yield n.states
    elif isinstance(n, Ite):
        yield from (n.cond, n.then, n.other)
    elif isinstance(n, PathQuant):
        yield n.path


def _walk(n: Node) -> Iterator[Node]:
    """``n`` and every node below it, in the order of the text (pre-order)."""
    stack = [n]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(list(children(node))))


def _conjuncts(n: Node) -> list[Node]:
    if isinstance(n, Binary) and n.op == "&":
        return _conjuncts(n.left) + _conjuncts(n.right)
    return [n]


def split_name(text: str) -> tuple[str | None, str, int]:
    """(name or None, the formula, offset of the formula in ``text``) of ``"name": formula``."""
    m = _NAME_PREFIX.match(text)
    if not m:
        return None, text, 0
    return m.group("name"), text[m.end() :], m.end()


def reward_names(text: str) -> list[str]:
    """Reward structures named as ``R{"r"}`` anywhere in the property (PrismSyntaxError when
    it does not parse)."""
    return [
        n.reward
        for n in _walk(parse_property(text))
        if isinstance(n, Operator) and isinstance(n.reward, str) and n.reward
    ]


def labels(text: str) -> list[str]:
    """Quoted labels (``"end"``), not reward names (``{"r"}``): PRISM's GetAllLabels."""
    return [n.name for n in _walk(parse_property(text)) if isinstance(n, Label) and n.name]


def _unnamed_reward_heads(text: str) -> list[int]:
    """Where the ``R`` operators without a reward name start."""
    node, spans = parse_property_spans(text)
    heads = [spans.span(n) for n in _walk(node) if isinstance(n, Operator) and n.kind == "R" and n.reward is None]
    return [at[0] for at in heads if at is not None]


def has_reward_operator(text: str) -> bool:
    """True when an ``R`` operator occurs (named or not)."""
    return any(isinstance(n, Operator) and n.kind == "R" for n in _walk(parse_property(text)))


def with_default_reward(text: str, reward: str) -> str:
    """``R`` operators without a reward name get ``{"reward"}`` (PRISM's first-structure rule)."""
    for start in sorted(_unnamed_reward_heads(text), reverse=True):
        text = f'{text[:start]}R{{"{reward}"}}{text[start + 1 :]}'
    return text


def has_unnamed_reward(text: str) -> bool:
    return bool(_unnamed_reward_heads(text))


def bound_of(text: str) -> tuple[str, float, str] | None:
    """(comparison, threshold, "=?" text) of a P/R query with a numeric threshold, or None."""
    q = classify(text)
    value_text, bound = q.value_text(), q.threshold_value
    if value_text is None or bound is None or q.comparison is None:
        return None
    return q.comparison, bound, value_text


# --- the classifier --------------------------------------------------------------------


@functools.lru_cache(maxsize=4096)
def classify(text: str) -> Query:
    """The shape of a property (``"name":`` prefix allowed); never raises. Memoised: a sweep
    classifies the same texts at every point, and a :class:`Query` is immutable (frozen
    dataclasses and tuples all the way down)."""
    name, body, _ = split_name(text)
    try:
        node, spans = parse_property_spans(body)
    except (PrismSyntaxError, RecursionError):
        return Query(text=body, name=name)
    return _shape(node, spans, name, (0, len(body)))


def _shape(node: Node, spans: Spans, name: str | None, at: tuple[int, int]) -> Query:
    """The shape of ``node``, written at ``spans.text[at[0]:at[1]]``."""
    full, src = spans.text, spans.source
    text = full[at[0] : at[1]]

    def part(n: Node) -> Query:
        return _shape(n, spans, None, spans.span(n) or (0, 0))

    if isinstance(node, Func) and node.name == "multi":
        return Query(
            text=text,
            name=name,
            kind="multi",
            arguments_text=tuple(src(a) or "" for a in node.args),
            arguments=tuple(part(a) for a in node.args),
        )
    if isinstance(node, Filter):
        states = src(node.states) if node.states is not None else None
        args = (node.op, src(node.expr) or "") + ((states or "",) if node.states is not None else ())
        return Query(
            text=text,
            name=name,
            kind="filter",
            filter_op=node.op,
            filter_states=states,
            arguments_text=args,
            arguments=(part(node.expr),),
        )
    m = re.fullmatch(r"(min|max)?(=\?|<=|<|>=|>)", node.rel) if isinstance(node, Operator) else None
    if not isinstance(node, Operator) or node.kind not in ("P", "R") or m is None:
        return Query(text=text, name=name)
    direction, comparison = m.group(1), m.group(2)
    reward = node.reward if isinstance(node.reward, str) or node.reward is None else src(node.reward)
    threshold, head, bracket = None, "", ""
    bound_at = spans.span(node.bound) if node.bound is not None else None
    if bound_at is not None:  # head: up to the comparison; bracket: from "[" to the end
        threshold = full[bound_at[0] : bound_at[1]]
        head = full[at[0] : bound_at[0]].rstrip()
        head = head[: -len(comparison)].rstrip() if head.endswith(comparison) else head
        bracket = full[full.index("[", bound_at[1]) : at[1]]
    return Query(
        text=text,
        name=name,
        kind=node.kind,
        reward=reward,
        direction=direction,
        comparison=comparison,
        threshold=threshold,
        path=_path(node, spans),
        _head=head,
        _bracket=bracket,
    )


def _path(op: Operator, spans: Spans) -> PathFormula:
    src = spans.source
    p = op.path
    whole = src(p) or ""
    if op.kind == "R" and isinstance(p, Ident) and p.name == "LRA":  # Storm's long-run average
        return PathFormula(kind="LRA", text=whole)
    if not isinstance(p, Temporal) or p.op == "R" or (p.op in ("C", "I", "S") and op.kind != "R"):
        return PathFormula(kind="other", text=whole)
    bound = lower = upper = None
    if p.bound is not None:
        bound = src(p.bound)
        at = spans.span(p)
        if bound is None and p.op in ("C", "I") and at is not None:  # C<=k, I=k: the rest of "C<=k"
            bound = spans.text[at[0] + len(p.op) : at[1]].strip()
        lower = src(p.bound.lower) if p.bound.lower is not None else None
        upper = src(p.bound.upper) if p.bound.upper is not None else None
    if p.op in ("C", "I", "S"):
        return PathFormula(kind=p.op, text=whole, bound=bound, lower=lower, upper=upper)
    terms = tuple(_conjuncts(p.right)) if p.right is not None else ()
    return PathFormula(
        kind=p.op,
        text=whole,
        bound=bound,
        lower=lower,
        upper=upper,
        left=src(p.left) if p.left is not None else None,
        target=src(p.right) if p.right is not None else None,
        terms=terms,
        conjuncts=tuple(src(t) or "" for t in terms),
    )
