"""One MDP scheduler and one POMDP bound, for the studies (h12b's additive API of the Storm
engine, kept as it was when engines/storm.py became this package)."""

from __future__ import annotations

__all__ = ["POMDP_METHODS", "PomdpBound", "check_under_scheduler", "pomdp_bound"]

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult, error_result
from generator.engines.storm.plain import single_init, to_float, with_seconds
from generator.engines.storm import deadlocks
from generator.engines.storm.plan import prepare
from generator.engines.storm.program import (
    constant_values,
    instantiate,
    load_program,
    model_kind,
    property_error,
    storm_error_text,
    stormpy_module,
)
from generator.errors import EngineError
from generator.props.files import NamedProperty, storm_message_location

POMDP_METHODS = ("unfolding", "discretization")


@dataclass(frozen=True)
class PomdpBound:
    """One side of a POMDP optimum from :meth:`StormEngine.pomdp_bound`."""

    method: str  # one of POMDP_METHODS
    value: float
    bound: str  # "lower" | "upper"
    completed: bool  # the exploration finished (unfolding: then ``value`` is the optimum)
    explored_beliefs: int
    discovered_beliefs: int
    belief_mdp_states: int
    states: int
    observations: int
    build_seconds: float
    seconds: float
    setting: str  # the budget used, in words


def _float_result(prop: NamedProperty, res: Any, state: int) -> PropertyResult:
    """The float result of ``prop`` at ``state`` (sound bounds where Storm gives them)."""
    base = {"name": prop.name, "text": prop.text, "error": None, "seconds": 0.0}
    bv = res[state]
    if getattr(bv, "has_lower", False) and bv.has_upper:
        return PropertyResult(
            value=float(bv.value), exact=None, lower=float(bv.lower), upper=float(bv.upper), kind="sound-bounds", **base
        )
    return PropertyResult(value=float(res.get_value(state)), exact=None, lower=None, upper=None, kind="numeric", **base)


def _build_for(
    stormpy: Any, model: Path, constants: Mapping[str, object], properties: Sequence[NamedProperty]
) -> tuple[Any, dict[str, Any], dict[str, str], float]:
    """(model built for ``properties``, parsed formulas by name, errors by name, build seconds);
    only properties that are one Storm query are taken."""
    prog = instantiate(load_program(model), constants=constants, path=model, properties=properties)
    mtype, mconsts = model_kind(prog), constant_values(prog)
    variables = {v.name for v in prog.variables}
    parsed: dict[str, Any] = {}
    errors: dict[str, str] = {}
    for p in properties:
        prep = prepare(p, prog, constants, model_type=mtype, model_constants=mconsts, variables=variables)
        if prep.error or prep.direct is None:
            errors[p.name] = prep.error or f"{UNSUPPORTED}only a single Storm query here"
            continue
        try:
            parsed[p.name] = stormpy.parse_properties(prep.direct, prog)[0]
        except Exception as exc:
            errors[p.name] = f"parse error: {storm_message_location(str(exc), prep.direct)[1]}"
    t0 = time.perf_counter()
    try:
        built = stormpy.build_model(prog, list(parsed.values()))
    except Exception as exc:
        raise EngineError(f"{model}: building the model failed: {storm_error_text(exc)}") from None
    refused = deadlocks.refusal(built)
    if refused:  # reward values would be wrong: not given
        for name in [n for n, q in parsed.items() if q.get_raw_formula().is_reward_operator_formula]:
            errors[name] = f"{UNSUPPORTED}{refused}"
            parsed.pop(name)
    return built, parsed, errors, time.perf_counter() - t0


def check_under_scheduler(
    engine: Any,
    *,
    model: Path,
    constants: Mapping[str, object],
    optimise: NamedProperty,
    evaluate: Sequence[NamedProperty] = (),
) -> CheckRun:
    """See :meth:`StormEngine.check_under_scheduler`."""
    stormpy = stormpy_module()
    model = Path(model)
    built, parsed, errors, build_seconds = _build_for(stormpy, model, constants, [optimise, *evaluate])
    if optimise.name in errors:
        raise EngineError(f"{model}: {optimise.name}: {errors[optimise.name]}")
    if not built.is_nondeterministic_model or built.is_partially_observable:
        raise EngineError(f"{model}: {UNSUPPORTED}an optimal scheduler needs an MDP, not a {built.model_type}")
    env = engine._environment(stormpy)
    start = time.perf_counter()
    res = stormpy.model_checking(built, parsed[optimise.name], extract_scheduler=True, environment=env)
    if res is None or not res.has_scheduler:
        raise EngineError(f"{model}: {optimise.name}: Storm gives no scheduler for {optimise.text}")
    results = [with_seconds(_float_result(optimise, res, single_init(built)), time.perf_counter() - start)]
    dtmc = built.apply_scheduler(res.get_scheduler(), True)
    for prop in evaluate:
        start = time.perf_counter()
        try:
            if prop.name in errors:
                one = error_result(prop, errors[prop.name])
            else:
                r = stormpy.model_checking(dtmc, parsed[prop.name], only_initial_states=True, environment=env)
                one = replace(
                    _float_result(prop, r, single_init(dtmc)), note=f"under the optimal scheduler of {optimise.name}"
                )
        except Exception as exc:  # one failing property must not lose the others
            one = error_result(prop, property_error(exc))
        results.append(with_seconds(one, time.perf_counter() - start))
    return CheckRun(
        engine=engine.name,
        engine_version=engine.version(),
        constants=dict(constants),
        states=int(built.nr_states),
        transitions=int(built.nr_transitions),
        choices=int(built.nr_choices),
        observations=None,
        build_seconds=build_seconds,
        results=tuple(results),
        model_type=str(built.model_type).split(".")[-1],
        notes=(),
    )


def pomdp_bound(
    engine: Any, *, model: Path, constants: Mapping[str, object], prop: NamedProperty, method: str
) -> PomdpBound:
    """See :meth:`StormEngine.pomdp_bound`."""
    stormpy = stormpy_module()
    model = Path(model)
    if method not in POMDP_METHODS:
        raise EngineError(f"unknown POMDP method {method!r} (one of {', '.join(POMDP_METHODS)})")
    built, parsed_by_name, errors, build_seconds = _build_for(stormpy, model, constants, [prop])
    if errors:
        raise EngineError(f"{model}: {prop.name}: {errors[prop.name]}")
    parsed = parsed_by_name[prop.name]
    if not built.is_partially_observable:
        raise EngineError(f"{model}: not a POMDP ({built.model_type})")
    f = parsed.get_raw_formula()
    if not f.has_optimality_type:
        raise EngineError(f"{model}: {prop.name}: {UNSUPPORTED}POMDP: say min or max")
    maximise = f.optimality_type == stormpy.logic.OptimizationDirection.MAXIMIZE
    start = time.perf_counter()
    try:
        canonic = stormpy.pomdp.make_canonic(built)
        if method == "unfolding":
            r = stormpy.pomdp.verify_with_belief_unfolding(
                canonic,
                parsed,
                max_exploration_size=engine.pomdp_max_beliefs,
                max_exploration_time=engine.pomdp_max_seconds,
            )
            setting = f"unfolding, <= {engine.pomdp_max_beliefs} beliefs / {engine.pomdp_max_seconds} s"
        else:
            r = stormpy.pomdp.verify_with_belief_discretization(canonic, parsed, resolution=engine.pomdp_resolution)
            setting = f"discretisation, resolution {engine.pomdp_resolution}"
    except Exception as exc:
        raise EngineError(f"{model}: {prop.name}: {property_error(exc)}") from None
    st = r.statistics
    return PomdpBound(
        method=method,
        value=to_float(r.value),
        bound="lower" if (method == "unfolding") == maximise else "upper",
        completed=bool(r.completed_exploration),
        explored_beliefs=int(st.explored_beliefs),
        discovered_beliefs=int(st.discovered_beliefs),
        belief_mdp_states=int(st.belief_mdp_states),
        states=int(canonic.nr_states),
        observations=int(canonic.nr_observations),
        build_seconds=build_seconds,
        seconds=time.perf_counter() - start,
        setting=setting,
    )
