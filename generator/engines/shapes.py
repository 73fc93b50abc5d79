"""The property library's query shapes that the model-free engines answer (sim: by
simulation, forward: by forward propagation of the finite chain), read from a property's
top-level shape (props/pctl.py): ``R{r}=? [ F "end" ]`` for the model's reward structures,
``P=? [ F "end" ]`` and ``P=? [ F "end" & v op n ]`` with v the final trust (``trust``) or
the fatigue level the robot reads (``fa``), op one of = != < <= > >=. Anything else is
UNSUPPORTED by those engines, never guessed."""

from __future__ import annotations

__all__ = ["COMPARE", "COMPARE_FLOAT", "LEVEL_VARIABLES", "REWARD_METRIC", "end_query", "level_atom", "level_condition"]

import operator
from typing import Callable

from generator.props.pctl import Query
from generator.props.prism_lang import Binary, Ident, Label, Lit, Node

# reward structure -> metric (their definitions match templates/hrc.prism.j2)
REWARD_METRIC = {
    "time": "efficiency",
    "c_rate": "accuracy",
    "trust": "trust_mean",
    "fatigue": "fatigue_mean",
    "checks": "checks",
    "rexec": "rexec",
    "errors": "errors",
    "trust_end": "trust_end",
    "fatigue_end": "fatigue_end",
}
LEVEL_VARIABLES = ("trust", "fa")
COMPARE: dict[str, Callable[[int, int], bool]] = {
    "=": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


def end_query(q: Query, kind: str) -> tuple[Node, ...] | None:
    """The target's conjuncts (tree nodes) after "end" of ``<kind>=? [ F "end" & ... ]`` or
    of its bounded form ``<kind><op>b [ ... ]`` (None: any other shape)."""
    if q.kind != kind or q.direction or q.path is None or q.path.kind != "F" or q.path.bound is not None:
        return None
    parts = q.target_terms()
    return parts[1:] if parts and parts[0] == Label("end") else None


def level_atom(conjuncts: tuple[Node, ...]) -> tuple[str, str, int] | None:
    """(variable, op, n) of one conjunct ``trust op n`` / ``fa op n`` (None: anything else)."""
    c = conjuncts[0] if len(conjuncts) == 1 else None
    if not (
        isinstance(c, Binary)
        and c.op in COMPARE
        and isinstance(c.left, Ident)
        and c.left.name in LEVEL_VARIABLES
        and isinstance(c.right, Lit)
        and type(c.right.value) is int
    ):
        return None
    return c.left.name, c.op, c.right.value


def level_condition(conjuncts: tuple[Node, ...]) -> tuple[str, Callable[[int], bool]] | None:
    """("trust" | "fa", predicate on the value) for one conjunct ``v op n`` (None: other)."""
    atom = level_atom(conjuncts)
    if atom is None:
        return None
    var, op, n = atom
    return var, (lambda v: COMPARE[op](v, n))


# a threshold query ``P>=b [ ... ]`` / ``R{r}<b [ ... ]`` decided on its value
COMPARE_FLOAT: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge,
    ">": operator.gt,
    "<=": operator.le,
    "<": operator.lt,
}
