"""The library side of ``hrc check MODEL PROPS`` (the command line is generator/cli/check.py).

A :class:`CheckRequest` is run once per *configuration*: the command line's options, or with
``test`` each line of a ``PROPS.args`` file beside the property file (see
:mod:`generator.props.args_files`). Every property is checked on its own: one that Storm or
PRISM cannot parse or answer is that property's error, and the others still run. With
``test`` every ``// RESULT`` annotation that applies to a run (PRISM's rule: the first whose
constants all match) becomes one :class:`TestOutcome` (see :mod:`generator.pipeline.outcomes`).
A run that fails as a whole in test mode (its model cannot be built at those constants)
makes its annotations UNSUPPORTED with the reason, except an invalid model (probabilities
not summing to one), which is bad input.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from generator.engines.batched import explain_on_fast_path
from generator.engines.base import CheckRun, Engine, PropertyResult, error_result
from generator.engines.crosscheck import Tolerance, cross_check
from generator.engines.registry import engines_for, with_budget  # the one engine registry
from generator.engines.storm import StormEngine, load_program, program_constants
from generator.engines.storm.validity import InvalidModel
from generator.errors import CrossCheckMismatch, EngineError, HrcError
from generator.pipeline.outcomes import FAIL, PASS, UNSUPPORTED_STATUS, TestOutcome, run_tests, skipped, summary_line
from generator.props.args_files import RunOptions, args_file_for, combine, read_args_file
from generator.props.constants import SYNTAX_HINT, parse_constant_ranges, parse_constant_spec, suggest_value
from generator.props.files import NamedProperty, PropertyFile, read_property_file, select_properties
from generator.render.normalise import normalise_model_text
from generator.tolerances import RESULT_REL_TOL

__all__ = [
    "CheckReport",
    "CheckRequest",
    "ConfigResult",
    "FAIL",
    "PASS",
    "TestOutcome",
    "UNSUPPORTED_STATUS",
    "explain_request",
    "run_request",
    "run_tests",
    "summary_line",
]


@dataclass(frozen=True)
class CheckRequest:
    model: Path
    props: Path
    const: tuple[str, ...] = ()
    engine: str = "storm"  # storm | prism | both
    exact: bool = False
    prop_names: tuple[str, ...] = ()
    test: bool = False
    tol: float = RESULT_REL_TOL
    parametric: tuple[str, ...] = ()
    use_args_file: bool = True
    budget: float | None = None  # seconds per property (None: the engines' default)
    pomdp_max_resolution: int = 16  # Storm's POMDP discretisation is refined up to this while the bounds differ


@dataclass(frozen=True)
class ConfigResult:
    options: RunOptions
    properties: tuple[NamedProperty, ...]
    runs_by_engine: dict[str, list[CheckRun]]
    outcomes: tuple[TestOutcome, ...] = ()
    mismatch: str | None = None
    error: str | None = None  # the whole configuration failed (test mode only)


@dataclass(frozen=True)
class CheckReport:
    request: CheckRequest
    property_file: PropertyFile
    configs: tuple[ConfigResult, ...]
    notes: tuple[str, ...] = field(default=())

    @property
    def outcomes(self) -> list[TestOutcome]:
        return [o for c in self.configs for o in c.outcomes]

    def skipped(self) -> list[TestOutcome]:
        props = {p.name: p for c in self.configs for p in c.properties}
        return skipped(list(props.values()), self.outcomes)

    def errored(self) -> list[tuple[str, CheckRun, PropertyResult]]:
        """(engine, run, result) of every property error that is not 'unsupported'."""
        return [
            (eng, run, r)
            for c in self.configs
            for eng, runs in c.runs_by_engine.items()
            for run in runs
            for r in run.results
            if r.error is not None and not r.unsupported
        ]

    def exit_code(self, *, strict: bool = False) -> int:
        """0 ok; 1 a FAIL, a mismatch, a property error (with --test too: an unexpected error
        is a failure), a run that failed, or (strict) an unsupported one."""
        outs = self.outcomes
        if any(o.status == FAIL for o in outs) or any(c.mismatch for c in self.configs):
            return 1
        if strict and any(o.status == UNSUPPORTED_STATUS for o in outs):
            return 1
        if (
            strict
            and not self.request.test
            and any(
                r.unsupported
                for c in self.configs
                for runs in c.runs_by_engine.values()
                for run in runs
                for r in run.results
            )
        ):
            return 1
        # an unexpected error is a failure, with --test too (an annotation that expects the
        # error has judged it: its outcome counts instead)
        judged = {(o.property, o.engine) for o in outs} if self.request.test else set()
        if any((r.name, eng) not in judged for eng, _, r in self.errored()):
            return 1
        return 1 if any(c.error for c in self.configs) else 0


def _text(path: Any) -> str:
    try:
        return Path(path).read_text()
    except (OSError, TypeError):
        return ""


def _constant_bindings(
    req: CheckRequest, spec: str, program: Any, properties: Sequence[NamedProperty]
) -> list[dict[str, Any]]:
    ranges = parse_constant_ranges(spec)  # HrcError with the syntax on bad input
    infos = program_constants(program)
    undefined_model = [c for c in infos if not c.defined]
    defined_model = {c.name for c in infos if c.defined}
    prop_consts: dict[str, str] = {}
    for p in properties:
        for d in p.undefined_constants():
            prop_consts.setdefault(d.name, d.type or "int")
    known = {c.name: c.type for c in undefined_model} | prop_consts
    decls = {d.name: d for p in properties for d in p.declarations if d.kind == "const"}
    for r in ranges:
        if r.name in defined_model:
            raise HrcError(
                f"--const {r.text}: constant {r.name} is already defined in {req.model}; only undefined constants can be set"
            )
        if r.name in decls and decls[r.name].value is not None:
            raise HrcError(
                f"--const {r.text}: constant {r.name} is already defined in {req.props}:{decls[r.name].line}; only undefined constants can be set"
            )
        if r.name not in known and r.name not in decls:
            listing = ", ".join(f"{n} ({t})" for n, t in known.items()) or "none"
            raise HrcError(f"--const {r.text}: unknown constant {r.name!r}; the undefined constants are: {listing}")
    given = {r.name for r in ranges} | set(req.parametric)
    missing = [(n, t) for n, t in known.items() if n not in given]
    if missing:
        n, t = missing[0]
        where = req.model if n in {c.name for c in undefined_model} else req.props
        others = f" (also undefined: {', '.join(m for m, _ in missing[1:])})" if len(missing) > 1 else ""
        example = suggest_value(n, t, _text(where))  # inside the range the model uses (h19)
        raise HrcError(
            f"{where}: undefined constant {n} ({t}) needs a value: --const {n}={example}{others}; {SYNTAX_HINT}"
        )
    order = [c.name for c in undefined_model if c.name not in req.parametric] + list(prop_consts)
    return parse_constant_spec(spec, order=order)


def _configurations(req: CheckRequest) -> tuple[list[RunOptions], list[str]]:
    cli = RunOptions(const=",".join(s for s in req.const if s.strip()), exact=req.exact)
    if not (req.test and req.use_args_file) or cli.const:  # --const on the command line replaces the .args runs
        return [cli], []
    from_file = combine(read_args_file(args_file_for(req.model)), read_args_file(args_file_for(req.props)))
    if not from_file:
        return [cli], []
    merged = []
    for o in from_file:
        merged.append(
            RunOptions(
                const=o.const,
                exact=o.exact or req.exact,
                model_type=o.model_type,
                props=o.props,
                unsupported=o.unsupported,
                ignored=o.ignored,
                source=o.source,
            )
        )
    files = [str(f) for f in (args_file_for(req.model), args_file_for(req.props)) if f.is_file()]
    return merged, [f"{' and '.join(files)}: {len(merged)} run(s)"]


def _model_copy(model: Path, model_type: str, tmp: Path) -> Path:
    """A copy of the model with PRISM's -dtmc/-ctmc/-mdp applied (for engines other than Storm)."""
    text = normalise_model_text(model.read_text(encoding="utf-8"), path=str(model), model_type=model_type).text
    copy = tmp / model.name
    copy.write_text(text, encoding="utf-8")
    return copy


def _unsupported_runs(
    engines: Sequence[Engine], properties: Sequence[NamedProperty], bindings: Sequence[Mapping[str, Any]], reason: str
) -> dict[str, list[CheckRun]]:
    return {
        e.name: [
            CheckRun(
                engine=e.name,
                engine_version="-",
                constants=dict(b),
                states=None,
                transitions=None,
                choices=None,
                observations=None,
                build_seconds=0.0,
                results=tuple(error_result(p, f"UNSUPPORTED: {reason}") for p in properties),
            )
            for b in bindings
        ]
        for e in engines
    }


def _run_config(req: CheckRequest, opts: RunOptions, pfile: PropertyFile, engines: Sequence[Engine]) -> ConfigResult:
    names = list(req.prop_names) + list(opts.props)
    properties = tuple(select_properties(pfile.properties, names))
    program = load_program(req.model, model_type=opts.model_type)
    bindings = _constant_bindings(req, opts.const, program, properties)
    if opts.unsupported:
        runs = _unsupported_runs(engines, properties, bindings, opts.unsupported)
        return ConfigResult(
            opts,
            properties,
            runs,
            tuple(
                run_tests(properties=properties, runs_by_engine=runs, tol=req.tol, exact=opts.exact, source=opts.source)
            ),
        )
    with tempfile.TemporaryDirectory(prefix="hrc-check-") as tmp:
        model = req.model if opts.model_type is None else _model_copy(req.model, opts.model_type, Path(tmp))
        mismatch = None
        try:
            if len(engines) > 1:
                try:
                    runs_by_engine = cross_check(
                        engines=list(engines),
                        model=model,
                        properties=properties,
                        bindings=bindings,
                        exact=opts.exact,
                        tolerance=Tolerance(rel=req.tol, abs=req.tol * 1e-3),
                    )
                except CrossCheckMismatch as exc:
                    mismatch = str(exc)
                    runs_by_engine = exc.runs  # type: ignore[attr-defined]
            else:
                e = engines[0]
                runs_by_engine = {
                    e.name: e.check_sweep(model=model, properties=properties, bindings=bindings, exact=opts.exact)
                }
        except InvalidModel:
            raise
        except EngineError as exc:
            if not req.test:
                raise
            runs = _unsupported_runs(engines, properties, bindings, f"the run failed: {exc}")
            return ConfigResult(
                opts,
                properties,
                runs,
                tuple(
                    run_tests(
                        properties=properties, runs_by_engine=runs, tol=req.tol, exact=opts.exact, source=opts.source
                    )
                ),
                error=str(exc),
            )
    outcomes = (
        run_tests(
            properties=properties, runs_by_engine=runs_by_engine, tol=req.tol, exact=opts.exact, source=opts.source
        )
        if req.test
        else []
    )
    return ConfigResult(opts, properties, runs_by_engine, tuple(outcomes), mismatch=mismatch)


def _refined(engine: Engine, resolution: int) -> Engine:
    """Storm with POMDP bound refinement up to ``resolution`` (other engines as they are)."""
    return replace(engine, pomdp_max_resolution=resolution) if isinstance(engine, StormEngine) else engine


def explain_request(req: CheckRequest) -> list[tuple[str, str]]:
    """``hrc check --explain``: per selected property, how the sweep runner's Storm fast path
    answers it on this model (compact form or full model, batched or per property) and why."""
    if not req.model.is_file():
        raise HrcError(f"{req.model}: model file not found")
    pfile = read_property_file(path=req.props)
    text = req.model.read_text()
    return [(p.name, explain_on_fast_path(p, text)) for p in select_properties(pfile.properties, list(req.prop_names))]


def run_request(req: CheckRequest) -> CheckReport:
    """Run ``hrc check``; HrcError (exit 2) only for bad input, never for one property."""
    if not req.model.is_file():
        raise HrcError(f"{req.model}: model file not found")
    pfile = read_property_file(path=req.props)
    select_properties(pfile.properties, list(req.prop_names))  # unknown names are bad input
    if req.parametric:
        if req.engine != "storm" or req.test:
            raise HrcError("--parametric: only with --engine storm and without --test")
        return _run_parametric(req, pfile)
    engines = [_refined(with_budget(e, req.budget), req.pomdp_max_resolution) for e in engines_for(req.engine)]
    configs, notes = _configurations(req)
    results = tuple(_run_config(req, o, pfile, engines) for o in configs)
    return CheckReport(request=req, property_file=pfile, configs=results, notes=tuple(pfile.notes) + tuple(notes))


def _run_parametric(req: CheckRequest, pfile: PropertyFile) -> CheckReport:
    properties = tuple(select_properties(pfile.properties, list(req.prop_names)))
    program = load_program(req.model)
    opts = RunOptions(const=",".join(s for s in req.const if s.strip()), exact=True)
    bindings = _constant_bindings(req, opts.const, program, properties)
    eng = StormEngine()
    runs = [
        eng.check_parametric(model=req.model, properties=properties, constants=b, parameters=list(req.parametric))
        for b in bindings
    ]
    return CheckReport(
        request=req,
        property_file=pfile,
        configs=(ConfigResult(opts, properties, {eng.name: runs}),),
        notes=tuple(pfile.notes),
    )
