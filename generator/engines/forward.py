"""Forward propagation: the finite model's expected values without building a state space.

The rendered DTMC of a sweep point is a chain on (task, trust, estimate, fatigue state)
with one round per three steps; model/evaluate.py propagates its distribution round by
round from the point's tables (the same tables the template renders) and accumulates every
reward of the library at once, so one pass answers all of a point's end-of-game queries.
Its numbers are those Storm computes on the rendered file, to floating-point accuracy
(tests/model/test_evaluate.py and tests/engines/test_forward.py compare them on both
fatigue representations), at a cost that grows with the chain's size per round, not with
the number of properties: a 100-round point with fatigue spells takes about a second where
Storm needs a 0.6-1.6 M-state build and about 1.5-5 s per property
(results/tables/representations.md).

Answered (kind "numeric": floating point, no guaranteed bounds; the note says so): the
shapes of :mod:`generator.engines.shapes` -- ``R{r}=? [ F "end" ]`` for the library's
reward structures, ``P=? [ F "end" ]`` and ``P=? [ F "end" & trust op n | fa op n ]`` -- and
their threshold forms (``R{"c_rate"}>=0.9 [ F "end" ]``), decided on the value with the
comparison written -- unless the value lies within THRESHOLD_GUARD of the bound, where
floating point cannot decide it. Anything else, and exact arithmetic, is UNSUPPORTED (use
storm, which decides such bounds exactly).
"""

from __future__ import annotations

__all__ = ["ForwardEngine", "NOTE", "SHAPES", "forward_properties"]

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy

from generator import __version__
from generator.engines.base import AT_BOUND, UNSUPPORTED, CheckRun, PropertyResult, error_result
from generator.engines.shapes import COMPARE_FLOAT, REWARD_METRIC, end_query, level_condition
from generator.model.evaluate import Evaluation, evaluate
from generator.model.params import TRUST_LEVELS
from generator.props.pctl import classify
from generator.tolerances import THRESHOLD_GUARD

NOTE = "forward propagation of the finite chain (floating point, no guaranteed bounds)"
SHAPES = (
    'R{r}=? [ F "end" ] of the library\'s rewards, P=? [ F "end" ] and '
    'P=? [ F "end" & trust op n | fa op n ] (or their threshold forms)'
)


def _value(ev: Evaluation, text: str) -> float | None:
    """The value of a value-query shape, or None when the shape is not answered."""
    q = classify(text)
    if end_query(q, "R") == () and q.reward in REWARD_METRIC:
        return float(ev.values[REWARD_METRIC[q.reward]])
    rest = end_query(q, "P")
    if rest == ():
        return 1.0  # every path of the finite model plays N rounds and ends
    cond = level_condition(rest) if rest else None
    if cond is None:
        return None
    var, holds = cond
    if var == "trust":
        return float(sum(pr for h, pr in zip(TRUST_LEVELS, ev.trust_end_distribution) if holds(h)))
    return float(sum(pr for n, pr in enumerate(ev.fatigue_end_distribution) if holds(n)))


def _unsupported(prop: Any, why: str) -> PropertyResult:
    return error_result(prop, f"{UNSUPPORTED}{why}")


def forward_properties(ev: Evaluation, properties: Sequence[Any], seconds: float) -> list[PropertyResult]:
    out = []
    for prop in properties:
        q = classify(prop.text)
        value = None
        if q.is_value_query:
            value = _value(ev, prop.text)
        elif q.threshold_value is not None and q.comparison in COMPARE_FLOAT:
            v = _value(ev, q.value_text() or "")
            b = q.threshold_value
            if v is not None and abs(v - b) <= THRESHOLD_GUARD * max(1.0, abs(b)):
                out.append(
                    _unsupported(
                        prop,
                        f"the value {v:.12g} lies within "
                        f"{THRESHOLD_GUARD:g} of the bound {b:g}: {AT_BOUND} "
                        f"(--engine storm "
                        f"decides it exactly)",
                    )
                )
                continue
            value = None if v is None else bool(COMPARE_FLOAT[q.comparison](v, b))
        if value is None:
            out.append(_unsupported(prop, f"the forward engine answers only {SHAPES}"))
            continue
        out.append(
            PropertyResult(
                name=prop.name,
                text=prop.text,
                value=value,
                exact=None,
                lower=None,
                upper=None,
                kind="numeric",
                error=None,
                seconds=seconds / max(1, len(properties)),
                note=NOTE,
            )
        )
    return out


@dataclass(frozen=True)
class ForwardEngine:
    """The forward evaluator behind the registry's point interface (like the simulation
    engine, it reads the point's tables and strategy, not the model file)."""

    name: str = "forward"
    uses_compact = False  # it needs no PRISM text at all
    statistical = False  # deterministic: same point, same numbers

    def available(self) -> bool:
        return True

    def unavailable_reason(self) -> str:
        return ""

    def version(self) -> str:
        return f"hrc-forward {__version__} (numpy {numpy.__version__})"

    def check_point(self, point: Any) -> CheckRun:
        # a function-local import: model.strategies is heavy (scipy.optimize) and only the
        # point's strategy table needs it
        from generator.model.strategies import strategy

        t0 = time.perf_counter()
        if point.exact:
            results = tuple(
                _unsupported(p, "forward propagation is floating point; exact arithmetic needs --engine storm")
                for p in point.properties
            )
            states = None
        else:
            table = strategy(point.tables, point.strategy, point.design_mix)
            ev = evaluate(point.tables, table, task_mix=point.task_mix)
            results = tuple(forward_properties(ev, point.properties, time.perf_counter() - t0))
            states = 2 * len(TRUST_LEVELS) * point.tables.n_est * ev.fatigue_states
        return CheckRun(
            engine=self.name,
            engine_version=self.version(),
            constants=dict(point.constants),
            states=states,
            transitions=None,
            choices=None,
            observations=None,
            build_seconds=0.0,
            results=results,
            model_type="DTMC (forward propagation)",
            notes=(f"{NOTE}; states = (task, trust, estimate, fatigue) per round; {time.perf_counter() - t0:.2f} s",),
        )
