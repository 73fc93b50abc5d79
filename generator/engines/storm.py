"""stormpy 2.0.0 engine (see /work/shared/STORMPY-NOTES.md for the API this follows).

Per constant binding the model is built once with all properties (so that expression
labels such as ``(x = 2)`` exist), then every property is checked on that build; a
failing property becomes an error in its own result.

* float builds use Storm's default *sound* environment: results carry lower/upper bounds
  (kind ``sound-bounds``; ``numeric`` where Storm gives no bounds, e.g. CTMC rewards);
* ``exact=True`` builds over ``stormpy.Rational`` and reports fractions (kind ``exact``);
* ``filter(op, φ, states)`` is evaluated here (``model_checking`` ignores filters);
* POMDPs are never analysed as their fully observable MDP. ``Pmax/Pmin/Rmax/Rmin=? [F φ]``
  with an observable target runs belief unfolding *and* belief discretisation and
  reports both bounds (kind ``pomdp-bounds``); other queries are ``UNSUPPORTED: ...``.

Like PRISM, an ``R`` operator without a reward name refers to the model's first reward
structure (Storm itself rejects it as ambiguous when there are several).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path
from typing import Any

from generator.tolerances import POMDP_COINCIDE_REL, ROUNDING_GUARD, SOLVER_PRECISION
from generator.props.constants import format_binding
from generator.errors import EngineError, EngineUnavailable
from generator.props import pctl
from generator.props.files import NamedProperty, expand_property_text, storm_message_location
from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult, error_result

FILTER_OPS_SUPPORTED = ("min", "max", "sum", "avg", "count", "forall", "exists", "first", "state")
FILTER_OPS_ALL = FILTER_OPS_SUPPORTED + ("argmin", "argmax", "range", "print", "printall")
_BUILTIN_LABELS = ("init", "deadlock")


def _stormpy() -> Any:
    try:
        import stormpy
        import stormpy.logic  # noqa: F401
        import stormpy.pomdp  # noqa: F401
    except ImportError as exc:  # pragma: no cover - stormpy is a hard dependency
        raise EngineUnavailable(f"stormpy is not importable ({exc}); run `make setup`") from None
    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
    return stormpy


def storm_error_text(exc: BaseException) -> str:
    """One line from a Storm exception (C++ errors arrive as RuntimeError with the class name first)."""
    msg = getattr(exc, "message", None) or str(exc) or type(exc).__name__
    msg = msg.removeprefix("Storm: ")
    first = msg.strip().splitlines()[0] if msg.strip() else msg
    return " ".join(first.split())


def _property_error(exc: BaseException) -> str:
    """A per-property error; Storm's "not supported/implemented" become UNSUPPORTED."""
    text = storm_error_text(exc)
    if text.startswith(("NotSupportedException", "NotImplementedException")):
        return f"{UNSUPPORTED}Storm: {text.split(':', 1)[1].strip() or text}"
    return text


def _model_error(path: Path, exc: BaseException) -> EngineError:
    text = str(exc)
    m = re.search(r"Parsing error at (\d+):(\d+):\s*(.*)", text)
    if m:
        detail = " ".join(m.group(3).split()).removesuffix(", here:").removesuffix("here:").rstrip(", ")
        return EngineError(f"{path}:{m.group(1)}:{m.group(2)}: {detail} (Storm parse error)")
    if "FileIoException" in text or "Could not open file" in text:
        return EngineError(f"{path}: model file not found or not readable")
    return EngineError(f"{path}: {storm_error_text(exc)}")


# --- programs and constants ------------------------------------------------------------


@dataclass(frozen=True)
class ConstantInfo:
    name: str
    type: str  # "int" | "double" | "bool"
    defined: bool


def load_program(path: Path | str) -> Any:
    """Parse a PRISM model (PRISM compatibility mode); errors name ``file:line:column``."""
    stormpy = _stormpy()
    path = Path(path)
    if not path.is_file():
        raise EngineError(f"{path}: model file not found")
    try:
        return stormpy.parse_prism_program(str(path), prism_compatibility=True)
    except Exception as exc:  # RuntimeError from C++, StormError from the wrapper
        raise _model_error(path, exc) from None


def _type_name(storm_type: Any) -> str:
    t = str(storm_type)
    if t in ("int", "integer"):
        return "int"
    if t in ("bool", "boolean"):
        return "bool"
    return "double"


def program_constants(program: Any) -> list[ConstantInfo]:
    """The model's constants in declaration order."""
    return [ConstantInfo(name=c.name, type=_type_name(c.type), defined=bool(c.defined)) for c in program.constants]


def undefined_constants(program: Any) -> list[ConstantInfo]:
    return [c for c in program_constants(program) if not c.defined]


def _storm_constant(stormpy: Any, name: str, kind: str, value: object, path: Path) -> object:
    if kind == "bool":
        if not isinstance(value, bool):
            raise EngineError(f"{path}: constant {name} is bool; got {value!r} (use true/false)")
        return value
    if isinstance(value, bool):
        raise EngineError(f"{path}: constant {name} is {kind}; got the Boolean {value}")
    if isinstance(value, float):
        frac = Fraction(repr(value))
    else:
        try:
            frac = Fraction(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise EngineError(f"{path}: constant {name} is {kind}; got {value!r}") from None
    if kind == "int":
        if frac.denominator != 1:
            raise EngineError(f"{path}: constant {name} is int; got {value!r}")
        return int(frac)
    return stormpy.Rational(f"{frac.numerator}/{frac.denominator}")


def _property_constant_names(properties: Sequence[NamedProperty]) -> set[str]:
    names: set[str] = set()
    for p in properties:
        names |= {d.name for d in p.declarations if d.kind == "const"}
    return names


def instantiate(
    program: Any, *, constants: Mapping[str, object], path: Path, properties: Sequence[NamedProperty] = (),
    leave_open: Sequence[str] = (),
) -> Any:
    """Define the model's undefined constants; names that are neither model nor property
    constants, defined model constants and missing values are errors."""
    stormpy = _stormpy()
    infos = {c.name: c for c in program_constants(program)}
    prop_consts = _property_constant_names(properties)
    model_values: dict[str, object] = {}
    for name, value in constants.items():
        if name in infos:
            if infos[name].defined:
                raise EngineError(f"{path}: constant {name} is already defined in the model; only undefined constants can be set")
            model_values[name] = _storm_constant(stormpy, name, infos[name].type, value, path)
        elif name not in prop_consts:
            known = ", ".join(c.name for c in infos.values() if not c.defined) or "none"
            raise EngineError(f"{path}: unknown constant {name!r} (undefined constants: {known})")
    missing = [c for c in infos.values() if not c.defined and c.name not in model_values and c.name not in leave_open]
    if missing:
        names = ", ".join(f"{c.name} ({c.type})" for c in missing)
        example = ",".join(f"{c.name}={'true' if c.type == 'bool' else '1'}" for c in missing)
        raise EngineError(f"{path}: undefined constant{'s' if len(missing) > 1 else ''} {names}: give values with --const {example}")
    if not model_values:
        return program
    try:
        prog, _ = stormpy.instantiate_constants(program, model_values)
    except Exception as exc:
        raise EngineError(f"{path}: cannot set constants {format_binding(constants)}: {storm_error_text(exc)}") from None
    return prog


# --- property preparation -------------------------------------------------------------


@dataclass(frozen=True)
class _Prepared:
    prop: NamedProperty
    text: str  # the formula handed to Storm
    filter_op: str | None = None
    states_text: str | None = None
    error: str | None = None


def _default_reward(text: str, program: Any) -> str:
    names = [r.name for r in program.reward_models]
    if len(names) <= 1 or not pctl.has_unnamed_reward(text):
        return text
    return pctl.with_default_reward(text, names[0])


def _split_filter(text: str) -> tuple[str, str, str] | None | str:
    """``filter(op, φ[, states])`` → (op, φ, states); None when not a filter; a message when malformed."""
    s = text.strip()
    if not s.startswith("filter"):
        return None
    q = pctl.classify(s)
    if q.kind != "filter":
        return "UNSUPPORTED: filter(...) must be the whole property"
    args = list(q.arguments_text)
    if len(args) not in (2, 3) or not all(args):
        return "filter takes (op, property) or (op, property, states)"
    op = args[0]
    if op not in FILTER_OPS_ALL:
        return f"unknown filter operator {op!r} (PRISM knows {', '.join(FILTER_OPS_ALL)})"
    if op not in FILTER_OPS_SUPPORTED:
        return f"{UNSUPPORTED}filter operator {op!r} (supported: {', '.join(FILTER_OPS_SUPPORTED)})"
    return op, args[1], args[2] if len(args) == 3 else "true"


def _reference_problem(text: str, program: Any) -> str | None:
    """Unknown reward structure or label named in ``text`` (cheap, before building)."""
    for reward in pctl.reward_names(text):
        if not program.has_reward_model(reward):
            known = ", ".join(f'"{r.name}"' for r in program.reward_models) or "none"
            return f'unknown reward structure "{reward}" (the model has {known})'
    if pctl.has_unnamed_reward(text) and not list(program.reward_models):
        return "R operator, but the model has no reward structure"
    for name in pctl.labels(text):
        if name not in _BUILTIN_LABELS and not program.has_label(name):
            known = ", ".join(f'"{lab.name}"' for lab in program.labels) or "none"
            return f'unknown label "{name}" (the model has {known}, plus "init" and "deadlock")'
    return None


def reference_problems(program: Any, properties: Sequence[NamedProperty]) -> list[tuple[NamedProperty, str]]:
    """Properties that name a reward structure or label the model does not have."""
    out = []
    for p in properties:
        problem = _reference_problem(expand_property_text(p), program)
        if problem:
            out.append((p, problem))
    return out


def _prepare(prop: NamedProperty, program: Any, constants: Mapping[str, object]) -> _Prepared:
    missing = [d.name for d in prop.undefined_constants() if d.name not in constants]
    if missing:
        return _Prepared(prop, prop.text, error=f"undefined property constant {', '.join(missing)}: give it with --const {missing[0]}=<value>")
    text = _default_reward(expand_property_text(prop, constants=constants), program)
    problem = _reference_problem(text, program)
    if problem:
        return _Prepared(prop, text, error=problem)
    split = _split_filter(text)
    if isinstance(split, str):
        return _Prepared(prop, text, error=split)
    if split is None:
        return _Prepared(prop, text)
    op, phi, states = split
    return _Prepared(prop, phi, filter_op=op, states_text=states)


# --- the engine ---------------------------------------------------------------------------


def _is_propositional(formula: Any) -> bool:
    import stormpy.logic as L

    if isinstance(formula, (L.AtomicLabelFormula, L.AtomicExpressionFormula, L.BooleanLiteralFormula)):
        return True
    if isinstance(formula, L.UnaryBooleanStateFormula):
        return _is_propositional(formula.subformula)
    if isinstance(formula, L.BinaryBooleanStateFormula):
        text = str(formula)
        return not re.search(r"\b(P|R|S|LRA|T)(min|max)?\s*(=|<|>)", text)
    return False


@dataclass(frozen=True)
class StormEngine:
    """stormpy engine. POMDP limits are keyword fields (belief-exploration budgets)."""

    name: str = "storm"
    pomdp_max_beliefs: int = 20_000  # belief unfolding: max explored beliefs
    pomdp_max_seconds: int = 60  # belief unfolding: exploration time budget (s)
    pomdp_resolution: int = 2  # belief discretisation resolution (cost grows fast: res 4 is ~5x res 2)
    pomdp_coincide_rel_tol: float = POMDP_COINCIDE_REL  # bounds this close count as one value
    precision: float | None = SOLVER_PRECISION  # sound solver precision for float builds (None: Storm's 1e-6)
    multi_precision: float | None = None  # multi-objective (Pareto) absolute precision (None: Storm's 1e-4)

    def available(self) -> bool:
        try:
            _stormpy()
        except EngineUnavailable:
            return False
        return True

    def unavailable_reason(self) -> str:
        return "" if self.available() else "stormpy is not importable: run `make setup` (pip install stormpy==2.0.0)"

    def version(self) -> str:
        stormpy = _stormpy()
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
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        exact: bool = False,
    ) -> CheckRun:
        model = Path(model)
        return self._check_program(model=model, program=load_program(model), properties=properties,
                                   constants=constants, exact=exact)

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
        return [self._check_program(model=model, program=program, properties=properties, constants=b, exact=exact)
                for b in bindings]

    def _check_program(
        self, *, model: Path, program: Any, properties: Sequence[NamedProperty], constants: Mapping[str, object],
        exact: bool,
    ) -> CheckRun:
        stormpy = _stormpy()
        prog = instantiate(program, constants=constants, path=model, properties=properties)
        prepared = [_prepare(p, prog, constants) for p in properties]

        parsed: dict[str, Any] = {}
        states_parsed: dict[str, Any] = {}
        errors: dict[str, str] = {p.prop.name: p.error for p in prepared if p.error}
        for p in prepared:
            if p.error:
                continue
            try:
                parsed[p.prop.name] = stormpy.parse_properties(p.text, prog)[0]
                if p.states_text is not None:
                    states_parsed[p.prop.name] = stormpy.parse_properties(p.states_text, prog)[0]
            except Exception as exc:
                _, msg = storm_message_location(str(exc), p.text)
                errors[p.prop.name] = f"parse error: {msg}"
                parsed.pop(p.prop.name, None)

        t0 = time.perf_counter()
        build = stormpy.build_model[stormpy.Rational] if exact else stormpy.build_model
        to_build = list(parsed.values()) + list(states_parsed.values())
        notes: list[str] = []
        try:
            built = build(prog, to_build)
        except Exception as exc:
            # One property can spoil the joint build (e.g. a reward the builder rejects):
            # find the culprits one by one, then build with the rest.
            culprits = []
            for name, prop in list(parsed.items()):
                try:
                    build(prog, [prop] + ([states_parsed[name]] if name in states_parsed else []))
                except Exception as exc_one:
                    culprits.append(name)
                    errors[name] = _property_error(exc_one)
            for name in culprits:
                parsed.pop(name, None)
                states_parsed.pop(name, None)
            if not culprits:
                raise EngineError(f"{model}: building the model failed: {storm_error_text(exc)}") from None
            try:
                built = build(prog, list(parsed.values()) + list(states_parsed.values()))
            except Exception as exc2:
                raise EngineError(f"{model}: building the model failed: {storm_error_text(exc2)}") from None
            notes.append(f"rebuilt without {', '.join(culprits)}")
        build_seconds = time.perf_counter() - t0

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
        results: list[PropertyResult] = []
        for p in prepared:
            name = p.prop.name
            if name in errors:
                results.append(error_result(p.prop, errors[name]))
                continue
            start = time.perf_counter()
            try:
                known_bug = _known_storm_bug(stormpy, built, parsed[name])
                if known_bug:
                    res = error_result(p.prop, known_bug)
                elif is_pomdp:
                    res = self._check_pomdp(stormpy, built, canonic, p, parsed[name], exact=exact)
                elif p.filter_op is not None:
                    res = _check_filter(stormpy, built, p, parsed[name], states_parsed[name], env=env, exact=exact)
                else:
                    res = _check_plain(stormpy, built, p, parsed[name], env=env, exact=exact)
            except Exception as exc:  # one failing property must not lose the others
                res = error_result(p.prop, _property_error(exc))
            results.append(_with_seconds(res, time.perf_counter() - start))

        return CheckRun(
            engine=self.name, engine_version=self.version(), constants=dict(constants),
            states=int(built.nr_states), transitions=int(built.nr_transitions),
            choices=int(built.nr_choices) if built.is_nondeterministic_model else None,
            observations=int(built.nr_observations) if is_pomdp else None,
            build_seconds=build_seconds, results=tuple(results), model_type=model_type, notes=tuple(notes),
        )

    def check_parametric(
        self,
        *,
        model: Path,
        properties: Sequence[NamedProperty],
        constants: Mapping[str, object],
        parameters: Sequence[str],
    ) -> CheckRun:
        """Closed forms: rational functions in the open ``parameters`` (undefined double
        constants that occur only in probabilities/rewards), via a RationalFunction build."""
        stormpy = _stormpy()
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
        prepared = [_prepare(p, prog, constants) for p in properties]
        parsed: dict[str, Any] = {}
        errors: dict[str, str] = {p.prop.name: p.error for p in prepared if p.error}
        for p in prepared:
            if p.error:
                continue
            if p.filter_op is not None:
                errors[p.prop.name] = f"{UNSUPPORTED}filters in parametric checks"
                continue
            try:
                parsed[p.prop.name] = stormpy.parse_properties(p.text, prog)[0]
            except Exception as exc:
                errors[p.prop.name] = f"parse error: {storm_message_location(str(exc), p.text)[1]}"
        t0 = time.perf_counter()
        try:
            built = stormpy.build_model[stormpy.RationalFunction](prog, list(parsed.values()))
        except Exception as exc:
            raise EngineError(f"{model}: parametric build failed: {storm_error_text(exc)}") from None
        build_seconds = time.perf_counter() - t0
        if built.is_partially_observable:
            raise EngineError(f"{model}: {UNSUPPORTED}parametric POMDPs")
        inits = list(built.initial_states)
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
                    res = PropertyResult(name=name, text=p.prop.text, value=None, exact=str(fn), lower=None,
                                         upper=None, kind="parametric", error=None, seconds=0.0)
            except Exception as exc:
                res = error_result(p.prop, _property_error(exc))
            results.append(_with_seconds(res, time.perf_counter() - start))
        return CheckRun(
            engine=self.name, engine_version=self.version(), constants=dict(constants),
            states=int(built.nr_states), transitions=int(built.nr_transitions),
            choices=int(built.nr_choices) if built.is_nondeterministic_model else None, observations=None,
            build_seconds=build_seconds, results=tuple(results),
            model_type=str(built.model_type).split(".")[-1], notes=(f"parameters: {', '.join(parameters)}",),
        )

    # -- one MDP scheduler, one POMDP bound (for the studies) -------------------------------

    def _build_for(self, stormpy: Any, model: Path, constants: Mapping[str, object],
                   properties: Sequence[NamedProperty]) -> tuple[Any, dict[str, Any], dict[str, str], float]:
        """(model built for ``properties``, parsed formulas by name, errors by name, build seconds)."""
        prog = instantiate(load_program(model), constants=constants, path=model, properties=properties)
        parsed: dict[str, Any] = {}
        errors: dict[str, str] = {}
        for p in properties:
            prep = _prepare(p, prog, constants)
            if prep.error or prep.filter_op is not None:
                errors[p.name] = prep.error or f"{UNSUPPORTED}filter(...) here"
                continue
            try:
                parsed[p.name] = stormpy.parse_properties(prep.text, prog)[0]
            except Exception as exc:
                errors[p.name] = f"parse error: {storm_message_location(str(exc), prep.text)[1]}"
        t0 = time.perf_counter()
        try:
            built = stormpy.build_model(prog, list(parsed.values()))
        except Exception as exc:
            raise EngineError(f"{model}: building the model failed: {storm_error_text(exc)}") from None
        return built, parsed, errors, time.perf_counter() - t0

    def check_under_scheduler(
        self, *, model: Path, constants: Mapping[str, object], optimise: NamedProperty,
        evaluate: Sequence[NamedProperty] = (),
    ) -> CheckRun:
        """``optimise`` (a min/max query on an MDP), then each ``evaluate`` property on the DTMC
        induced by the optimal (memoryless, deterministic) scheduler Storm extracts for it.
        A problem with ``optimise`` raises EngineError; one with an ``evaluate`` property is
        an error in its own result."""
        stormpy = _stormpy()
        model = Path(model)
        built, parsed, errors, build_seconds = self._build_for(stormpy, model, constants, [optimise, *evaluate])
        if optimise.name in errors:
            raise EngineError(f"{model}: {optimise.name}: {errors[optimise.name]}")
        if not built.is_nondeterministic_model or built.is_partially_observable:
            raise EngineError(f"{model}: {UNSUPPORTED}an optimal scheduler needs an MDP, not a {built.model_type}")
        env = self._environment(stormpy)
        start = time.perf_counter()
        res = stormpy.model_checking(built, parsed[optimise.name], extract_scheduler=True, environment=env)
        if res is None or not res.has_scheduler:
            raise EngineError(f"{model}: {optimise.name}: Storm gives no scheduler for {optimise.text}")
        results = [_with_seconds(_float_result(optimise, res, _single_init(built)), time.perf_counter() - start)]
        dtmc = built.apply_scheduler(res.get_scheduler(), True)
        for prop in evaluate:
            start = time.perf_counter()
            try:
                if prop.name in errors:
                    one = error_result(prop, errors[prop.name])
                else:
                    r = stormpy.model_checking(dtmc, parsed[prop.name], only_initial_states=True, environment=env)
                    one = replace(_float_result(prop, r, _single_init(dtmc)),
                                  note=f"under the optimal scheduler of {optimise.name}")
            except Exception as exc:  # one failing property must not lose the others
                one = error_result(prop, _property_error(exc))
            results.append(_with_seconds(one, time.perf_counter() - start))
        return CheckRun(
            engine=self.name, engine_version=self.version(), constants=dict(constants),
            states=int(built.nr_states), transitions=int(built.nr_transitions), choices=int(built.nr_choices),
            observations=None, build_seconds=build_seconds, results=tuple(results),
            model_type=str(built.model_type).split(".")[-1], notes=(),
        )

    def pomdp_bound(self, *, model: Path, constants: Mapping[str, object], prop: NamedProperty,
                    method: str) -> PomdpBound:
        """One belief-based bound of an unbounded ``Pmax/Pmin/Rmax/Rmin=? [F φ]`` on a POMDP,
        with this engine's budgets: ``method="unfolding"`` (a lower bound for max, an upper
        one for min; the optimum itself when the exploration completes) or
        ``"discretization"`` (Freudenthal grid of ``pomdp_resolution``; the other side)."""
        stormpy = _stormpy()
        model = Path(model)
        if method not in POMDP_METHODS:
            raise EngineError(f"unknown POMDP method {method!r} (one of {', '.join(POMDP_METHODS)})")
        built, parsed_by_name, errors, build_seconds = self._build_for(stormpy, model, constants, [prop])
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
                    canonic, parsed, max_exploration_size=self.pomdp_max_beliefs,
                    max_exploration_time=self.pomdp_max_seconds)
                setting = f"unfolding, <= {self.pomdp_max_beliefs} beliefs / {self.pomdp_max_seconds} s"
            else:
                r = stormpy.pomdp.verify_with_belief_discretization(canonic, parsed, resolution=self.pomdp_resolution)
                setting = f"discretisation, resolution {self.pomdp_resolution}"
        except Exception as exc:
            raise EngineError(f"{model}: {prop.name}: {_property_error(exc)}") from None
        st = r.statistics
        return PomdpBound(
            method=method, value=_to_float(r.value), bound="lower" if (method == "unfolding") == maximise else "upper",
            completed=bool(r.completed_exploration), explored_beliefs=int(st.explored_beliefs),
            discovered_beliefs=int(st.discovered_beliefs), belief_mdp_states=int(st.belief_mdp_states),
            states=int(canonic.nr_states), observations=int(canonic.nr_observations),
            build_seconds=build_seconds, seconds=time.perf_counter() - start, setting=setting)

    # -- POMDPs ----------------------------------------------------------------------------

    def _check_pomdp(self, stormpy: Any, built: Any, canonic: Any, p: _Prepared, prop: Any, *, exact: bool) -> PropertyResult:
        import stormpy.logic as L

        if p.filter_op is not None:
            return error_result(p.prop, f"{UNSUPPORTED}filter(...) on a POMDP")
        f = prop.get_raw_formula()
        if not (f.is_probability_operator_formula or f.is_reward_operator_formula):
            return error_result(p.prop, f"{UNSUPPORTED}POMDP: only P and R operators (Pmax/Pmin/Rmax/Rmin=? [F ...])")
        if f.has_bound:
            return error_result(p.prop, f"{UNSUPPORTED}POMDP: thresholds (P>=p, R<r) are not supported; use Pmax=?/Pmin=? and compare")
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
            return error_result(p.prop, f"{UNSUPPORTED}POMDP: target {target} is not observable (it depends on hidden state)")

        maximise = f.optimality_type == L.OptimizationDirection.MAXIMIZE
        notes: list[str] = []
        under = over = None
        try:
            r = stormpy.pomdp.verify_with_belief_unfolding(
                canonic, prop, max_exploration_size=self.pomdp_max_beliefs, max_exploration_time=self.pomdp_max_seconds
            )
            under = r.value
            if not r.completed_exploration:
                notes.append(f"unfolding stopped at the budget ({self.pomdp_max_beliefs} beliefs/{self.pomdp_max_seconds} s)")
        except Exception as exc:
            notes.append(f"belief unfolding failed: {storm_error_text(exc)}")
        try:
            r = stormpy.pomdp.verify_with_belief_discretization(canonic, prop, resolution=self.pomdp_resolution)
            over = r.value
        except Exception as exc:
            notes.append(f"belief discretisation failed: {storm_error_text(exc)}")
        # unfolding explores a subset of policies: a lower bound for max, an upper bound for min
        lower_raw, upper_raw = (under, over) if maximise else (over, under)
        if lower_raw is None and upper_raw is None:
            return error_result(p.prop, "; ".join(notes) or "POMDP analysis failed")
        lower = _to_float(lower_raw) if lower_raw is not None else None
        upper = _to_float(upper_raw) if upper_raw is not None else None
        if lower is not None and upper is not None:
            kind = "pomdp-bounds"
            exact_txt = None
            value: float | None = None
            if exact and str(lower_raw) == str(upper_raw):
                exact_txt, value = str(lower_raw), lower
            elif math.isclose(lower, upper, rel_tol=self.pomdp_coincide_rel_tol, abs_tol=ROUNDING_GUARD) or lower == upper:
                value = (lower + upper) / 2 if math.isfinite(lower) else lower
        else:
            kind = "pomdp-lower" if lower is not None else "pomdp-upper"
            exact_txt, value = None, None
        return PropertyResult(name=p.prop.name, text=p.prop.text, value=value, exact=exact_txt, lower=lower,
                              upper=upper, kind=kind, error=None, seconds=0.0, note="; ".join(notes) or None)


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
        return PropertyResult(value=float(bv.value), exact=None, lower=float(bv.lower), upper=float(bv.upper),
                              kind="sound-bounds", **base)
    return PropertyResult(value=float(res.get_value(state)), exact=None, lower=None, upper=None, kind="numeric", **base)


def _known_storm_bug(stormpy: Any, built: Any, prop: Any) -> str | None:
    """Queries on which this Storm version is known to answer wrongly (never report those).

    Storm 2.0.0: ``R=? [I=t]`` on a CTMC returns the instantaneous reward at time 2t
    (checked against the matrix exponential in tests/test_engines.py).
    """
    import stormpy.logic as L

    if stormpy.info.storm_version() != "2.0.0" or str(built.model_type).split(".")[-1] != "CTMC":
        return None
    f = prop.get_raw_formula()
    if f.is_reward_operator_formula and isinstance(f.subformula, L.InstantaneousRewardFormula):
        return (f"{UNSUPPORTED}R[I=t] on a CTMC: Storm 2.0.0 returns the value at time 2t; "
                "use --engine prism, or P=? [ F[t,t] φ ] for state probabilities")
    return None


def _with_seconds(res: PropertyResult, seconds: float) -> PropertyResult:
    return PropertyResult(name=res.name, text=res.text, value=res.value, exact=res.exact, lower=res.lower,
                          upper=res.upper, kind=res.kind, error=res.error, seconds=seconds, note=res.note)


def _to_float(v: Any) -> float:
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


def _single_init(built: Any) -> int:
    inits = list(built.initial_states)
    if len(inits) != 1:
        raise EngineError(f"the model has {len(inits)} initial states; wrap the property in filter(...) to say which value is wanted")
    return int(inits[0])


def _check_plain(stormpy: Any, built: Any, p: _Prepared, prop: Any, *, env: Any, exact: bool) -> PropertyResult:
    init = _single_init(built)
    res = stormpy.model_checking(built, prop, only_initial_states=True, environment=env)
    if res is None:
        return error_result(p.prop, f"{UNSUPPORTED}Storm has no {'exact ' if exact else ''}procedure for this property on a {built.model_type}")
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0}
    if res.is_qualitative():
        return PropertyResult(value=bool(res[init]), exact=None, lower=None, upper=None,
                              kind="exact" if exact else "numeric", **base)
    if exact:
        text, value = _exact_text(res.get_value(init))
        return PropertyResult(value=value, exact=text, lower=value, upper=value, kind="exact", **base)
    bv = res[init]
    value = float(bv.value)
    if bv.has_lower and bv.has_upper:
        return PropertyResult(value=value, exact=None, lower=float(bv.lower), upper=float(bv.upper), kind="sound-bounds", **base)
    return PropertyResult(value=value, exact=None, lower=None, upper=None, kind="numeric", **base)


def _check_filter(
    stormpy: Any, built: Any, p: _Prepared, prop: Any, states_prop: Any, *, env: Any, exact: bool
) -> PropertyResult:
    res = stormpy.model_checking(built, prop, environment=env)
    sel = stormpy.model_checking(built, states_prop, environment=env)
    if res is None or sel is None:
        return error_result(p.prop, f"{UNSUPPORTED}Storm has no procedure for this property on a {built.model_type}")
    if not sel.is_qualitative():
        return error_result(p.prop, f"filter states {p.states_text!r} is not a Boolean state formula")
    states = [s for s in range(built.nr_states) if sel[s]]
    if not states:
        return error_result(p.prop, f"filter: no state satisfies {p.states_text}")
    op = p.filter_op
    base = {"name": p.prop.name, "text": p.prop.text, "error": None, "seconds": 0.0}
    note = None
    if op in ("first", "state"):
        if op == "state" and len(states) != 1:
            return error_result(p.prop, f"filter(state, ...): {len(states)} states satisfy {p.states_text}, not one")
        if len(states) > 1:
            note = "filter(first): Storm's lowest state index, which need not be PRISM's first state"
        states = states[:1]
    if res.is_qualitative():
        truth = [bool(res[s]) for s in states]
        kind = "exact" if exact else "numeric"
        if op in ("forall", "exists", "first", "state"):
            value = all(truth) if op == "forall" else any(truth)
            return PropertyResult(value=value, exact=None, lower=None, upper=None, kind=kind, note=note, **base)
        if op == "count":
            c = float(sum(truth))
            return PropertyResult(value=c, exact=str(int(c)), lower=c, upper=c, kind="exact" if exact else "numeric", **base)
        return error_result(p.prop, f"filter({op}, ...) needs a numerical property; {p.prop.text} is Boolean")
    if op in ("count", "forall", "exists"):
        return error_result(p.prop, f"filter({op}, ...) needs a Boolean property")
    if exact:
        fr = []
        for s in states:
            text, value = _exact_text(res.get_value(s))
            fr.append(Fraction(text) if math.isfinite(value) else value)
        agg: Any = {"min": min, "max": max, "sum": sum, "first": lambda xs: xs[0], "state": lambda xs: xs[0],
                    "avg": lambda xs: sum(xs) / len(xs)}[op](fr)
        value = float(agg)
        text = str(agg) if isinstance(agg, Fraction) else ("Infinity" if agg > 0 else "-Infinity")
        return PropertyResult(value=value, exact=text, lower=value, upper=value, kind="exact", note=note, **base)
    vals = [res[s] for s in states]
    mids = [float(v.value) for v in vals]
    has_bounds = all(v.has_lower and v.has_upper for v in vals)
    lows = [float(v.lower) for v in vals] if has_bounds else mids
    ups = [float(v.upper) for v in vals] if has_bounds else mids

    def aggregate(xs: list[float]) -> float:
        if op == "min":
            return min(xs)
        if op == "max":
            return max(xs)
        if op == "sum":
            return math.fsum(xs)
        if op == "avg":
            return math.fsum(xs) / len(xs)
        return xs[0]

    if has_bounds:
        return PropertyResult(value=aggregate(mids), exact=None, lower=aggregate(lows), upper=aggregate(ups),
                              kind="sound-bounds", note=note, **base)
    return PropertyResult(value=aggregate(mids), exact=None, lower=None, upper=None, kind="numeric", note=note, **base)
