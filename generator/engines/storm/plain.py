"""Single Storm queries: plain (sound bounds / exact) and POMDP (belief bounds)."""

from __future__ import annotations

__all__ = ["check_plain", "check_pomdp", "check_threshold", "single_init", "to_float", "with_seconds"]

import math
from dataclasses import replace
import time
import re
from fractions import Fraction
from typing import Any

from generator.engines.base import UNSUPPORTED, PropertyResult, error_result
from generator.engines.storm import deadlocks
from generator.engines.storm.plan import Prepared
from generator.engines.storm.program import storm_error_text
from generator.errors import EngineError
from generator.tolerances import ROUNDING_GUARD, THRESHOLD_GUARD


def _is_propositional(formula: Any) -> bool:
    import stormpy.logic as L  # stormpy loads on first use (heavy; program.stormpy_module)

    if isinstance(formula, (L.AtomicLabelFormula, L.AtomicExpressionFormula, L.BooleanLiteralFormula)):
        return True
    if isinstance(formula, L.UnaryBooleanStateFormula):
        return _is_propositional(formula.subformula)
    if isinstance(formula, L.BinaryBooleanStateFormula):
        text = str(formula)
        return not re.search(r"\b(P|R|S|LRA|T)(min|max)?\s*(=|<|>)", text)
    return False


def check_pomdp(
    engine: Any, stormpy: Any, built: Any, canonic: Any, p: Prepared, prop: Any, *, exact: bool
) -> PropertyResult:
    import stormpy.logic as L  # stormpy loads on first use (heavy; program.stormpy_module)

    f = prop.get_raw_formula()
    if not (f.is_probability_operator_formula or f.is_reward_operator_formula):
        return error_result(p.prop, f"{UNSUPPORTED}POMDP: only P and R operators (Pmax/Pmin/Rmax/Rmin=? [F ...])")
    if f.has_bound:
        return error_result(
            p.prop, f"{UNSUPPORTED}POMDP: thresholds (P>=p, R<r) are not supported; use Pmax=?/Pmin=? and compare"
        )
    if not f.has_optimality_type:
        return error_result(p.prop, f"{UNSUPPORTED}POMDP: say min or max (Pmax=?, Pmin=?, Rmax=?, Rmin=?)")
    path = f.subformula
    if isinstance(path, L.BoundedUntilFormula) or path.is_bounded_until_formula:
        return error_result(p.prop, f"{UNSUPPORTED}POMDP: step/time-bounded reachability")
    if not isinstance(path, L.EventuallyFormula):
        return error_result(p.prop, f"{UNSUPPORTED}POMDP: only unbounded reachability F (got {path})")
    target = path.subformula
    if not _is_propositional(target):
        return error_result(p.prop, f"{UNSUPPORTED}POMDP: nested operators in the target {target}")
    # The target must be observable: a union of observation classes (PRISM requires the
    # same; Storm would silently refine the observations instead).
    sat = stormpy.model_checking(built, target, force_fully_observable=True)  # propositional: no relaxation
    by_obs: dict[int, set[bool]] = {}
    for s in range(built.nr_states):
        by_obs.setdefault(int(built.get_observation(s)), set()).add(bool(sat[s]))
    if any(len(v) > 1 for v in by_obs.values()):
        return error_result(
            p.prop, f"{UNSUPPORTED}POMDP: target {target} is not observable (it depends on hidden state)"
        )

    maximise = f.optimality_type == L.OptimizationDirection.MAXIMIZE
    notes: list[str] = []
    under = over = None
    try:
        r = stormpy.pomdp.verify_with_belief_unfolding(
            canonic, prop, max_exploration_size=engine.pomdp_max_beliefs, max_exploration_time=engine.pomdp_max_seconds
        )
        under = r.value
        complete = bool(r.completed_exploration)
        if not complete:
            notes.append(
                f"unfolding stopped at the budget ({engine.pomdp_max_beliefs} beliefs/{engine.pomdp_max_seconds} s)"
            )
    except Exception as exc:
        complete = False
        notes.append(f"belief unfolding failed: {storm_error_text(exc)}")
    if complete:  # the whole (finite) belief MDP was explored: its value is the optimum
        over = under
        notes.append("belief MDP explored completely: the bounds are its optimum")
    else:
        over = _discretised(engine, stormpy, canonic, prop, under, maximise, notes)
    # unfolding explores a subset of policies: a lower bound for max, an upper bound for min
    lower_raw, upper_raw = (under, over) if maximise else (over, under)
    if lower_raw is None and upper_raw is None:
        return error_result(p.prop, "; ".join(notes) or "POMDP analysis failed")
    lower = to_float(lower_raw) if lower_raw is not None else None
    upper = to_float(upper_raw) if upper_raw is not None else None
    if lower is not None and upper is not None:
        kind = "pomdp-bounds"
        exact_txt = None
        value: float | None = None
        if exact and str(lower_raw) == str(upper_raw):
            exact_txt, value = str(lower_raw), lower
        elif (
            math.isclose(lower, upper, rel_tol=engine.pomdp_coincide_rel_tol, abs_tol=ROUNDING_GUARD) or lower == upper
        ):
            value = (lower + upper) / 2 if math.isfinite(lower) else lower
    else:
        kind = "pomdp-lower" if lower is not None else "pomdp-upper"
        exact_txt, value = None, None
    return PropertyResult(
        name=p.prop.name,
        text=p.prop.text,
        value=value,
        exact=exact_txt,
        lower=lower,
        upper=upper,
        kind=kind,
        error=None,
        seconds=0.0,
        note="; ".join(notes) or None,
    )


def _discretised(
    engine: Any, stormpy: Any, canonic: Any, prop: Any, under: Any, maximise: bool, notes: list[str]
) -> Any:
    """The discretisation bound, refined (resolution doubled up to ``pomdp_max_resolution``,
    within ``pomdp_refine_seconds``) while it is farther than the coincide tolerance from the
    unfolding bound; the tightest bound found (every one is sound)."""
    best = None
    res = engine.pomdp_resolution
    top = max(res, engine.pomdp_max_resolution or res)
    start = time.perf_counter()
    while True:
        try:
            v = stormpy.pomdp.verify_with_belief_discretization(canonic, prop, resolution=res).value
        except Exception as exc:
            notes.append(f"belief discretisation (resolution {res}) failed: {storm_error_text(exc)}")
            break
        if best is None or (to_float(v) < to_float(best) if maximise else to_float(v) > to_float(best)):
            best = v
        close = under is not None and math.isclose(
            to_float(best), to_float(under), rel_tol=engine.pomdp_coincide_rel_tol, abs_tol=ROUNDING_GUARD
        )
        if close or res * 2 > top or time.perf_counter() - start > engine.pomdp_refine_seconds:
            break
        res *= 2
    if res > engine.pomdp_resolution:
        notes.append(f"discretisation refined to resolution {res}")
    return best


def with_seconds(res: PropertyResult, seconds: float) -> PropertyResult:
    return replace(res, seconds=seconds)


def to_float(v: Any) -> float:
    """Float of a Storm number; Rationals go through their exact text (float(Rational) rounds badly)."""
    if isinstance(v, (float, int)):
        return float(v)
    return float(Fraction(str(v)))


def _exact_text(v: Any) -> tuple[str, float]:
    """(fraction text, float) of an exact Storm value (Rational, or float ±inf)."""
    if isinstance(v, float):
        return ("Infinity" if v > 0 else "-Infinity") if math.isinf(v) else repr(v), v
    text = str(v)
    return text, float(Fraction(text))


def single_init(built: Any) -> int:
    inits = list(built.initial_states)
    if len(inits) != 1:
        raise EngineError(
            f"the model has {len(inits)} initial states; wrap the property in filter(...) to say which value is wanted"
        )
    return int(inits[0])


_COMPARE = {
    "LESS": lambda v, t: v < t,
    "LEQ": lambda v, t: v <= t,
    "GREATER": lambda v, t: v > t,
    "GEQ": lambda v, t: v >= t,
}


def check_threshold(stormpy: Any, prog: Any, built: Any, p: Prepared, prop: Any, *, env: Any) -> PropertyResult | None:
    """A top-level ``P⋈p``/``R⋈r`` on a float build, decided from the value and its bounds.

    Storm compares its float value with the bound, so a value *at* the bound (``Pmin=0.9``
    against ``P>0.9``) comes out either way. Here the value's sound interval decides; when the
    bound lies inside it (within THRESHOLD_GUARD), the model is rebuilt exactly and Storm decides in
    rationals, which is PRISM's meaning of the query."""
    f = prop.get_raw_formula()
    if not (f.is_probability_operator_formula or f.is_reward_operator_formula) or not f.has_bound:
        return None
    threshold = (
        float(Fraction(str(f.threshold_expr.evaluate_as_rational())))
        if hasattr(f, "threshold_expr")
        else float(f.threshold)
    )
    compare = _COMPARE[str(f.comparison_type).split(".")[-1]]
    numeric = f.clone()
    numeric.remove_bound()
    res = stormpy.model_checking(built, numeric, only_initial_states=True, environment=env)
    if res is None or res.is_qualitative():
        return None
    margin = THRESHOLD_GUARD * max(1.0, abs(threshold))
    decided: list[bool] = []
    for s in (int(x) for x in built.initial_states):
        bv = res[s]
        lo = float(bv.lower) if bv.has_lower else float(bv.value)
        hi = float(bv.upper) if bv.has_upper else float(bv.value)
        if lo - margin <= threshold <= hi + margin:
            break
        decided.append(compare(float(bv.value), threshold))
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0}
    if len(decided) == len(list(built.initial_states)):
        return PropertyResult(value=all(decided), exact=None, lower=None, upper=None, kind="numeric", **base)
    exact_model = stormpy.build_model[stormpy.Rational](prog, [prop])
    refused = deadlocks.refusal(exact_model) if prop.get_raw_formula().is_reward_operator_formula else None
    if refused:
        return error_result(
            p.prop, f"{UNSUPPORTED}the value is at the bound {threshold:g}; deciding it exactly: {refused}"
        )
    exact_res = stormpy.model_checking(exact_model, prop, only_initial_states=True)
    if exact_res is None:
        return error_result(
            p.prop,
            f"{UNSUPPORTED}the value is at the bound {threshold:g} and Storm has no exact procedure to decide it",
        )
    truth = all(bool(exact_res[int(s)]) for s in exact_model.initial_states)
    return PropertyResult(
        value=truth,
        exact=None,
        lower=None,
        upper=None,
        kind="exact",
        note=f"the value is at the bound {threshold:g}: decided in exact arithmetic",
        **base,
    )


def check_plain(stormpy: Any, built: Any, p: Prepared, prop: Any, *, env: Any, exact: bool) -> PropertyResult:
    res = stormpy.model_checking(built, prop, only_initial_states=True, environment=env)
    if res is None:
        return error_result(
            p.prop,
            f"{UNSUPPORTED}Storm has no {'exact ' if exact else ''}procedure for this property on a {built.model_type}",
        )
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0}
    if res.is_qualitative():  # Boolean: all initial states, as PRISM
        return PropertyResult(
            value=all(bool(res[int(s)]) for s in built.initial_states),
            exact=None,
            lower=None,
            upper=None,
            kind="exact" if exact else "numeric",
            **base,
        )
    init = single_init(built)
    if exact:
        text, value = _exact_text(res.get_value(init))
        return PropertyResult(value=value, exact=text, lower=value, upper=value, kind="exact", **base)
    bv = res[init]
    value = float(bv.value)
    if bv.has_lower and bv.has_upper:
        return PropertyResult(
            value=value, exact=None, lower=float(bv.lower), upper=float(bv.upper), kind="sound-bounds", **base
        )
    return PropertyResult(value=value, exact=None, lower=None, upper=None, kind="numeric", **base)
