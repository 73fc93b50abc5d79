"""Multi-objective queries ``multi(...)`` with PRISM's answers.

Storm's Pareto (PCAA) method stops at an absolute precision of 1e-4 by default, which gives
2.99996 for PRISM's 3.0 and can turn an achievable boundary case into ``false``. Here:

* numerical queries (``multi(Pmax=? [..], P>=p [..])``) run with ``PRECISION`` (1e-9, absolute;
  an engine's ``multi_precision`` replaces it);
* with two or more numerical objectives the answer is a Pareto curve (kind ``pareto``): the
  non-dominated vertices of Storm's under-approximation, as PRISM prints its "real points";
* Boolean achievability queries (every objective has a bound) are decided from the numerical
  optimum of the first objective under the other constraints: achievable iff that optimum
  meets the first bound. When the optimum is within ``PRECISION``·10 of the bound, Storm
  cannot decide it exactly and the answer is UNSUPPORTED with that reason (never a guess).
  Constraints that cannot be met at all make Storm's optimum infinite or the query fail:
  then the answer is ``false``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from fractions import Fraction
from typing import Any

from generator.engines.base import UNSUPPORTED, PropertyResult, error_result
from generator.engines.storm.plan import Prepared
from generator.props.prism_lang import Func, Query, parse_property, strip_parens, to_text
from generator.props.results import evaluate_constant_expression
from generator.tolerances import MULTI_PRECISION, PARETO_SAME

PRECISION = Fraction(repr(MULTI_PRECISION))


def _environment(stormpy: Any, precision: Fraction) -> Any:
    env = stormpy.Environment()
    env.modelchecker().multi().precision = stormpy.Rational(f"{precision.numerator}/{precision.denominator}")
    return env


def _value(res: Any, init: int) -> float:
    v = res.get_value(init)
    return float(Fraction(str(v))) if not isinstance(v, (float, int)) else float(v)


def pareto_front(vertices: list[tuple[float, ...]], maximise: list[bool]) -> tuple[tuple[float, ...], ...]:
    """The non-dominated vertices (each objective in its direction), duplicates (within
    PARETO_SAME) dropped, sorted: PRISM's "real points" of a Pareto curve."""

    def better_eq(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
        return all((x >= y - PARETO_SAME) if up else (x <= y + PARETO_SAME) for x, y, up in zip(a, b, maximise))

    front: list[tuple[float, ...]] = []
    for v in vertices:
        if any(better_eq(w, v) and any(abs(x - y) > PARETO_SAME for x, y in zip(w, v)) for w in vertices):
            continue  # strictly dominated
        if not any(all(abs(x - y) <= PARETO_SAME for x, y in zip(w, v)) for w in front):
            front.append(v)
    return tuple(sorted(front))


def check_multi(
    stormpy: Any,
    prog: Any,
    built: Any,
    p: Prepared,
    prop: Any,
    *,
    constants: Mapping[str, object],
    precision: float | None = None,
) -> PropertyResult:
    if not built.is_nondeterministic_model:
        return error_result(p.prop, f"{UNSUPPORTED}multi(...) on a {built.model_type} (Storm: MDPs and MAs only)")
    inits = [int(s) for s in built.initial_states]
    if len(inits) != 1:
        return error_result(p.prop, f"{UNSUPPORTED}multi(...) with {len(inits)} initial states")
    prec = PRECISION if precision is None else Fraction(repr(precision))
    env = _environment(stormpy, prec)
    base = {
        "name": p.prop.name,
        "text": p.prop.text,
        "error": None,
        "seconds": 0.0,
        "note": f"multi-objective (Storm PCAA, precision {float(prec):g})",
    }
    tree = strip_parens(parse_property(p.direct or p.text))
    assert isinstance(tree, Func) and tree.name == "multi"
    objectives = [strip_parens(a) for a in tree.args]
    numerical = [o for o in objectives if isinstance(o, Query) and o.bound is None]
    if numerical:
        res = stormpy.model_checking(built, prop, environment=env)
        if res is None:
            return error_result(p.prop, f"{UNSUPPORTED}Storm has no multi-objective procedure for this query")
        if res.is_pareto_curve_check_result():
            maximise = [isinstance(o, Query) and o.rel.startswith("max") for o in objectives]
            points = pareto_front(
                [tuple(float(x) for x in v) for v in res.get_under_approximation().vertices], maximise
            )
            return PropertyResult(
                value=None,
                exact=None,
                lower=None,
                upper=None,
                kind="pareto",
                points=points,
                **{
                    **base,
                    "note": f"Pareto curve: vertices of Storm's under-approximation (precision {float(prec):g})",
                },
            )
        if res.is_qualitative():
            return PropertyResult(value=bool(res[inits[0]]), exact=None, lower=None, upper=None, kind="numeric", **base)
        return PropertyResult(value=_value(res, inits[0]), exact=None, lower=None, upper=None, kind="numeric", **base)
    first = objectives[0]
    if not isinstance(first, Query) or first.bound is None:
        return error_result(p.prop, f"{UNSUPPORTED}multi(...) objective {to_text(first)}")
    maximise = first.rel in (">", ">=")
    optimise = replace(first, rel="max=?" if maximise else "min=?", bound=None)
    text = to_text(Func("multi", (optimise, *objectives[1:])))
    threshold = float(evaluate_constant_expression(first.bound, constants))  # type: ignore[arg-type]
    try:
        numeric_prop = stormpy.parse_properties(text, prog)[0]
        res = stormpy.model_checking(built, numeric_prop, environment=env)
    except Exception as exc:  # noqa: BLE001 - Storm reports infeasible constraints as errors
        message = str(exc)
        if "infeasible" in message.lower() or "not achievable" in message.lower():
            return PropertyResult(value=False, exact=None, lower=None, upper=None, kind="numeric", **base)
        raise
    if res is None:
        return error_result(p.prop, f"{UNSUPPORTED}Storm has no multi-objective procedure for {text}")
    if res.is_qualitative():  # Storm answered the constraints' infeasibility directly
        return PropertyResult(value=bool(res[inits[0]]), exact=None, lower=None, upper=None, kind="numeric", **base)
    best = _value(res, inits[0])
    if math.isinf(best) and ((best < 0) == maximise):
        return PropertyResult(value=False, exact=None, lower=None, upper=None, kind="numeric", **base)
    margin = float(prec) * 10 * max(1.0, abs(threshold))
    if abs(best - threshold) <= margin:
        return error_result(
            p.prop,
            f"{UNSUPPORTED}achievability is undecidable at Storm's precision: the optimum of "
            f"{to_text(first.path)} is {best:.12g}, within {margin:g} of the bound {threshold:g}",
        )
    strict = first.rel in (">", "<")
    ok = (
        (best > threshold if strict else best >= threshold)
        if maximise
        else (best < threshold if strict else best <= threshold)
    )
    return PropertyResult(value=ok, exact=None, lower=None, upper=None, kind="numeric", **base)
