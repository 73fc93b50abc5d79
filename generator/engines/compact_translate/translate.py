"""The translation rules: full-model property -> compact-model property, or None (see the package docstring)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

from generator.engines.compact_translate.facts import ModelFacts
from generator.engines.compact_translate.parser import parse, show
from generator.engines.compact_translate.syntax import (Atom, BinOp, Bool, Cumulative, Globally,
                                                        INSTANT_REWARDS, Instant, Label, Not,
                                                        Operator, PathF, ROUND_VAR, State, Until,
                                                        Untranslatable)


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
