"""The property library's query shapes that the model-free engines answer (sim: by
simulation, forward: by forward propagation of the finite chain), read from a property's
top-level shape (props/pctl.py): ``R{r}=? [ F "end" ]`` for the model's reward structures,
``P=? [ F "end" ]`` and ``P=? [ F "end" & v op n ]`` with v the final trust (``trust``) or
the fatigue level the robot reads (``fa``), op one of = != < <= > >=. Anything else is
UNSUPPORTED by those engines, never guessed."""

from __future__ import annotations

import operator
import re
from typing import Callable

from generator.props.pctl import Query

# reward structure -> metric (their definitions match templates/hrc.prism.j2)
REWARD_METRIC = {"time": "efficiency", "c_rate": "accuracy", "trust": "trust_mean",
                 "fatigue": "fatigue_mean", "checks": "checks", "rexec": "rexec",
                 "errors": "errors", "trust_end": "trust_end", "fatigue_end": "fatigue_end"}
LEVEL = re.compile(r"^(trust|fa)\s*(=|!=|<=|>=|<|>)\s*(\d+)$")   # one conjunct `trust>=4`
COMPARE: dict[str, Callable[[int, int], bool]] = {
    "=": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le,
    ">": operator.gt, ">=": operator.ge}


def end_query(q: Query, kind: str) -> tuple[str, ...] | None:
    """The target's conjuncts after "end" of ``<kind>=? [ F "end" & ... ]`` or of its bounded
    form ``<kind><op>b [ ... ]`` (None: any other shape)."""
    if (q.kind != kind or q.direction or q.path is None or q.path.kind != "F"
            or q.path.bound is not None):
        return None
    parts = q.target_conjuncts()
    return parts[1:] if parts and parts[0] == '"end"' else None


def level_condition(conjuncts: tuple[str, ...]) -> tuple[str, Callable[[int], bool]] | None:
    """("trust" | "fa", predicate on the value) for one conjunct ``v op n`` (None: other)."""
    m = LEVEL.match(conjuncts[0]) if len(conjuncts) == 1 else None
    if m is None:
        return None
    var, op, n = m.group(1), m.group(2), int(m.group(3))
    return var, (lambda v: COMPARE[op](v, n))

# a threshold query ``P>=b [ ... ]`` / ``R{r}<b [ ... ]`` decided on its value
COMPARE_FLOAT: dict[str, Callable[[float, float], bool]] = {
    ">=": operator.ge, ">": operator.gt, "<=": operator.le, "<": operator.lt}
