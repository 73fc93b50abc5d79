"""What the beyond-the-paper studies share: the engine, the models, the paper sweep's
records and one DTMC point check."""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path
from typing import Any, Mapping

from generator.engines.storm import StormEngine
from generator.errors import EngineError
from generator.model.game import build_tables
from generator.model.params import Params
from generator.model.vocabulary import STRATEGIES
from generator.pipeline.records import read_records
from generator.props.files import NamedProperty
from generator.paths import ROOT
from generator.render.prism import MODELS, RenderedModel, render_model

__all__ = [
    "ACCURACY",
    "EFFICIENCY",
    "ENGINE",
    "STRATEGY_COLUMNS",
    "STRATEGY_NAMES",
    "dtmc_point",
    "exact",
    "named",
    "record_index",
    "strategy_values",
    "study_model",
]

STRATEGY_NAMES = dict(enumerate(STRATEGIES))  # x -> strategy name (model/vocabulary)
STRATEGY_COLUMNS = ((0, "nt"), (1, "sr"), (2, "istsg"))  # x and its column prefix in the gap table
EFFICIENCY = 'R{"time"}=? [ F "end" ]'
ACCURACY = 'R{"c_rate"}=? [ F "end" ]'

# Float checks: StormEngine's sound value iteration (precision 1e-10). Multi-objective:
# Storm's Pareto default precision is 1e-4 (absolute), tightened to 1e-6 for the gap study.
ENGINE = StormEngine(multi_precision=1e-6)


def exact(value: Any) -> Fraction:
    """A number as a Fraction; floats by their shortest decimal (0.1 -> 1/10)."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, float):
        return Fraction(repr(value))
    return Fraction(value)


def named(texts: Mapping[str, str]) -> list[NamedProperty]:
    """Named properties from ``{name: text}`` (line = position)."""
    return [NamedProperty(name=n, text=t, line=i + 1, named=True) for i, (n, t) in enumerate(texts.items())]


def dtmc_point(
    path: Path | str,
    constants: Mapping[str, Any],
    properties: Mapping[str, str] | None = None,
    *,
    engine: StormEngine = ENGINE,
) -> dict[str, Any]:
    """Float build + sound check of ``properties`` (name -> PCTL) at one constant binding:
    ``{name, name_lower, name_upper, states, transitions, build_seconds, check_seconds}``."""
    texts = dict(properties or {"efficiency": EFFICIENCY, "accuracy": ACCURACY})
    run = engine.check(model=Path(path), properties=named(texts), constants=dict(constants))
    out: dict[str, Any] = {"states": run.states, "transitions": run.transitions, "build_seconds": run.build_seconds}
    for r in run.results:
        if r.error or r.value is None:
            raise EngineError(f"{path}: {r.name}: {r.error or 'no value'}")
        out[r.name], out[f"{r.name}_lower"], out[f"{r.name}_upper"] = float(r.value), r.lower, r.upper
    out["check_seconds"] = sum(r.seconds for r in run.results)
    return out


def study_model(
    params: Params, robot: str, form: str, design_mix: float | None, rounds: int | None, tmp: Path
) -> tuple[Path, str, str]:
    """(path, sha256, where) of the model; models/ is used when it holds exactly this text."""
    p = params if rounds is None or rounds == params.rounds else params.replace("game.rounds", rounds)
    rendered: RenderedModel = render_model(build_tables(p, robot), form, design_mix, MODELS)
    if rendered.path.exists() and rendered.path.read_text() == rendered.text:
        return rendered.path, rendered.sha256, str(rendered.path.relative_to(ROOT))
    out = tmp / f"N{p.rounds}" / rendered.path.name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(rendered.text)
    where = (
        f"rendered with rounds={p.rounds} (temp)"
        if p.rounds != params.rounds
        else "rendered (models/ differs from a fresh render)"
    )
    return out, rendered.sha256, f"{rendered.path.name} {where}"


def record_index(results_dir: Path) -> dict[tuple[str, int, Fraction], dict[str, Any]]:
    """(model sha256, x, p) -> values of the paper sweep's records (ok records only)."""
    index: dict[tuple[str, int, Fraction], dict[str, Any]] = {}
    for rec in read_records(Path(results_dir) / "records" / "paper"):
        eff, acc = rec.result("efficiency"), rec.result("accuracy")
        if not rec.ok or rec.model is None or eff is None or acc is None or eff.error or acc.error:
            continue
        key = (rec.model.sha256, rec.point.x, exact(rec.point.p))
        index[key] = {
            "efficiency": eff.value,
            "accuracy": acc.value,
            "efficiency_lower": eff.lower,
            "efficiency_upper": eff.upper,
            "accuracy_lower": acc.lower,
            "accuracy_upper": acc.upper,
            "source": f"record {(rec.key or '')[:16]}",
        }
    return index


def strategy_values(path: Path, sha: str, x: int, p: float, index: Mapping) -> dict[str, Any]:
    """Efficiency and accuracy of strategy ``x`` at ``p``: from a record, else checked."""
    hit = index.get((sha, x, exact(p)))
    if hit is not None:
        return dict(hit)
    t0 = time.perf_counter()
    out = dtmc_point(path, {"x": x, "p": p})
    out["source"] = f"computed ({time.perf_counter() - t0:.1f} s)"
    return out
