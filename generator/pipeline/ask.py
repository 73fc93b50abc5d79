"""One question on the paper's models, no file to edit (the library side of ``hrc ask``).

The question is checked for every robot x strategy x design mix of the paper sweep (or the
ones asked for), each model file at its own design mix p, exactly as the sweep checks its
properties: on the compact model when the question translates
(:mod:`generator.engines.compact`), else on the full model. Answers are cached in
``results/cache/ask/`` under the SHA-256 of the model texts, the question, the engine
version and the constants, so asking again is instant and a changed model is recomputed.
"""

from __future__ import annotations

__all__ = ["Answer", "AskResult", "ask", "strategy_x"]

import dataclasses
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from generator import code_digest
from generator.engines.base import CheckRun, PropertyResult, format_result, result_to_json
from generator.engines.compact import check_with_compact, plan
from generator.engines.crosscheck import compare_runs
from generator.errors import SweepError
from generator.model.game import build_tables
from generator.model.params import load_params
from generator.paths import CACHE, DEFAULT_SWEEP
from generator.model.vocabulary import STRATEGIES, STRATEGY_CODE, strategy_name
from generator.pipeline.records import Point
from generator.pipeline.sweep import compact_model_for, load_sweep, model_text_for
from generator.props.files import NamedProperty
from generator.props.pctl import OPERATOR_HEADS, classify
from generator.props.prism_lang import PrismSyntaxError, parse_property, tokenize


@dataclass(frozen=True)
class Answer:
    robot: str
    strategy: str
    x: int
    design_mix: float
    p: float
    result: PropertyResult
    form: str  # "compact" or "full": where it was checked
    cached: bool
    engine: str = "storm"

    @property
    def shown(self) -> str:
        return format_result(self.result)


@dataclass(frozen=True)
class AskResult:
    question: str
    rounds: int
    answers: tuple[Answer, ...]
    seconds: float

    def to_json(self) -> dict[str, object]:
        return {
            "question": self.question,
            "rounds": self.rounds,
            "seconds": self.seconds,
            "answers": [
                {
                    "robot": a.robot,
                    "strategy": a.strategy,
                    "x": a.x,
                    "design_mix": a.design_mix,
                    "p": a.p,
                    "form": a.form,
                    "cached": a.cached,
                    "engine": a.engine,
                    **result_to_json(a.result),
                }
                for a in self.answers
            ],
        }


def strategy_x(name: str) -> int:
    """0/1/2 from a strategy name or number (SweepError naming the choices otherwise)."""
    if name in STRATEGY_CODE:
        return STRATEGY_CODE[name]
    if name.isdigit() and int(name) < len(STRATEGIES):
        return int(name)
    raise SweepError(f"strategy {name!r}: expected one of {', '.join(STRATEGIES)} (or 0, 1, 2)")


def _parses(text: str) -> bool:
    try:
        parse_property(text)
    except PrismSyntaxError:
        return False
    return True


def ask(
    question: str,
    *,
    robots: Sequence[str] = (),
    strategies: Sequence[str] = (),
    mixes: Sequence[float] = (),
    rounds: int | None = None,
    sweep_file: Path | None = None,
    cache: Path | None = None,
    engine: str = "storm",
) -> AskResult:
    """Check ``question`` at every selected point of the paper sweep's grid with ``engine``
    (storm, prism, or both: each point by both, cross-checked as a sweep does; a
    disagreement is the second engine's answer's error)."""
    t0 = time.perf_counter()
    q = classify(question)
    # PRISM's grammar reads the question; one it cannot read (Storm's LTL such as
    # `P=? [ F (a & F b) ]`) still goes to the full model if it is a P or R operator
    head = tokenize(q.text, strict=False)[0]
    if not q.is_operator and not (
        q.kind == "other" and head[0] == "ident" and head[1] in OPERATOR_HEADS and not _parses(q.text)
    ):
        raise SweepError(f"question {question!r}: expected a P or R operator, e.g. 'P=? [ F (r<10 & ah=2 & out=2) ]'")
    spec = load_sweep(sweep_file or DEFAULT_SWEEP)
    params = load_params(spec.params_file)
    for r in robots:
        if r not in params.robots:
            raise SweepError(f"robot {r!r}: expected one of {', '.join(params.robots)}")
    if rounds is not None and (rounds < 1 or isinstance(rounds, bool)):
        raise SweepError(f"--rounds {rounds}: expected a positive number of rounds")
    overrides = (("game.rounds", rounds),) if rounds is not None else ()
    if overrides:
        params = params.replace("game.rounds", rounds)
    xs = [strategy_x(s) for s in strategies] or list(spec.xs)
    prop = NamedProperty(name="question", text=q.text, line=1)
    engines = _engines(engine)
    cache_dir = (cache or CACHE) / "ask"
    answers = []
    for robot in robots or spec.robots:
        tables = build_tables(params, robot)
        for mix in mixes or spec.design_mixes:
            for x in xs:
                pt = Point(robot, float(mix), x, float(mix), overrides)
                full_path, full_text = model_text_for(spec, pt, tables)
                compact = compact_model_for(pt, tables)
                comp_path, comp_text, horizon = compact.path, compact.text, compact.horizon
                constants = {"x": x, "p": float(mix)}
                form = "compact" if plan(q.text, full_text, comp_text) is not None else "full"
                runs: dict[str, CheckRun] = {}
                for eng in engines:
                    key = hashlib.sha256(
                        json.dumps(
                            {
                                "full": hashlib.sha256(full_text.encode()).hexdigest(),
                                "compact": hashlib.sha256(comp_text.encode()).hexdigest(),
                                "question": q.text,
                                "engine": eng.version(),
                                "constants": constants,
                                "code": code_digest(),
                            },
                            sort_keys=True,
                        ).encode()
                    ).hexdigest()
                    result, cached = _cached(cache_dir / f"{key[:24]}.json"), True
                    if result is None:
                        cached = False
                        run = check_with_compact(
                            eng,
                            full_path=full_path,
                            full_text=full_text,
                            compact_path=comp_path,
                            compact_text=comp_text,
                            horizon=horizon,
                            properties=[prop],
                            constants=constants,
                        )
                        result = run.result("question")
                        if result.error is None:
                            _store(cache_dir / f"{key[:24]}.json", result)
                    runs[eng.name] = _one(eng.name, constants, result)
                    answers.append(
                        Answer(robot, strategy_name(x), x, float(mix), float(mix), result, form, cached, eng.name)
                    )
                if len(runs) > 1:
                    answers[-1] = _cross_checked(answers[-1], runs)
    return AskResult(q.text, params.rounds, tuple(answers), time.perf_counter() - t0)


def _engines(choice: str) -> list:
    # stormpy loads when a question is asked, not at hrc start-up
    from generator.engines.registry import engines_for

    return engines_for(choice)


def _one(engine: str, constants: dict, result: PropertyResult) -> CheckRun:
    return CheckRun(
        engine=engine,
        engine_version="",
        constants=dict(constants),
        states=None,
        transitions=None,
        choices=None,
        observations=None,
        build_seconds=0.0,
        results=(result,),
    )


def _cross_checked(answer: Answer, runs: dict[str, CheckRun]) -> Answer:
    """The second engine's answer, an error when it disagrees with the first."""
    outcome = compare_runs({k: [v] for k, v in runs.items()})
    if outcome.ok:
        return answer
    return dataclasses.replace(
        answer,
        result=dataclasses.replace(
            answer.result,
            value=None,
            exact=None,
            lower=None,
            upper=None,
            error=outcome.message(f"{answer.robot} {answer.strategy} p={answer.design_mix:g}"),
        ),
    )


def _cached(path: Path) -> PropertyResult | None:
    try:
        data = json.loads(path.read_text())
        return PropertyResult(**data)
    except (OSError, json.JSONDecodeError, TypeError):
        return None


def _store(path: Path, result: PropertyResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(dataclasses.asdict(result), sort_keys=True))
    os.replace(tmp, path)
