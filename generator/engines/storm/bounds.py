"""PRISM's checks of time bounds, before anything is built: ``Negative bound in G[-1,1] true``,
``Empty bound in F[1,0] true`` (PRISM's words; Storm would answer 1 and 0)."""

from __future__ import annotations

__all__ = ["bound_problem"]

import dataclasses
from collections.abc import Mapping

from generator.props.prism_lang import Node, Temporal, to_text
from generator.props.results import evaluate_constant_expression


def _nodes(n: object) -> list[object]:
    """``n`` and every node below it (queries, filters, bounds included)."""
    out, stack = [], [n]
    while stack:
        x = stack.pop()
        out.append(x)
        if dataclasses.is_dataclass(x) and not isinstance(x, type):
            for f in dataclasses.fields(x):
                v = getattr(x, f.name)
                stack.extend(v if isinstance(v, tuple) else [v])
    return out


def bound_problem(node: Node, constants: Mapping[str, object], *, discrete: bool) -> str | None:
    """PRISM's error for the first time bound it rejects (None: all are fine or not constant)."""
    for n in _nodes(node):
        if not (isinstance(n, Temporal) and n.bound is not None and n.op in ("F", "G", "U", "W", "R")):
            continue
        try:
            lo = evaluate_constant_expression(n.bound.lower, constants) if n.bound.lower is not None else None
            hi = evaluate_constant_expression(n.bound.upper, constants) if n.bound.upper is not None else None
        except (KeyError, ValueError, ZeroDivisionError):
            continue  # a bound that is not constant here: Storm reports it
        if any(isinstance(v, bool) for v in (lo, hi)):
            continue
        shift = 1 if discrete else 0
        if (lo is not None and lo < 0) or (hi is not None and (hi < 0 or (n.bound.upper_strict and hi - shift < 0))):
            return f"Negative bound in {to_text(n)}"
        if (
            lo is not None
            and hi is not None
            and (lo + (shift if n.bound.lower_strict else 0) > hi - (shift if n.bound.upper_strict else 0))
        ):
            return f"Empty bound in {to_text(n)}"
    return None
