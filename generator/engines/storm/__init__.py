"""stormpy 2.0.0 engine (see /work/shared/STORMPY-NOTES.md for the API this follows).

Per constant binding the model is built once with all properties (so that expression
labels such as ``(x = 2)`` exist), then every property is checked on that build; a
failing property becomes an error in its own result, never the run's.

* each property is planned in PRISM's language first (plan.py): a single Storm query is
  checked *directly* (float builds: Storm's sound environment, kind ``sound-bounds``;
  ``exact=True``: fractions, kind ``exact``); everything else PRISM has and Storm lacks is
  evaluated as a tree over all states (evaluate.py, ctl.py);
* POMDPs are never analysed as their fully observable MDP (see plain.check_pomdp);
* multi-objective queries run with PRISM's precision (multi.py); CTMC ``R[I=t]`` is computed
  here by uniformisation, because Storm's sound mode gets some of them wrong (ctmc.py);
* deadlock states get PRISM's state rewards (Storm's builder writes 0 there: deadlocks.py);
* float DTMC/MDP builds are checked like PRISM: every command's probabilities sum to one
  (validity.py), otherwise the run fails naming module, command and line.

Like PRISM, an ``R`` operator without a reward name refers to the model's first reward
structure (Storm itself rejects it as ambiguous when there are several).
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, ClassVar

from generator.engines import activity
from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult, error_result, timed_out_result
from generator.engines.storm import ctmc, deadlocks, multi, qualitative, studies_api, validity
from generator.engines.storm.evaluate import EvaluationError, Evaluator
from generator.engines.storm.parametric import check_parametric
from generator.engines.storm.plain import check_plain, check_threshold, with_seconds, check_pomdp
from generator.engines.storm.plan import Prepared, prepare
from generator.engines.storm.program import (
    ConstantInfo,
    constant_values,
    instantiate,
    load_program,
    model_kind,
    program_constants,
    property_error,
    storm_error_text,
    stormpy_module,
    undefined_constants,
)
from generator.engines.storm.studies_api import POMDP_METHODS, PomdpBound
from generator.errors import EngineError, EngineUnavailable
from generator.props.files import NamedProperty, storm_message_location
from generator.tolerances import ENGINE_TIME_BUDGET, POMDP_COINCIDE_REL, SOLVER_PRECISION

__all__ = [
    "POMDP_METHODS",
    "ConstantInfo",
    "PomdpBound",
    "StormEngine",
    "instantiate",
    "load_program",
    "program_constants",
    "storm_error_text",
    "undefined_constants",
]


@dataclass(frozen=True)
class StormEngine:
    """stormpy engine. POMDP limits are keyword fields (belief-exploration budgets)."""

    name: str = "storm"
    qualitative_by_graph: ClassVar[bool] = True  # P bounds of 0 or 1 by graph analysis (qualitative.py)
    pomdp_max_beliefs: int = 20_000  # belief unfolding: max explored beliefs
    pomdp_max_seconds: int = 60  # belief unfolding: exploration time budget (s)
    pomdp_resolution: int = 2  # belief discretisation resolution (cost grows fast: res 4 is ~5x res 2)
    pomdp_max_resolution: int | None = (
        None  # hrc check: refine (double) the resolution up to this while the bounds differ
    )
    pomdp_refine_seconds: float = 60.0  # time budget of that refinement
    pomdp_coincide_rel_tol: float = POMDP_COINCIDE_REL  # bounds this close count as one value
    precision: float | None = SOLVER_PRECISION  # sound solver precision for float builds (None: Storm's 1e-6)
    multi_precision: float | None = None  # multi-objective (Pareto) absolute precision (None: multi.PRECISION)
    # seconds per property; stormpy cannot be stopped inside a call, so it is checked between
    # properties: after one that ran over it, the call's remaining properties time out
    budget: float = ENGINE_TIME_BUDGET

    def available(self) -> bool:
        try:
            stormpy_module()
        except EngineUnavailable:
            return False
        return True

    def unavailable_reason(self) -> str:
        return "" if self.available() else "stormpy is not importable: run `make setup` (pip install stormpy==2.0.0)"

    def version(self) -> str:
        stormpy = stormpy_module()
        return f"stormpy {stormpy.__version__} (Storm {stormpy.info.storm_version()})"

    def _environment(self, stormpy: Any) -> Any:
        """Storm's sound environment, with the solver precision tightened to ``precision``."""
        env = stormpy.environments.sound()
        if self.precision is not None:
            prec = stormpy.Rational(str(Fraction(repr(self.precision))))
            env.solver().native().precision = prec
            env.solver().min_max().precision = prec
        if self.multi_precision is not None:
            env.modelchecker().multi().precision = stormpy.Rational(str(Fraction(repr(self.multi_precision))))
        return env

    # -- public API ----------------------------------------------------------------------

    def check(
        self, *, model: Path, properties: Sequence[NamedProperty], constants: Mapping[str, object], exact: bool = False
    ) -> CheckRun:
        model = Path(model)
        return self._check_program(
            model=model, program=load_program(model), properties=properties, constants=constants, exact=exact
        )

    def check_sweep(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        bindings: Sequence[Mapping[str, object]],
        exact: bool = False,
    ) -> list[CheckRun]:
        """One build per binding; the model file is parsed once."""
        model = Path(model)
        program = load_program(model) if bindings else None
        return [
            self._check_program(model=model, program=program, properties=properties, constants=b, exact=exact)
            for b in bindings
        ]

    def check_parametric(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        parameters: Sequence[str],
    ) -> CheckRun:
        """Closed forms: rational functions in the open ``parameters`` (see parametric.py)."""
        return check_parametric(self, model=model, properties=properties, constants=constants, parameters=parameters)

    def check_under_scheduler(
        self,
        *,
        model: Path,
        constants: Mapping[str, object],
        optimise: NamedProperty,
        evaluate: Sequence[NamedProperty] = (),
    ) -> CheckRun:
        """``optimise`` (a min/max query on an MDP), then each ``evaluate`` property on the DTMC
        induced by the optimal (memoryless, deterministic) scheduler Storm extracts for it.
        A problem with ``optimise`` raises EngineError; one with an ``evaluate`` property is
        an error in its own result."""
        return studies_api.check_under_scheduler(
            self, model=model, constants=constants, optimise=optimise, evaluate=evaluate
        )

    def pomdp_bound(
        self, *, model: Path, constants: Mapping[str, object], prop: NamedProperty, method: str
    ) -> PomdpBound:
        """One belief-based bound of an unbounded ``Pmax/Pmin/Rmax/Rmin=? [F φ]`` on a POMDP,
        with this engine's budgets: ``method="unfolding"`` (a lower bound for max, an upper
        one for min; the optimum itself when the exploration completes) or
        ``"discretization"`` (Freudenthal grid of ``pomdp_resolution``; the other side)."""
        return studies_api.pomdp_bound(self, model=model, constants=constants, prop=prop, method=method)

    # -- one binding -----------------------------------------------------------------------

    def _parse(
        self, stormpy: Any, prog: Any, prepared: Sequence[Prepared]
    ) -> tuple[dict[str, list[Any]], dict[str, str]]:
        """Storm property objects per property (the direct query, or the tree's leaves)."""
        parsed: dict[str, list[Any]] = {}
        errors: dict[str, str] = {p.prop.name: p.error for p in prepared if p.error}
        for p in prepared:
            if p.error:
                continue
            texts = [p.direct] if p.direct is not None else list(p.leaves)
            try:
                parsed[p.prop.name] = [stormpy.parse_properties(t, prog)[0] for t in texts]
            except Exception as exc:  # Storm raises RuntimeError, its Python wrapper StormError
                bad = next((t for t in texts if not _parses(stormpy, t, prog)), texts[0] if texts else p.text)
                errors[p.prop.name] = p.syntax_error or f"parse error: {storm_message_location(str(exc), bad)[1]}"
        return parsed, errors

    def _build(self, stormpy: Any, prog: Any, props: list[Any], *, exact: bool, valuations: bool) -> Any:
        if not valuations:
            return (stormpy.build_model[stormpy.Rational] if exact else stormpy.build_model)(prog, props)
        opts = stormpy.BuilderOptions(props)
        opts.set_build_state_valuations()
        opts.set_build_choice_labels()
        return (stormpy.build_model[stormpy.Rational] if exact else stormpy.build_model)(prog, options=opts)

    def _check_program(
        self,
        *,
        model: Path,
        program: Any,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        exact: bool,
    ) -> CheckRun:
        stormpy = stormpy_module()
        prog = instantiate(program, constants=constants, path=model, properties=properties)
        mtype = model_kind(prog)
        mconsts = constant_values(prog)
        variables = [v.name for v in prog.variables]
        prepared = [
            prepare(p, prog, constants, model_type=mtype, model_constants=mconsts, variables=set(variables))
            for p in properties
        ]
        parsed, errors = self._parse(stormpy, prog, prepared)
        valuations = any(p.needs_valuations for p in prepared if p.prop.name in parsed)

        command_check = validity.check_commands(prog, model)
        t0 = time.perf_counter()
        notes: list[str] = []
        try:
            with activity.doing(self.name, model.name, "building the model"):
                built = self._build(
                    stormpy, prog, [x for xs in parsed.values() for x in xs], exact=exact, valuations=valuations
                )
        except Exception as exc:
            # One property can spoil the joint build (e.g. a reward the builder rejects):
            # find the culprits one by one, then build with the rest.
            culprits = []
            for name, props in list(parsed.items()):
                try:
                    self._build(stormpy, prog, props, exact=exact, valuations=False)
                except Exception as exc_one:
                    culprits.append(name)
                    errors[name] = property_error(exc_one)
            for name in culprits:
                parsed.pop(name, None)
            if not culprits:
                raise EngineError(f"{model}: building the model failed: {storm_error_text(exc)}") from None
            try:
                built = self._build(
                    stormpy, prog, [x for xs in parsed.values() for x in xs], exact=exact, valuations=valuations
                )
            except Exception as exc2:
                raise EngineError(f"{model}: building the model failed: {storm_error_text(exc2)}") from None
            notes.append(f"rebuilt without {', '.join(culprits)}")
        if deadlocks.needs_fix(built):  # Storm gives deadlock states zero state rewards (deadlocks.py)
            if not built.has_state_valuations():
                built = self._build(
                    stormpy, prog, [x for xs in parsed.values() for x in xs], exact=exact, valuations=True
                )
            try:
                built, n = deadlocks.fix_rewards(
                    stormpy,
                    built,
                    model.read_text(encoding="utf-8"),
                    {**mconsts, **constants},
                    _valuations(built, deadlocks.deadlock_states(built)),
                    exact=exact,
                )
                notes.append(
                    f"state rewards of {len(deadlocks.deadlock_states(built))} deadlock state(s) set as PRISM "
                    f"gives them ({n} value(s); Storm writes 0)"
                )
            except deadlocks.DeadlockRewardError as exc:
                reward_props = [p.prop.name for p in prepared if p.prop.name in parsed and "R" in p.text]
                for name in reward_props:
                    errors[name] = f"{UNSUPPORTED}state rewards in deadlock states: {exc}"
                    parsed.pop(name)
        build_seconds = time.perf_counter() - t0
        notes.extend(validity.check_built_model(built, model, command_check))

        model_type = str(built.model_type).split(".")[-1]
        is_pomdp = bool(built.is_partially_observable)
        canonic = None
        if is_pomdp and parsed:
            try:
                canonic = stormpy.pomdp.make_canonic(built)
            except Exception as exc:
                errors.update({n: f"POMDP preparation failed: {storm_error_text(exc)}" for n in parsed})
                parsed.clear()

        env = None if exact else self._environment(stormpy)
        vals = _valuations(built) if valuations else None
        results: list[PropertyResult] = []
        over: str | None = None  # the budget ran out: why (the rest is not started)
        for p in prepared:
            name = p.prop.name
            if name in errors or name not in parsed:
                results.append(error_result(p.prop, errors.get(name, "not checked")))
                continue
            if over is not None:
                results.append(timed_out_result(p.prop, self.budget, over))
                continue
            start = time.perf_counter()
            try:
                with activity.doing(self.name, model.name, f"property {name}", states=int(built.nr_states)):
                    res = self._check_one(
                        stormpy,
                        prog,
                        built,
                        canonic,
                        p,
                        parsed[name],
                        env=env,
                        exact=exact,
                        is_pomdp=is_pomdp,
                        mconsts={**mconsts, **constants},
                        vals=vals,
                        variables=variables,
                    )
            except Exception as exc:  # one failing property must not lose the others
                res = error_result(p.prop, property_error(exc))
            took = time.perf_counter() - start
            results.append(with_seconds(res, took))
            if took > self.budget:
                over = f"not started: {name} before it took {took:.1f} s (stormpy cannot stop a property once it runs)"

        return CheckRun(
            engine=self.name,
            engine_version=self.version(),
            constants=dict(constants),
            states=int(built.nr_states),
            transitions=int(built.nr_transitions),
            choices=int(built.nr_choices) if built.is_nondeterministic_model else None,
            observations=int(built.nr_observations) if is_pomdp else None,
            build_seconds=build_seconds,
            results=tuple(results),
            model_type=model_type,
            notes=tuple(notes),
            precision="exact rational arithmetic (Storm exact mode)"
            if exact
            else f"Storm sound solvers, precision {self.precision if self.precision is not None else 1e-6:g}",
        )

    def _check_one(
        self,
        stormpy: Any,
        prog: Any,
        built: Any,
        canonic: Any,
        p: Prepared,
        props: list[Any],
        *,
        env: Any,
        exact: bool,
        is_pomdp: bool,
        mconsts: Mapping[str, object],
        vals: list[dict[str, object]] | None,
        variables: list[str],
    ) -> PropertyResult:
        if p.direct is not None:
            prop = props[0]
            if prop.get_raw_formula().is_multi_objective_formula:
                return multi.check_multi(
                    stormpy, prog, built, p, prop, constants=mconsts, precision=self.multi_precision
                )
            if is_pomdp:
                return check_pomdp(self, stormpy, built, canonic, p, prop, exact=exact)
            if ctmc.is_instantaneous_reward(stormpy, built, prop):
                return ctmc.check_instantaneous(stormpy, built, p, prop, exact=exact, constants=mconsts)
            decided = qualitative.decide(stormpy, built, p, prop)  # a bound of 0 or 1: by graph
            if decided is not None:
                return decided
            if not exact:
                decided = check_threshold(stormpy, prog, built, p, prop, env=env)
                if decided is not None:
                    return decided
            return check_plain(stormpy, built, p, prop, env=env, exact=exact)
        if is_pomdp:
            return error_result(p.prop, f"{UNSUPPORTED}POMDP: only single P/R queries (Pmax/Pmin/Rmax/Rmin=? [F ...])")
        assert p.tree is not None
        ev = Evaluator(
            stormpy=stormpy,
            built=built,
            leaves=dict(zip(p.leaves, props)),
            env=env,
            exact=exact,
            constants=mconsts,
            valuations=vals,
            variable_order=variables,
        )
        try:
            value = ev.result(p.tree)
        except EvaluationError as exc:
            return error_result(p.prop, str(exc))
        return _tree_result(p, value, exact=exact)


def _parses(stormpy: Any, text: str, prog: Any) -> bool:
    try:
        stormpy.parse_properties(text, prog)
    except Exception:  # noqa: BLE001 - only used to find which text failed
        return False
    return True


def _valuations(built: Any, states: Sequence[int] | None = None) -> list[dict[str, object]]:
    """Variable values per state (all states, or only ``states``: the others are empty)."""
    sv = built.state_valuations
    if states is None:
        return [json.loads(str(sv.to_json(s))) for s in range(int(built.nr_states))]
    out: list[dict[str, object]] = [{} for _ in range(int(built.nr_states))]
    for s in states:
        out[s] = json.loads(str(sv.to_json(s)))
    return out


def _tree_result(p: Prepared, value: Any, *, exact: bool) -> PropertyResult:
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0}
    if isinstance(value, bool):
        return PropertyResult(
            value=value, exact=None, lower=None, upper=None, kind="exact" if exact else "numeric", **base
        )
    if isinstance(value, Fraction):
        return PropertyResult(
            value=float(value), exact=str(value), lower=float(value), upper=float(value), kind="exact", **base
        )
    f = float(value)
    return PropertyResult(value=f, exact=None, lower=None, upper=None, kind="numeric", **base)
