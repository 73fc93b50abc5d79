"""Parse a property of the fragment into the AST, and print an AST back as PRISM text."""

from __future__ import annotations

import re
from typing import Any

from generator.engines.compact_translate.syntax import (Atom, BinOp, Bool, Cumulative, Globally,
                                                        Instant, Label, Not, Operator, PathF,
                                                        ROUND_VAR, State, Tok, Until,
                                                        Untranslatable, _ARITH, _BOOL_STOP,
                                                        _TEMPORAL, tokenize)
from generator.props.pctl import Query, classify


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
