"""Tokens and the AST of the translated fragment (state formulas, path formulas, P/R operators)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Union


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
