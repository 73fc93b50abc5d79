"""Closed forms with stormpy's parametric engine (rational functions in open constants)."""

from __future__ import annotations

__all__ = ["check_parametric"]

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult, error_result
from generator.engines.storm.plain import with_seconds
from generator.engines.storm import deadlocks
from generator.engines.storm.plan import Prepared, prepare
from generator.engines.storm.program import (
    constant_values,
    instantiate,
    load_program,
    model_kind,
    program_constants,
    property_error,
    storm_error_text,
    stormpy_module,
)
from generator.errors import EngineError
from generator.props.files import NamedProperty, storm_message_location


def _prepare_parametric(p: NamedProperty, prog: Any, constants: Mapping[str, object]) -> Prepared:
    prep = prepare(
        p, prog, constants, model_type=model_kind(prog), model_constants=constant_values(prog), variables=set()
    )
    if prep.error is None and prep.direct is None:
        return Prepared(p, prep.text, error=f"{UNSUPPORTED}this property in parametric checks (only single queries)")
    return prep


def check_parametric(
    engine: Any,
    *,
    model: Path,
    properties: Sequence[NamedProperty],
    constants: Mapping[str, object],
    parameters: Sequence[str],
) -> CheckRun:
    """Closed forms: rational functions in the open ``parameters`` (undefined double
    constants that occur only in probabilities/rewards), via a RationalFunction build."""
    stormpy = stormpy_module()
    model = Path(model)
    program = load_program(model)
    infos = {c.name: c for c in program_constants(program)}
    for par in parameters:
        if par not in infos or infos[par].defined:
            raise EngineError(f"{model}: parameter {par!r} is not an undefined constant of the model")
        if infos[par].type != "double":
            raise EngineError(f"{model}: parameter {par!r} is {infos[par].type}; parameters must be double constants")
        if par in constants:
            raise EngineError(f"{model}: {par!r} is both a parameter and given a value")
    prog = instantiate(program, constants=constants, path=model, properties=properties, leave_open=parameters)
    prepared = [_prepare_parametric(p, prog, constants) for p in properties]
    parsed: dict[str, Any] = {}
    errors: dict[str, str] = {p.prop.name: p.error for p in prepared if p.error}
    for p in prepared:
        if p.error:
            continue
        try:
            parsed[p.prop.name] = stormpy.parse_properties(p.direct, prog)[0]
        except Exception as exc:
            errors[p.prop.name] = f"parse error: {storm_message_location(str(exc), p.direct or p.text)[1]}"
    t0 = time.perf_counter()
    try:
        built = stormpy.build_model[stormpy.RationalFunction](prog, list(parsed.values()))
    except Exception as exc:
        raise EngineError(f"{model}: parametric build failed: {storm_error_text(exc)}") from None
    build_seconds = time.perf_counter() - t0
    if built.is_partially_observable:
        raise EngineError(f"{model}: {UNSUPPORTED}parametric POMDPs")
    inits = list(built.initial_states)
    refused = deadlocks.refusal(built)
    if refused:  # reward values would be wrong: not given
        errors.update(
            {
                p.prop.name: f"{UNSUPPORTED}{refused}"
                for p in prepared
                if p.prop.name in parsed and parsed[p.prop.name].get_raw_formula().is_reward_operator_formula
            }
        )
    results: list[PropertyResult] = []
    for p in prepared:
        name = p.prop.name
        if name in errors:
            results.append(error_result(p.prop, errors[name]))
            continue
        start = time.perf_counter()
        try:
            res_obj = stormpy.model_checking(built, parsed[name], only_initial_states=True)
            if res_obj is None:
                res = error_result(p.prop, f"{UNSUPPORTED}Storm has no parametric procedure for this property")
            elif len(inits) != 1:
                res = error_result(p.prop, f"the model has {len(inits)} initial states; use filter(...)")
            elif res_obj.is_qualitative():
                res = error_result(p.prop, f"{UNSUPPORTED}thresholds in parametric checks (use =? and compare)")
            else:
                fn = res_obj.get_value(inits[0])
                res = PropertyResult(
                    name=name,
                    text=p.prop.text,
                    value=None,
                    exact=str(fn),
                    lower=None,
                    upper=None,
                    kind="parametric",
                    error=None,
                    seconds=0.0,
                )
        except Exception as exc:
            res = error_result(p.prop, property_error(exc))
        results.append(with_seconds(res, time.perf_counter() - start))
    return CheckRun(
        engine=engine.name,
        engine_version=engine.version(),
        constants=dict(constants),
        states=int(built.nr_states),
        transitions=int(built.nr_transitions),
        choices=int(built.nr_choices) if built.is_nondeterministic_model else None,
        observations=None,
        build_seconds=build_seconds,
        results=tuple(results),
        model_type=str(built.model_type).split(".")[-1],
        notes=(f"parameters: {', '.join(parameters)}",),
    )
