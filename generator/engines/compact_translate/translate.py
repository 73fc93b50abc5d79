"""The translation rules: full-model property -> compact-model property, or None (see the package docstring)."""

from __future__ import annotations

__all__ = ["Translation", "explain_property", "translate_property"]

import re
from dataclasses import dataclass, replace
from decimal import Decimal, InvalidOperation
from fractions import Fraction

from generator.engines.compact_translate.facts import ModelFacts
from generator.engines.compact_translate.fragment import (
    FALSE,
    TRUE,
    Fragment,
    boolean,
    cumulative,
    instant,
    is_bool,
    read,
    shape,
    state_parts,
    steps,
    until,
    window,
)
from generator.engines.compact_translate.fragment import Untranslatable
from generator.render.prism import INSTANT_REWARDS, ROUND_VAR
from generator.props.prism_ast import Binary, Label, Lit, Node, Query, Temporal, Unary, flip_relation, to_text


# ---------------------------------------------------------------------------- translation


@dataclass(frozen=True)
class Translation:
    text: str  # the property on the compact model
    complement: bool  # the full model's value is 1 - this value (G via F)
    rule: str  # short description for the record's note
    qualitative_unbounded: bool = False
    """A P bound of 0 or 1 on an unbounded path of the full model: there a graph analysis
    decides it (prob0/prob1), on the compact form the path is step-bounded, so an engine
    that decides such a bound by comparing the computed float (PRISM) can flip it at 1 - 1e-16
    (engines/compact.py then checks it on the full model)."""


def _not(f: Node) -> Unary:
    return Unary("!", f)


def _simplify(f: Node) -> Node:
    if isinstance(f, Unary) and shape(f) == "not":
        a = _simplify(f.arg)
        if shape(a) == "not":
            assert isinstance(a, Unary)
            return a.arg
        return boolean(not is_bool(a, True)) if is_bool(a) else _not(a)
    if isinstance(f, Binary) and shape(f) == "binop":
        a, b = _simplify(f.left), _simplify(f.right)
        if f.op == "=>":
            a, op = _simplify(_not(a)), "|"
        else:
            op = f.op
        if op == "&":
            if is_bool(a):
                return b if is_bool(a, True) else FALSE
            if is_bool(b):
                return a if is_bool(b, True) else FALSE
        if op == "|":
            if is_bool(a):
                return TRUE if is_bool(a, True) else b
            if is_bool(b):
                return TRUE if is_bool(b, True) else a
        if op == "<=>":
            if is_bool(a):
                return b if is_bool(a, True) else _simplify(_not(b))
            if is_bool(b):
                return a if is_bool(b, True) else _simplify(_not(a))
        return Binary(op, a, b)
    return f


def _rtest(op: str, c: int, r: int) -> bool:
    return {"=": r == c, "!=": r != c, "<": r < c, "<=": r <= c, ">": r > c, ">=": r >= c}[op]


class _Translator:
    def __init__(self, facts: ModelFacts, frag: Fragment):
        self.f = facts
        self.frag = frag
        self.show = frag.show
        self.N = facts.rounds
        self.K = facts.horizon

    # -- round structure
    def _at_round(self, f: Node, j: int) -> Node:
        """``f`` with every r-atom (and the label "end") decided for round j."""
        s = shape(f)
        if isinstance(f, Label):
            if f.name == "end":
                return boolean(j == self.N)
            if f.name == "init":
                return f
            raise Untranslatable(f'label "{f.name}"')
        if s == "atom":
            idents = self.frag.idents(f)
            unknown = idents - self.f.idents
            if unknown:
                raise Untranslatable(f"unknown identifier {sorted(unknown)[0]}")
            if ROUND_VAR in self.f.variables_of(idents):
                rcmp = self.frag.rcmp(f)
                if rcmp is None:
                    raise Untranslatable(f"expression {self.show(f)!r} on r is not r OP constant")
                return boolean(_rtest(*rcmp, j))
            return f
        if isinstance(f, Unary) and s == "not":
            return _not(self._at_round(f.arg, j))
        if isinstance(f, Binary) and s == "binop":
            return Binary(f.op, self._at_round(f.left, j), self._at_round(f.right, j))
        if isinstance(f, Query):
            self._check_nested(f)
            return f
        return f

    def rounds_split(self, f: Node) -> list[tuple[int, int, Node]]:
        """Maximal runs of rounds [a, b] on which ``f`` is one r-free formula (not false)."""
        runs: list[list] = []
        # the formula changes with the round only where an r-atom does: at c and c + 1 of
        # each ``r OP c`` and at the end round, so it is evaluated at those rounds only
        starts = sorted({0, self.N} | {j for c in self._r_constants(f) for j in (c, c + 1) if 0 <= j <= self.N})
        for i, j in enumerate(starts):
            g = _simplify(self._at_round(f, j))
            key = self.show(g)
            last = starts[i + 1] - 1 if i + 1 < len(starts) else self.N
            if runs and runs[-1][3] == key:
                runs[-1][1] = last
            else:
                runs.append([j, last, g, key])
        return [(a, b, g) for a, b, g, _ in runs if not is_bool(g, False)]

    def _r_constants(self, f: Node) -> set[int]:
        """The constants c of the ``r OP c`` atoms of ``f`` (outside nested operators)."""
        if isinstance(f, Unary) and shape(f) == "not":
            return self._r_constants(f.arg)
        if isinstance(f, Binary) and shape(f) == "binop":
            return self._r_constants(f.left) | self._r_constants(f.right)
        if shape(f) == "atom":
            rcmp = self.frag.rcmp(f)
            return set() if rcmp is None else {rcmp[1]}
        return set()

    def steps_of(self, a: int, b: int) -> tuple[int, int]:
        """Steps of rounds a..b, the end round clamped to step K."""
        lo = 0 if a == 0 else (self.K if a >= self.N else 1 + 3 * a)
        hi = self.K if b >= self.N else 3 + 3 * b
        return lo, hi

    # -- nested operators
    def _lookahead(self, path: Node) -> int:
        assert isinstance(path, Temporal)
        if path.op in ("U", "G"):
            hi = window(path)[1]
            if hi is None:
                raise Untranslatable("nested operator with an unbounded path formula")
            return hi + max(self._depth(s) for s in state_parts(path))
        return steps(path)

    def _depth(self, f: Node) -> int:
        """Steps ahead that the nested operators of ``f`` look (0 without any)."""
        if isinstance(f, Query):
            return self._lookahead(f.path)
        if isinstance(f, Unary) and shape(f) == "not":
            return self._depth(f.arg)
        if isinstance(f, Binary) and shape(f) == "binop":
            return max(self._depth(f.left), self._depth(f.right))
        return 0

    def _check_nested(self, op: Query) -> None:
        if op.bound is None:
            raise Untranslatable("=? inside a state formula")
        if op.kind == "R" and self._reward_kind(op.reward) != "same":
            raise Untranslatable("nested reward that differs between the forms")
        for sub in state_parts(op.path):
            if ROUND_VAR in self._vars(sub) or _mentions_end(sub):
                raise Untranslatable("nested operator on r")
            self._at_round(sub, 0)  # unknown identifiers, nested-nested checks

    def _vars(self, f: Node) -> frozenset[str]:
        s = shape(f)
        if s == "atom":
            return self.f.variables_of(self.frag.idents(f))
        if isinstance(f, Unary) and s == "not":
            return self._vars(f.arg)
        if isinstance(f, Binary) and s == "binop":
            return self._vars(f.left) | self._vars(f.right)
        if isinstance(f, Query):
            out: frozenset[str] = frozenset()
            for sub in state_parts(f.path):
                out |= self._vars(sub)
            return out
        return frozenset()

    def _window_ok(self, f: Node, hi: int) -> None:
        """``f`` is evaluated at steps <= hi: the end state and nested look-ahead allow it."""
        if hi >= self.K and "task" in self._vars(f):
            raise Untranslatable("formula on task at the end state")
        d = self._depth(f)
        if d and hi + d >= self.K:
            raise Untranslatable("nested operator looks past the end")

    # -- path formulas
    def eventually(self, left: Node, target: Node, lo: int, hi: int | None) -> tuple[Temporal, Node]:
        runs = self.rounds_split(target)
        if not runs:
            return until(TRUE, FALSE, 0, 0), FALSE
        if len(runs) > 1:
            raise Untranslatable("target holds in several round windows")
        a, b, g = runs[0]
        s_lo, s_hi = self.steps_of(a, b)
        w_lo = min(max(lo, s_lo), self.K)
        w_hi = min(s_hi, self.K if hi is None else min(hi, self.K))
        if lo > self.K and not is_bool(left, True):
            raise Untranslatable("until with a lower bound past the end")
        if w_lo > w_hi:
            return until(TRUE, FALSE, 0, 0), FALSE
        left_runs = self.rounds_split(left)
        if is_bool(left, True):
            new_left: Node = TRUE
        elif len(left_runs) == 1 and left_runs[0][:2] == (0, self.N):
            new_left = left_runs[0][2]
            self._window_ok(new_left, w_hi - 1)
        else:
            raise Untranslatable("left side of U depends on r")
        self._window_ok(g, w_hi)
        return until(new_left, g, w_lo, w_hi), g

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

    def reward(self, op: Query) -> Translation:
        assert isinstance(op.reward, str) and isinstance(op.path, Temporal)
        kind = self._reward_kind(op.reward)
        path, K = op.path, self.K
        zero = cumulative(0)
        new: Temporal
        if path.op == "C":
            k = steps(path)
            if kind == "instant":
                new, rule = (instant(K), "collected at step K-1") if k >= K else (zero, "collected at step K-1 only: 0")
            elif k <= K:
                new, rule = path, "same steps"
            elif self._zero_at_end(op.reward):
                new, rule = cumulative(K), "zero in the end state"
            else:
                raise Untranslatable("cumulative reward past the end, nonzero at the end")
        elif path.op == "I":
            k = steps(path)
            if kind == "instant":
                new, rule = (
                    (instant(K), "collected at step K-1") if k == K - 1 else (zero, "collected at step K-1 only: 0")
                )
            elif k < K:
                new, rule = path, "same step"
            elif self._zero_at_end(op.reward):
                new, rule = zero, "zero in the end state"
            elif not self._uses_task(op.reward):
                new, rule = instant(K), "end state = step K"
            else:
                raise Untranslatable("instantaneous reward at the end state on task")
        else:
            assert path.op == "U" and path.right is not None
            # the target first holds at one fixed step on every path when its first round
            # window holds in every state (``F r=50``, ``F r>=25``, ``F "end"``); later windows
            # do not matter, the reward stops at the first
            runs = self.rounds_split(path.right)
            if not runs or not is_bool(runs[0][2], True):
                raise Untranslatable(
                    "reward to a target that is not reached at one fixed step "
                    "on every path (its first round window depends on the state)"
                )
            s0 = self.steps_of(runs[0][0], runs[0][1])[0]
            if kind == "instant":
                new, rule = (instant(K), "collected at step K-1") if s0 >= K else (zero, "target before step K-1: 0")
            else:
                new, rule = cumulative(s0), f"target first holds at step {s0}"
        return Translation(self.show(replace(op, path=new)), False, rule)

    def probability(self, op: Query) -> Translation:
        path = op.path
        assert isinstance(path, Temporal) and path.right is not None
        if path.op == "G":
            eventually, _ = self.eventually(TRUE, _not(path.right), *window(path))
            bound = None if op.bound is None else _one_minus(to_text(op.bound))
            return Translation(
                self.show(replace(op, rel=flip_relation(op.rel), bound=bound, path=eventually)),
                True,
                "G as 1 - F !phi",
                _qualitative(op) and window(path)[1] is None,
            )
        assert path.left is not None
        eventually, _ = self.eventually(path.left, path.right, *window(path))
        return Translation(
            self.show(replace(op, path=eventually)), False, "step window", _qualitative(op) and window(path)[1] is None
        )


def _qualitative(op: Query) -> bool:
    """A probability bound of 0 or 1 (``P>=1``, ``P>0``, ``P<1``, ``P<=0``, ``P>1``, ...)."""
    try:
        return op.bound is not None and Decimal(to_text(op.bound)) in (0, 1)
    except InvalidOperation:
        return False


def _norm(body: str) -> str:
    return re.sub(r"\s+", "", body)


def _one_minus(bound: str) -> Lit:
    try:
        text = str(Decimal(1) - Decimal(bound))
    except InvalidOperation:
        raise Untranslatable(f"threshold {bound!r}") from None
    return Lit(Fraction(text), text)


def _mentions_end(f: Node) -> bool:
    if isinstance(f, Label):
        return f.name == "end"
    if isinstance(f, Unary) and shape(f) == "not":
        return _mentions_end(f.arg)
    if isinstance(f, Binary) and shape(f) == "binop":
        return _mentions_end(f.left) or _mentions_end(f.right)
    if isinstance(f, Query):
        return any(_mentions_end(s) for s in state_parts(f.path))
    return False


def translate_property(text: str, facts: ModelFacts) -> Translation | None:
    """The compact-form property equal to ``text`` on the full model, or None."""
    t = explain_property(text, facts)
    return t if isinstance(t, Translation) else None


_CACHE: dict[tuple[str, tuple], Translation | str] = {}


def explain_property(text: str, facts: ModelFacts) -> Translation | str:
    """The translation of ``text``, or why it has none (the fragment's reason). Memoised on
    the text and the model facts: a sweep asks the same properties of models that differ
    only in their numbers."""
    key = (text, facts.key)
    if key not in _CACHE:
        if len(_CACHE) > 10_000:
            _CACHE.clear()
        try:
            op, frag = read(text, {"N": facts.rounds})
            t = _Translator(facts, frag)
            _CACHE[key] = t.reward(op) if op.kind == "R" else t.probability(op)
        except Untranslatable as exc:
            _CACHE[key] = str(exc)
    return _CACHE[key]
