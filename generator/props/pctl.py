"""The one classifier of a property's *shape*: every room that asks "is this an
``R{"r"}=? [ F "end" ]``?" asks :func:`classify` instead of keeping its own regex.

It reads PRISM/Storm property text (optionally ``"name":``-prefixed) far enough to say
what kind of query it is, never what it means: the operator (``P`` or ``R``), the reward
structure, ``min``/``max``, ``=?`` or a threshold, the path formula (``F G U W X C I`` and
``LRA``/``S`` with their step/time bounds), its target and left state formulas as text,
and ``multi(...)`` / ``filter(...)`` with their arguments. Anything else is kind
``other`` (state formulas, arithmetic over queries, ``S=?``, ...). Nothing is evaluated
and no engine is needed; whether the text is *valid* is the engine's business (a
malformed text classifies as ``other`` or with ``path.kind == "other"``).

    >>> q = classify('"acc": R{"c_rate"}>=0.9 [ F "end" ]')
    >>> (q.name, q.kind, q.reward, q.comparison, q.threshold, q.path.kind, q.path.target)
    ('acc', 'R', 'c_rate', '>=', '0.9', 'F', '"end"')
    >>> q.value_text()
    'R{"c_rate"}=? [ F "end" ]'
"""

from __future__ import annotations

import re
from collections.abc import Collection
from dataclasses import dataclass, field

KINDS = ("P", "R", "multi", "filter", "other")
PATH_KINDS = ("F", "G", "U", "W", "X", "C", "I", "LRA", "S", "other")
COMPARISONS = ("=?", "<=", "<", ">=", ">")

_TOKEN = re.compile(
    r"""\s*(?:(?P<str>"[^"]*")
    |(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
    |(?P<id>[A-Za-z_][A-Za-z0-9_]*)
    |(?P<op>=\?|<=>|=>|<=|>=|!=|\S))""",
    re.X,
)
_OPERATOR_HEADS = {"P": ("P", None), "Pmin": ("P", "min"), "Pmax": ("P", "max"),
                   "R": ("R", None), "Rmin": ("R", "min"), "Rmax": ("R", "max")}
_OPEN = {"(": ")", "[": "]", "{": "}"}
_NAME_PREFIX = re.compile(r'^\s*"(?P<name>[^"]+)"\s*:\s*')


@dataclass(frozen=True)
class _Tok:
    kind: str  # "str" | "num" | "id" | "op"
    text: str
    start: int
    end: int


def _tokens(text: str) -> list[_Tok]:
    out = []
    pos = 0
    while True:
        m = _TOKEN.match(text, pos)
        if not m or m.lastgroup is None:
            return out
        out.append(_Tok(m.lastgroup, m.group(m.lastgroup), m.start(m.lastgroup), m.end()))
        pos = m.end()


def _close(toks: list[_Tok], i: int) -> int | None:
    """Index of the bracket closing the one at ``toks[i]`` (None when unbalanced)."""
    stack = []
    for j in range(i, len(toks)):
        t = toks[j]
        if t.kind != "op":
            continue
        if t.text in _OPEN:
            stack.append(_OPEN[t.text])
        elif t.text in (")", "]", "}"):
            if not stack or stack.pop() != t.text:
                return None
            if not stack:
                return j
    return None


def _split(toks: list[_Tok], sep: str) -> list[list[_Tok]]:
    """Split a token run at ``sep`` outside brackets."""
    parts: list[list[_Tok]] = [[]]
    depth = 0
    for t in toks:
        if t.kind == "op" and t.text in _OPEN:
            depth += 1
        elif t.kind == "op" and t.text in (")", "]", "}"):
            depth -= 1
        elif depth == 0 and t.kind == "op" and t.text == sep:
            parts.append([])
            continue
        parts[-1].append(t)
    return parts


def _span(text: str, toks: list[_Tok]) -> str:
    return text[toks[0].start:toks[-1].end] if toks else ""


# --- the records ------------------------------------------------------------------------


@dataclass(frozen=True)
class PathFormula:
    """The path formula inside ``P...[ ]`` / ``R...[ ]``.

    ``bound`` is the step/time bound as written (``"<=10"``, ``"[3,3]"``, ``"=100"``;
    None when unbounded); ``lower``/``upper`` are its ends as text (None when open).
    ``left`` is the left operand of ``U``/``W``; ``target`` the (right) state formula of
    ``F G U W X`` (None for ``C I LRA S``).
    """

    kind: str  # one of PATH_KINDS
    text: str  # the whole path formula as written
    bound: str | None = None
    lower: str | None = None
    upper: str | None = None
    left: str | None = None
    target: str | None = None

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
        if self.threshold is None or not re.fullmatch(r"[0-9.eE+-]+", self.threshold):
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

    def target_conjuncts(self) -> tuple[str, ...]:
        """The top-level ``&`` operands of the path target (``'"end" & fa=2'`` → 2 parts)."""
        if self.path is None or self.path.target is None:
            return ()
        target = self.path.target
        return tuple(_span(target, part) for part in _split(_tokens(target), "&"))

    def mentions(self, names: Collection[str]) -> bool:
        """True when a variable/constant in ``names`` occurs (outside quoted labels)."""
        return any(word in names for word in identifiers(self.text))


# --- text facts ---------------------------------------------------------------------------


def split_name(text: str) -> tuple[str | None, str, int]:
    """(name or None, the formula, offset of the formula in ``text``) of ``"name": formula``."""
    m = _NAME_PREFIX.match(text)
    if not m:
        return None, text, 0
    return m.group("name"), text[m.end():], m.end()


def identifiers(text: str) -> list[str]:
    """Identifiers outside quotes, in order (keywords such as ``F`` included)."""
    return [t.text for t in _tokens(text) if t.kind == "id"]


def reward_names(text: str) -> list[str]:
    """Reward structures named as ``{"r"}`` anywhere in the text."""
    toks = _tokens(text)
    return [toks[i + 1].text[1:-1] for i in range(len(toks) - 2)
            if toks[i].text == "{" and toks[i + 1].kind == "str" and toks[i + 2].text == "}"
            and toks[i + 1].text != '""']


def labels(text: str) -> list[str]:
    """Quoted labels (``"end"``), not reward names (``{"r"}``)."""
    toks = _tokens(text)
    return [t.text[1:-1] for i, t in enumerate(toks)
            if t.kind == "str" and t.text != '""' and not (i and toks[i - 1].text == "{")]


def _unnamed_reward_heads(toks: list[_Tok]) -> list[_Tok]:
    out = []
    for i, t in enumerate(toks):
        if t.kind == "id" and t.text in ("R", "Rmin", "Rmax"):
            nxt = toks[i + 1] if i + 1 < len(toks) else None
            if nxt is None:
                continue
            if t.text == "R" and nxt.kind == "id" and nxt.text in ("min", "max"):
                nxt = toks[i + 2] if i + 2 < len(toks) else None
            if nxt is not None and nxt.kind == "op" and nxt.text[0] in "=<>[":
                out.append(t)
    return out


def has_reward_operator(text: str) -> bool:
    """True when an ``R`` operator occurs (named or not)."""
    return bool(reward_names(text)) or bool(_unnamed_reward_heads(_tokens(text)))


def with_default_reward(text: str, reward: str) -> str:
    """``R`` operators without a reward name get ``{"reward"}`` (PRISM's first-structure rule)."""
    heads = _unnamed_reward_heads(_tokens(text))
    for t in reversed(heads):
        text = f'{text[:t.start]}R{{"{reward}"}}{text[t.start + 1:]}'
    return text


def has_unnamed_reward(text: str) -> bool:
    return bool(_unnamed_reward_heads(_tokens(text)))


def bound_of(text: str) -> tuple[str, float, str] | None:
    """(comparison, threshold, "=?" text) of a P/R query with a numeric threshold, or None."""
    q = classify(text)
    value_text, bound = q.value_text(), q.threshold_value
    if value_text is None or bound is None or q.comparison is None:
        return None
    return q.comparison, bound, value_text


# --- the classifier --------------------------------------------------------------------


def classify(text: str) -> Query:
    """The shape of a property (``"name":`` prefix allowed); never raises."""
    name, body, _ = split_name(text)
    return _classify(body, name)


def _classify(text: str, name: str | None) -> Query:
    toks = _tokens(text)
    other = Query(text=text, name=name)
    if not toks:
        return other
    head = toks[0]
    if head.kind == "id" and head.text in ("filter", "multi") and len(toks) > 1 and toks[1].text == "(":
        end = _close(toks, 1)
        if end != len(toks) - 1:
            return other
        args = [_span(text, part) for part in _split(toks[2:end], ",")]
        if head.text == "multi":
            return Query(text=text, name=name, kind="multi", arguments_text=tuple(args),
                         arguments=tuple(_classify(a, None) for a in args))
        return Query(text=text, name=name, kind="filter", filter_op=args[0] or None,
                     filter_states=args[2] if len(args) == 3 else None, arguments_text=tuple(args),
                     arguments=(_classify(args[1], None),) if len(args) > 1 else ())
    if head.kind != "id" or head.text not in _OPERATOR_HEADS:
        return other
    kind, direction = _OPERATOR_HEADS[head.text]
    i = 1
    reward = None
    if kind == "R" and i < len(toks) and toks[i].text == "{":
        end = _close(toks, i)
        if end is None:
            return other
        inner = _span(text, toks[i + 1:end])
        reward = inner[1:-1] if len(toks[i + 1:end]) == 1 and toks[i + 1].kind == "str" else inner
        i = end + 1
    if direction is None and i < len(toks) and toks[i].kind == "id" and toks[i].text in ("min", "max"):
        direction = toks[i].text
        i += 1
    if i >= len(toks):
        return other
    head_end = toks[i - 1].end
    comparison, threshold = None, None
    if toks[i].text == "=?":
        comparison = "=?"
        i += 1
    elif toks[i].text in COMPARISONS:
        comparison = toks[i].text
        j = i + 1
        while j < len(toks) and toks[j].text != "[":
            j += 1
        threshold = _span(text, toks[i + 1:j]) or None
        i = j
    else:
        return other
    if i >= len(toks) or toks[i].text != "[":
        return other
    end = _close(toks, i)
    if end != len(toks) - 1:
        return other  # arithmetic over queries, or unbalanced
    path = _path(text, toks[i + 1:end], kind)
    return Query(text=text, name=name, kind=kind, reward=reward, direction=direction,
                 comparison=comparison, threshold=threshold, path=path,
                 _head=text[:head_end], _bracket=text[toks[i].start:])


def _bound(text: str, toks: list[_Tok], k: int) -> tuple[str | None, str | None, str | None, int] | None:
    """(bound text, lower, upper, index after) of a bound starting at ``toks[k]``."""
    if k >= len(toks) or toks[k].kind != "op":
        return None, None, None, k
    t = toks[k]
    if t.text == "[":
        end = _close(toks, k)
        if end is None:
            return None
        ends = _split(toks[k + 1:end], ",")
        if len(ends) != 2:
            return None
        return _span(text, toks[k:end + 1]), _span(text, ends[0]), _span(text, ends[1]), end + 1
    if t.text not in ("<=", "<", ">=", ">", "="):
        return None, None, None, k
    j = k + 1
    if j >= len(toks):
        return None
    if toks[j].text == "(":
        close = _close(toks, j)
        if close is None:
            return None
        stop = close + 1
    else:
        stop = j + 1
    value = _span(text, toks[j:stop])
    lower = value if t.text in (">=", ">", "=") else None
    upper = value if t.text in ("<=", "<", "=") else None
    return _span(text, toks[k:stop]), lower, upper, stop


def _path(text: str, toks: list[_Tok], operator: str) -> PathFormula:
    whole = _span(text, toks)
    other = PathFormula(kind="other", text=whole)
    if not toks:
        return other
    first = toks[0]
    word = first.text if first.kind == "id" else ""
    if word in ("F", "G", "X"):
        b = _bound(text, toks, 1) if word != "X" else (None, None, None, 1)
        if b is None or b[3] >= len(toks):
            return other
        return PathFormula(kind=word, text=whole, bound=b[0], lower=b[1], upper=b[2],
                           target=_span(text, toks[b[3]:]))
    if operator == "R" and word in ("C", "I", "LRA", "S"):
        b = _bound(text, toks, 1) if word in ("C", "I") else (None, None, None, 1)
        if b is None or b[3] != len(toks) or (word == "I" and b[0] is None):
            return other
        return PathFormula(kind=word, text=whole, bound=b[0], lower=b[1], upper=b[2])
    depth = 0
    for k, t in enumerate(toks):
        if t.kind == "op" and t.text in _OPEN:
            depth += 1
        elif t.kind == "op" and t.text in (")", "]", "}"):
            depth -= 1
        elif depth == 0 and t.kind == "id" and t.text in ("U", "W") and k > 0:
            b = _bound(text, toks, k + 1)
            if b is None or b[3] >= len(toks):
                return other
            return PathFormula(kind=t.text, text=whole, bound=b[0], lower=b[1], upper=b[2],
                               left=_span(text, toks[:k]), target=_span(text, toks[b[3]:]))
    return other
