"""Exact translation of a property of the full DTMC into one of the compact DTMC.

Why it is exact. The full DTMC counts rounds (``r``); the compact one does not. From the
start, step 0 (``ph=0``) is followed by three steps per round (``ph=1`` act, ``ph=2`` trust,
``ph=3`` update, render/prism.py STEPS_PER_ROUND), so at step s < K = 1 + 3N the full model
is in the compact model's step-s state with ``r = round_of(s)`` (0 for s <= 3, else
(s-1) // 3). From step K on the full model sits in its "end" state forever: the compact
step-K state except ``task`` (the full model keeps the last round's task, the compact one
draws the next) and with ``r = N``. Hence, for state formulas over any model variable:

* an atom on ``r`` (``r<10``, ``r>=N-5``, the label "end" = ``r=N``) is a set of rounds, i.e.
  a window of steps: ``F (r<10 & phi)`` == ``F<=30 phi``; the window of the end round is
  clamped to step K (the state no longer changes);
* unbounded F, G, U are bounded by K; ``G phi`` == 1 - ``F !phi`` (a complement: the
  result is 1 - value, bounds flip); X is the step window [1,1];
* a formula evaluated at step K (the end state) must not mention ``task``;
* ``C<=k`` == ``C<=min(k,K)`` for rewards that are the same in both forms, do not mention r
  and are zero in the end state; ``I=k`` (k < K) is the same; ``R[F target]`` for a target
  that first holds at step s0 on every path (``F "end"``: s0 = K) is ``C<=s0``; the
  "instant" rewards trust_end/fatigue_end (collected at step K-1 in the full model, state
  rewards ``ph=1`` in the compact one) become ``I=K`` or 0 (``C<=0``);
* a nested P/R operator is the same number in both forms at step s when its path formula
  looks at most B steps ahead and s + B < K (the B steps stay before the end); it must not
  mention r.

Anything else (LTL, filters, a reward to a target that is not reached on every path, a
target whose rounds form several windows, ...) returns ``None``: the caller checks it on the
full model. The rules are tested property by property against the full model in exact
arithmetic (tests/engines/test_compact.py).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any, Union

from generator.props.pctl import Query, classify

INSTANT_REWARDS = frozenset({"trust_end", "fatigue_end"})
ROUND_VAR = "r"


class Untranslatable(Exception):
    """The property is outside the translated fragment (check it on the full model)."""


# ---------------------------------------------------------------------------- tokens

_TOKEN = re.compile(r'\s*(?:(?P<str>"[^"]*")|(?P<num>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+)'
                    r'|(?P<id>[A-Za-z_][A-Za-z0-9_]*)'
                    r'|(?P<op><=>|=>|<=|>=|!=|[<>=&|!()\[\]{},+\-*/?:;]))')


@dataclass(frozen=True)
class Tok:
    kind: str   # str num id op
    text: str
    start: int
    end: int


def tokenize(text: str) -> list[Tok]:
    out, i = [], 0
    while i < len(text):
        if text[i:].strip() == "":
            break
        m = _TOKEN.match(text, i)
        if not m:
            raise Untranslatable(f"cannot read {text[i:i + 10]!r}")
        kind = m.lastgroup or "op"
        out.append(Tok(kind, m.group(kind), m.start(kind), m.end(kind)))
        i = m.end()
    return out


# ---------------------------------------------------------------------------- AST

@dataclass(frozen=True)
class Bool:
    value: bool


@dataclass(frozen=True)
class Label:
    name: str


@dataclass(frozen=True)
class Atom:
    text: str
    idents: frozenset[str]
    rcmp: tuple[str, int] | None = None      # ("<", 10) for ``r<10`` / ``10>r``


@dataclass(frozen=True)
class Not:
    arg: "State"


@dataclass(frozen=True)
class BinOp:
    op: str            # & | => <=>
    left: "State"
    right: "State"


@dataclass(frozen=True)
class Until:
    left: "State"      # Bool(True) for F
    right: "State"
    lo: int = 0
    hi: int | None = None


@dataclass(frozen=True)
class Globally:
    arg: "State"
    lo: int = 0
    hi: int | None = None


@dataclass(frozen=True)
class Cumulative:
    k: int


@dataclass(frozen=True)
class Instant:
    k: int


@dataclass(frozen=True)
class Operator:
    head: str          # P, Pmin, R{"time"}max, ...
    kind: str          # "P" or "R"
    reward: str | None
    cmp: str           # "=?" or "<=", ">", ...
    bound: str | None  # the threshold text
    path: "PathF"


State = Union[Bool, Label, Atom, Not, BinOp, Operator]
PathF = Union[Until, Globally, Cumulative, Instant]

_BOOL_STOP = {"&", "|", "=>", "<=>", ")", "]", ";", ","}
_ARITH = {"=", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "?"}
_TEMPORAL = {"F", "G", "X", "U", "W", "R", "C", "I", "S"}
_CMP = {"<", "<=", ">", ">="}


class Parser:
    def __init__(self, text: str, constants: dict[str, int]):
        self.text = text
        self.toks = tokenize(text)
        self.i = 0
        self.consts = constants

    def peek(self, k: int = 0) -> Tok | None:
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else None

    def next(self) -> Tok:
        t = self.peek()
        if t is None:
            raise Untranslatable("unexpected end")
        self.i += 1
        return t

    def expect(self, text: str) -> None:
        t = self.next()
        if t.text != text:
            raise Untranslatable(f"expected {text!r}, got {t.text!r}")

    def at(self, *texts: str) -> bool:
        t = self.peek()
        return t is not None and t.text in texts

    # -- state formulas, lowest precedence first
    def state(self) -> State:
        left = self.implies()
        while self.at("<=>"):
            self.next()
            left = BinOp("<=>", left, self.implies())
        return left

    def implies(self) -> State:
        left = self.disj()
        if self.at("=>"):
            self.next()
            return BinOp("=>", left, self.implies())
        return left

    def disj(self) -> State:
        left = self.conj()
        while self.at("|"):
            self.next()
            left = BinOp("|", left, self.conj())
        return left

    def conj(self) -> State:
        left = self.unary()
        while self.at("&"):
            self.next()
            left = BinOp("&", left, self.unary())
        return left

    def unary(self) -> State:
        if self.at("!"):
            self.next()
            return Not(self.unary())
        return self.primary()

    def primary(self) -> State:
        t = self.peek()
        if t is None:
            raise Untranslatable("unexpected end")
        if t.kind == "str":
            self.next()
            return Label(t.text[1:-1])
        if t.kind == "id" and t.text in ("true", "false") and not self._arith_follows(self.i + 1):
            self.next()
            return Bool(t.text == "true")
        if t.kind == "id" and self._operator_start():
            return self.operator()
        if t.text == "(":
            close = self._matching(self.i)
            if not self._arith_follows(close + 1):
                self.next()
                inner = self.state()
                self.expect(")")
                return inner
        return self.atom()

    def _matching(self, i: int) -> int:
        depth = 0
        for j in range(i, len(self.toks)):
            if self.toks[j].text == "(":
                depth += 1
            elif self.toks[j].text == ")":
                depth -= 1
                if depth == 0:
                    return j
        raise Untranslatable("unbalanced parentheses")

    def _arith_follows(self, j: int) -> bool:
        return j < len(self.toks) and self.toks[j].text in _ARITH

    def _operator_start(self) -> bool:
        t, n = self.peek(), self.peek(1)
        if t is None or n is None:
            return False
        if t.text in ("P", "Pmin", "Pmax"):
            return n.text in ("=", "<", "<=", ">", ">=")
        if t.text in ("R", "Rmin", "Rmax"):
            return n.text in ("{", "=", "<", "<=", ">", ">=")
        return False

    def atom(self) -> Atom:
        start, depth, idents = self.i, 0, set()
        while True:
            t = self.peek()
            if t is None or (depth == 0 and (t.text in _BOOL_STOP or t.text == "U")):
                break
            if t.text in ("?", ":") or t.kind == "str":
                raise Untranslatable("conditional or label inside an expression")
            if t.kind == "id" and t.text in _TEMPORAL:
                raise Untranslatable("temporal operator inside a state formula (LTL)")
            if t.text == "(":
                depth += 1
            elif t.text == ")":
                depth -= 1
            elif t.kind == "id":
                idents.add(t.text)
            self.next()
        toks = self.toks[start:self.i]
        if not toks:
            raise Untranslatable("empty expression")
        text = self.text[toks[0].start:toks[-1].end]
        return Atom(text, frozenset(idents), self._rcmp(toks))

    def _rcmp(self, toks: list[Tok]) -> tuple[str, int] | None:
        """``r OP c`` / ``c OP r`` with c a constant integer expression."""
        while len(toks) >= 2 and toks[0].text == "(" and toks[-1].text == ")" \
                and self._balanced(toks[1:-1]):
            toks = toks[1:-1]
        ops = [k for k, t in enumerate(toks) if t.text in ("=", "!=", "<", "<=", ">", ">=")]
        if len(ops) != 1:
            return None
        k = ops[0]
        lhs, op, rhs = toks[:k], toks[k].text, toks[k + 1:]
        flip = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "=": "=", "!=": "!="}
        if [t.text for t in lhs] == [ROUND_VAR]:
            c = self._const(rhs)
            return None if c is None else (op, c)
        if [t.text for t in rhs] == [ROUND_VAR]:
            c = self._const(lhs)
            return None if c is None else (flip[op], c)
        return None

    @staticmethod
    def _balanced(toks: list[Tok]) -> bool:
        depth = 0
        for t in toks:
            depth += {"(": 1, ")": -1}.get(t.text, 0)
            if depth < 0:
                return False
        return depth == 0

    def _const(self, toks: list[Tok]) -> int | None:
        """Value of an integer expression of literals, known constants, + - * and ()."""
        src = []
        for t in toks:
            if t.kind == "num" and t.text.isdigit():
                src.append(t.text)
            elif t.kind == "id" and t.text in self.consts:
                src.append(str(self.consts[t.text]))
            elif t.text in ("+", "-", "*", "(", ")"):
                src.append(t.text)
            else:
                return None
        try:
            return int(eval(" ".join(src), {"__builtins__": {}}, {}))  # digits/+-*() only
        except (SyntaxError, TypeError, ValueError):
            return None

    # -- operators: their shape comes from the one classifier (props/pctl.py)
    def operator(self) -> Operator:
        """The P/R operator starting here: its extent is the head up to the matching ``]``."""
        j = self.i
        while j < len(self.toks) and self.toks[j].text != "[":
            j += 1
        depth = 0
        for k in range(j, len(self.toks)):
            depth += {"[": 1, "]": -1}.get(self.toks[k].text, 0)
            if depth == 0:
                break
        else:
            raise Untranslatable("unbalanced brackets")
        span = self.text[self.toks[self.i].start:self.toks[k].end]
        self.i = k + 1
        return operator_from(classify(span), self.consts)

    def const_value(self, text: str | None) -> int:
        v = self._const(tokenize(text)) if text is not None else None
        if v is None or v < 0:
            raise Untranslatable("time bound is not a constant integer")
        return v


def _state_of(text: str | None, consts: dict[str, int]) -> State:
    if text is None:
        raise Untranslatable("missing state formula")
    p = Parser(text, consts)
    f = p.state()
    if p.peek() is not None:
        raise Untranslatable(f"unexpected {p.peek().text!r}")
    return f


def _window(path: Any, p: Parser) -> tuple[int, int | None]:
    """(lo, hi) steps of a path bound (``<=k``, ``<k``, ``>=k``, ``>k``, ``[a,b]``)."""
    b = path.bound
    if b is None:
        return 0, None
    if b.startswith("["):
        return p.const_value(path.lower), p.const_value(path.upper)
    if b.startswith("<="):
        return 0, p.const_value(path.upper)
    if b.startswith("<"):
        return 0, p.const_value(path.upper) - 1
    if b.startswith(">="):
        return p.const_value(path.lower), None
    if b.startswith(">"):
        return p.const_value(path.lower) + 1, None
    raise Untranslatable(f"bound {b!r}")


def operator_from(q: Query, consts: dict[str, int]) -> Operator:
    """The AST of a classified P/R query (Untranslatable outside the fragment)."""
    if not q.is_operator or q.path is None:
        raise Untranslatable("not a P or R operator")
    if q.kind == "R" and q.reward is None:
        raise Untranslatable("unnamed reward structure")
    if q.comparison != "=?" and (q.threshold is None or q.threshold_value is None):
        raise Untranslatable("threshold is not a number")
    head = ("P" if q.kind == "P" else f'R{{"{q.reward}"}}') + (q.direction or "")
    path, p = q.path, Parser("", consts)
    new: PathF
    if q.kind == "P" and path.kind == "F":
        lo, hi = _window(path, p)
        new = Until(Bool(True), _state_of(path.target, consts), lo, hi)
    elif q.kind == "P" and path.kind == "G":
        lo, hi = _window(path, p)
        new = Globally(_state_of(path.target, consts), lo, hi)
    elif q.kind == "P" and path.kind == "X":
        new = Until(Bool(True), _state_of(path.target, consts), 1, 1)
    elif q.kind == "P" and path.kind == "U":
        lo, hi = _window(path, p)
        new = Until(_state_of(path.left, consts), _state_of(path.target, consts), lo, hi)
    elif q.kind == "R" and path.kind == "C" and path.bound and path.bound.startswith("<="):
        new = Cumulative(p.const_value(path.upper))
    elif q.kind == "R" and path.kind == "I":
        new = Instant(p.const_value(path.lower))
    elif q.kind == "R" and path.kind == "F" and path.bound is None:
        new = Until(Bool(True), _state_of(path.target, consts))
    else:
        raise Untranslatable(f"path formula {path.kind} {path.bound or ''}")
    return Operator(head, q.kind, q.reward, q.comparison or "=?", q.threshold, new)


def parse(text: str, constants: dict[str, int] | None = None) -> Operator:
    """The top-level P or R operator of a property (Untranslatable otherwise)."""
    return operator_from(classify(text), constants or {})


# ---------------------------------------------------------------------------- printing

def show(f: State | PathF) -> str:
    if isinstance(f, Bool):
        return "true" if f.value else "false"
    if isinstance(f, Label):
        return f'"{f.name}"'
    if isinstance(f, Atom):
        return f.text if re.fullmatch(r"[\w.]+\s*(?:<=|>=|!=|=|<|>)\s*[\w.]+", f.text) \
            else f"({f.text})"
    if isinstance(f, Not):
        return f"!{show(f.arg)}" if isinstance(f.arg, (Bool, Label, BinOp)) \
            or (isinstance(f.arg, Atom) and show(f.arg).startswith("(")) else f"!({show(f.arg)})"
    if isinstance(f, BinOp):
        return f"({show(f.left)} {f.op} {show(f.right)})"
    if isinstance(f, Operator):
        cmp = "=?" if f.cmp == "=?" else f"{f.cmp}{f.bound}"
        return f"{f.head}{cmp} [ {show(f.path)} ]"
    if isinstance(f, Until):
        b = _show_bound(f.lo, f.hi)
        if isinstance(f.left, Bool) and f.left.value:
            return f"F{b} {show(f.right)}"
        return f"{show(f.left)} U{b} {show(f.right)}"
    if isinstance(f, Globally):
        return f"G{_show_bound(f.lo, f.hi)} {show(f.arg)}"
    if isinstance(f, Cumulative):
        return f"C<={f.k}"
    if isinstance(f, Instant):
        return f"I={f.k}"
    raise TypeError(f)


def _show_bound(lo: int, hi: int | None) -> str:
    if hi is None:
        return "" if lo == 0 else f">={lo}"
    return f"<={hi}" if lo == 0 else f"[{lo},{hi}]"


# ---------------------------------------------------------------------------- model facts

@dataclass(frozen=True)
class ModelFacts:
    """What the translation needs to know about the full model and its compact form."""

    rounds: int
    idents: frozenset[str]                       # variables, formulas, constants of the model
    depends: dict[str, frozenset[str]]           # formula/variable -> variables it reads
    full_rewards: dict[str, str]                 # reward name -> body (full form)
    compact_rewards: dict[str, str]              # reward name -> body (compact form)

    @property
    def horizon(self) -> int:
        return 1 + 3 * self.rounds

    def variables_of(self, idents: frozenset[str]) -> frozenset[str]:
        out: set[str] = set()
        for name in idents:
            out |= self.depends.get(name, frozenset())
        return frozenset(out)


def _strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", text)


def reward_blocks(model_text: str) -> dict[str, str]:
    """Reward structure name -> its body (comments removed), from a PRISM model."""
    return {m.group(1): m.group(2).strip() for m in
            re.finditer(r'rewards\s+"([^"]+)"(.*?)endrewards', _strip_comments(model_text), re.S)}


def model_facts(full_text: str, compact_text: str | None = None) -> ModelFacts:
    text = _strip_comments(full_text)
    m = re.search(r"const\s+int\s+N\s*=\s*(\d+)\s*;", text)
    if not m:
        raise Untranslatable("the model has no round count N")
    variables = set(re.findall(r"^\s*([A-Za-z_]\w*)\s*:\s*(?:\[|bool)", text, re.M))
    consts = set(re.findall(r"const\s+(?:int|double|bool)?\s*([A-Za-z_]\w*)", text))
    formulas = dict(re.findall(r"formula\s+([A-Za-z_]\w*)\s*=\s*([^;]*);", text))
    depends: dict[str, frozenset[str]] = {v: frozenset({v}) for v in variables}
    depends.update({c: frozenset() for c in consts})

    def resolve(name: str, seen: frozenset[str]) -> frozenset[str]:
        if name in depends:
            return depends[name]
        if name in seen or name not in formulas:
            return frozenset()
        out: set[str] = set()
        for ident in re.findall(r"[A-Za-z_]\w*", formulas[name]):
            out |= resolve(ident, seen | {name})
        depends[name] = frozenset(out)
        return depends[name]

    for f in formulas:
        resolve(f, frozenset())
    return ModelFacts(int(m.group(1)), frozenset(depends), depends, reward_blocks(full_text),
                      reward_blocks(compact_text) if compact_text else reward_blocks(full_text))


# ---------------------------------------------------------------------------- translation

@dataclass(frozen=True)
class Translation:
    text: str            # the property on the compact model
    complement: bool     # the full model's value is 1 - this value (G via F)
    rule: str            # short description for the record's note


def _simplify(f: State) -> State:
    if isinstance(f, Not):
        a = _simplify(f.arg)
        if isinstance(a, Not):
            return a.arg
        return Bool(not a.value) if isinstance(a, Bool) else Not(a)
    if isinstance(f, BinOp):
        a, b = _simplify(f.left), _simplify(f.right)
        if f.op == "=>":
            a, op = _simplify(Not(a)), "|"
        else:
            op = f.op
        if op == "&":
            if isinstance(a, Bool):
                return b if a.value else Bool(False)
            if isinstance(b, Bool):
                return a if b.value else Bool(False)
        if op == "|":
            if isinstance(a, Bool):
                return Bool(True) if a.value else b
            if isinstance(b, Bool):
                return Bool(True) if b.value else a
        if op == "<=>":
            if isinstance(a, Bool):
                return b if a.value else _simplify(Not(b))
            if isinstance(b, Bool):
                return a if b.value else _simplify(Not(a))
        return BinOp(op, a, b)
    return f


def _rtest(op: str, c: int, r: int) -> bool:
    return {"=": r == c, "!=": r != c, "<": r < c, "<=": r <= c, ">": r > c, ">=": r >= c}[op]


class _Translator:
    def __init__(self, facts: ModelFacts):
        self.f = facts
        self.N = facts.rounds
        self.K = facts.horizon

    # -- round structure
    def _at_round(self, f: State, j: int) -> State:
        """``f`` with every r-atom (and the label "end") decided for round j."""
        if isinstance(f, Label):
            if f.name == "end":
                return Bool(j == self.N)
            if f.name == "init":
                return f
            raise Untranslatable(f'label "{f.name}"')
        if isinstance(f, Atom):
            unknown = f.idents - self.f.idents
            if unknown:
                raise Untranslatable(f"unknown identifier {sorted(unknown)[0]}")
            if ROUND_VAR in self.f.variables_of(f.idents):
                if f.rcmp is None:
                    raise Untranslatable(f"expression {f.text!r} on r is not r OP constant")
                return Bool(_rtest(*f.rcmp, j))
            return f
        if isinstance(f, Not):
            return Not(self._at_round(f.arg, j))
        if isinstance(f, BinOp):
            return BinOp(f.op, self._at_round(f.left, j), self._at_round(f.right, j))
        if isinstance(f, Operator):
            self._check_nested(f)
            return f
        return f

    def rounds_split(self, f: State) -> list[tuple[int, int, State]]:
        """Maximal runs of rounds [a, b] on which ``f`` is one r-free formula (not false)."""
        runs: list[list] = []
        for j in range(self.N + 1):
            g = _simplify(self._at_round(f, j))
            key = show(g)
            if runs and runs[-1][3] == key:
                runs[-1][1] = j
            else:
                runs.append([j, j, g, key])
        return [(a, b, g) for a, b, g, _ in runs if not (isinstance(g, Bool) and not g.value)]

    def steps_of(self, a: int, b: int) -> tuple[int, int]:
        """Steps of rounds a..b, the end round clamped to step K."""
        lo = 0 if a == 0 else (self.K if a >= self.N else 1 + 3 * a)
        hi = self.K if b >= self.N else 3 + 3 * b
        return lo, hi

    # -- nested operators
    def _lookahead(self, path: PathF) -> int:
        if isinstance(path, (Until, Globally)):
            if path.hi is None:
                raise Untranslatable("nested operator with an unbounded path formula")
            return path.hi + max(self._depth(path.right if isinstance(path, Until) else path.arg),
                                 self._depth(path.left) if isinstance(path, Until) else 0)
        if isinstance(path, (Cumulative, Instant)):
            return path.k
        raise Untranslatable("nested operator")

    def _depth(self, f: State) -> int:
        """Steps ahead that the nested operators of ``f`` look (0 without any)."""
        if isinstance(f, Operator):
            return self._lookahead(f.path)
        if isinstance(f, Not):
            return self._depth(f.arg)
        if isinstance(f, BinOp):
            return max(self._depth(f.left), self._depth(f.right))
        return 0

    def _check_nested(self, op: Operator) -> None:
        if op.cmp == "=?":
            raise Untranslatable("=? inside a state formula")
        if op.kind == "R" and self._reward_kind(op.reward) != "same":
            raise Untranslatable("nested reward that differs between the forms")
        for sub in _state_parts(op.path):
            if ROUND_VAR in self._vars(sub) or _mentions_end(sub):
                raise Untranslatable("nested operator on r")
            self._at_round(sub, 0)            # unknown identifiers, nested-nested checks

    def _vars(self, f: State) -> frozenset[str]:
        if isinstance(f, Atom):
            return self.f.variables_of(f.idents)
        if isinstance(f, Not):
            return self._vars(f.arg)
        if isinstance(f, BinOp):
            return self._vars(f.left) | self._vars(f.right)
        if isinstance(f, Operator):
            out: frozenset[str] = frozenset()
            for sub in _state_parts(f.path):
                out |= self._vars(sub)
            return out
        return frozenset()

    def _window_ok(self, f: State, hi: int) -> None:
        """``f`` is evaluated at steps <= hi: the end state and nested look-ahead allow it."""
        if hi >= self.K and "task" in self._vars(f):
            raise Untranslatable("formula on task at the end state")
        d = self._depth(f)
        if d and hi + d >= self.K:
            raise Untranslatable("nested operator looks past the end")

    # -- path formulas
    def eventually(self, left: State, target: State, lo: int, hi: int | None
                   ) -> tuple[Until, State]:
        runs = self.rounds_split(target)
        if not runs:
            return Until(Bool(True), Bool(False), 0, 0), Bool(False)
        if len(runs) > 1:
            raise Untranslatable("target holds in several round windows")
        a, b, g = runs[0]
        s_lo, s_hi = self.steps_of(a, b)
        w_lo = min(max(lo, s_lo), self.K)
        w_hi = min(s_hi, self.K if hi is None else min(hi, self.K))
        if lo > self.K and not (isinstance(left, Bool) and left.value):
            raise Untranslatable("until with a lower bound past the end")
        if w_lo > w_hi:
            return Until(Bool(True), Bool(False), 0, 0), Bool(False)
        left_runs = self.rounds_split(left)
        if isinstance(left, Bool) and left.value:
            new_left: State = Bool(True)
        elif len(left_runs) == 1 and left_runs[0][:2] == (0, self.N):
            new_left = left_runs[0][2]
            self._window_ok(new_left, w_hi - 1)
        else:
            raise Untranslatable("left side of U depends on r")
        self._window_ok(g, w_hi)
        return Until(new_left, g, w_lo, w_hi), g

    # -- rewards
    def _reward_kind(self, name: str | None) -> str:
        if name is None or name not in self.f.full_rewards:
            raise Untranslatable(f"unknown reward {name!r}")
        full, comp = self.f.full_rewards[name], self.f.compact_rewards.get(name)
        if name in INSTANT_REWARDS and comp is not None and re.search(r"\br\s*=\s*N\s*-\s*1\b", full):
            return "instant"
        if comp is None or _norm(full) != _norm(comp):
            raise Untranslatable(f"reward {name!r} differs between the forms")
        if re.search(rf"(?<![\w']){ROUND_VAR}(?![\w'])", full):
            raise Untranslatable(f"reward {name!r} depends on r")
        return "same"

    def _zero_at_end(self, name: str) -> bool:
        """Every item of the reward needs a phase other than 1 (the end state has ph=1)."""
        items = [i.strip() for i in self.f.full_rewards[name].split(";") if i.strip()]
        return all(re.match(r"^(?:\[\w+\]\s*)?ph\s*=\s*[023]\s*(?:&|:)", i) for i in items)

    def _uses_task(self, name: str) -> bool:
        body = self.f.full_rewards[name]
        return "task" in self.f.variables_of(frozenset(re.findall(r"[A-Za-z_]\w*", body)))

    def reward(self, op: Operator) -> Translation:
        kind = self._reward_kind(op.reward)
        path, K = op.path, self.K
        zero = Cumulative(0)
        if isinstance(path, Cumulative):
            if kind == "instant":
                new, rule = (Instant(K), "collected at step K-1") if path.k >= K \
                    else (zero, "collected at step K-1 only: 0")
            elif path.k <= K:
                new, rule = path, "same steps"
            elif self._zero_at_end(op.reward):
                new, rule = Cumulative(K), "zero in the end state"
            else:
                raise Untranslatable("cumulative reward past the end, nonzero at the end")
        elif isinstance(path, Instant):
            if kind == "instant":
                new, rule = (Instant(K), "collected at step K-1") if path.k == K - 1 \
                    else (zero, "collected at step K-1 only: 0")
            elif path.k < K:
                new, rule = path, "same step"
            elif self._zero_at_end(op.reward):
                new, rule = zero, "zero in the end state"
            elif not self._uses_task(op.reward):
                new, rule = Instant(K), "end state = step K"
            else:
                raise Untranslatable("instantaneous reward at the end state on task")
        else:
            assert isinstance(path, Until)
            runs = self.rounds_split(path.right)
            if len(runs) != 1 or runs[0][1] != self.N or show(runs[0][2]) != "true":
                raise Untranslatable("reward to a target that is not a round window to the end")
            s0 = self.steps_of(runs[0][0], self.N)[0]
            if kind == "instant":
                new, rule = (Instant(K), "collected at step K-1") if s0 >= K \
                    else (zero, "target before step K-1: 0")
            else:
                new, rule = Cumulative(s0), f"target first holds at step {s0}"
        return Translation(show(Operator(op.head, "R", op.reward, op.cmp, op.bound, new)),
                           False, rule)

    def probability(self, op: Operator) -> Translation:
        path = op.path
        if isinstance(path, Globally):
            until, _ = self.eventually(Bool(True), Not(path.arg), path.lo, path.hi)
            head = op.head.replace("min", "\0").replace("max", "min").replace("\0", "max")
            cmp, bound = op.cmp, op.bound
            if bound is not None:
                cmp = {"<": ">", "<=": ">=", ">": "<", ">=": "<="}[cmp]
                bound = _one_minus(bound)
            return Translation(show(Operator(head, "P", None, cmp, bound, until)), True,
                               "G as 1 - F !phi")
        assert isinstance(path, Until)
        until, _ = self.eventually(path.left, path.right, path.lo, path.hi)
        return Translation(show(Operator(op.head, "P", None, op.cmp, op.bound, until)), False,
                           "step window")


def _norm(body: str) -> str:
    return re.sub(r"\s+", "", body)


def _one_minus(bound: str) -> str:
    try:
        return str(Decimal(1) - Decimal(bound))
    except InvalidOperation:
        raise Untranslatable(f"threshold {bound!r}") from None


def _state_parts(path: PathF) -> list[State]:
    if isinstance(path, Until):
        return [path.left, path.right]
    if isinstance(path, Globally):
        return [path.arg]
    return []


def _mentions_end(f: State) -> bool:
    if isinstance(f, Label):
        return f.name == "end"
    if isinstance(f, Not):
        return _mentions_end(f.arg)
    if isinstance(f, BinOp):
        return _mentions_end(f.left) or _mentions_end(f.right)
    if isinstance(f, Operator):
        return any(_mentions_end(s) for s in _state_parts(f.path))
    return False


def translate_property(text: str, facts: ModelFacts) -> Translation | None:
    """The compact-form property equal to ``text`` on the full model, or None."""
    try:
        op = parse(text, {"N": facts.rounds})
        t = _Translator(facts)
        return t.reward(op) if op.kind == "R" else t.probability(op)
    except Untranslatable:
        return None
