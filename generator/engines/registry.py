"""The one engine registry: engine names, the engines behind them, and how a sweep point is
checked by each.

* :func:`get_engine` -- ``"storm"`` / ``"prism"`` with default settings (any model file);
* :func:`engines_for` -- the engines of a ``--engine`` choice (``both``: storm and prism,
  cross-checked), each available here, else :class:`EngineUnavailable` saying why
  (``hrc check``);
* :func:`point_checkers` -- the same choice for a sweep point (:class:`PointModel`): storm
  checks the compact form where a property translates exactly (the fast path,
  :mod:`generator.engines.compact`), every query of the batched fragment of a model in one
  pass on Storm's build (:mod:`generator.engines.batched`; ``reference``: batched values
  checked again by Storm's per-property engine), and so does prism (the same model files and
  properties as storm, so that ``both`` compares the engines; the translation itself is
  tested against the full model in tests/engines/test_compact.py), sim simulates the game,
  forward propagates the finite chain's distribution (the library's end-of-game shapes,
  all of a point's in one pass). The sweep only calls ``check_point``; it never
  dispatches on an engine's name.
"""

from __future__ import annotations

__all__ = [
    "CHOICES",
    "CompactForm",
    "ENGINES",
    "FastPathChecker",
    "FullModelChecker",
    "PointChecker",
    "PointModel",
    "REFERENCE_MODES",
    "engines_for",
    "get_engine",
    "point_checkers",
    "with_budget",
]

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Protocol, Sequence

from generator.engines.base import CheckRun, Engine
from generator.engines.batched import BatchedStormEngine
from generator.engines.batched.engine import REFERENCE_SAMPLE
from generator.engines.compact import check_with_compact
from generator.engines.forward import ForwardEngine
from generator.engines.prism import PrismEngine
from generator.engines.prism.batch import PrefetchedPrismEngine
from generator.engines.sim import SimulationEngine
from generator.engines.storm import StormEngine
from generator.errors import EngineUnavailable, UnknownEngine
from generator.model.game import GameTables
from generator.props.files import NamedProperty

ENGINES: dict[str, Callable[[], Engine]] = {"storm": StormEngine, "prism": PrismEngine}
"""Engines that check any PRISM model file."""

CHOICES: dict[str, tuple[str, ...]] = {
    "storm": ("storm",),  # stormpy: exact numerics or sound bounds (default)
    "prism": ("prism",),  # the PRISM CLI
    "both": ("storm", "prism"),  # both, cross-checked
    "sim": ("sim",),  # statistical estimates (sweeps only)
    "forward": ("forward",),  # forward propagation of the finite chain (sweeps only)
}
"""``--engine`` / ``[sweep] engine`` values and the engines each runs, first = primary."""


@dataclass(frozen=True)
class CompactForm:
    """A point's DTMC without the round counter (:mod:`generator.engines.compact`)."""

    path: Path
    text: str
    horizon: int  # steps until "end"


@dataclass(frozen=True)
class PointModel:
    """Everything an engine may need to check one sweep point."""

    model: Path  # the full DTMC
    model_text: str
    properties: tuple[NamedProperty, ...]
    constants: Mapping[str, Any]  # x, p
    exact: bool
    tables: GameTables  # the point's game (the simulator needs no model)
    strategy: str  # strategy model name
    design_mix: float
    task_mix: float
    compact: CompactForm | None = None  # rendered when a checker uses_compact
    sim_paths: int = 10000
    sim_seed: int = 1
    budget: float | None = None  # seconds per property (None: the engine's default)


class PointChecker(Protocol):
    name: str
    uses_compact: bool  # the sweep renders the compact form for it
    statistical: bool  # its answers depend on the sweep's paths and seed (record key)

    def available(self) -> bool: ...

    def unavailable_reason(self) -> str: ...

    def version(self) -> str: ...

    def check_point(self, point: PointModel) -> CheckRun: ...


@dataclass(frozen=True)
class _OnEngine:
    """A point checker that is one engine: its name, availability and version are the engine's."""

    engine: Engine

    @property
    def name(self) -> str:
        return self.engine.name

    def available(self) -> bool:
        return self.engine.available()

    def unavailable_reason(self) -> str:
        return self.engine.unavailable_reason()

    def version(self) -> str:
        return self.engine.version()


@dataclass(frozen=True)
class FastPathChecker(_OnEngine):
    """An engine on the compact form where a property translates exactly, on the full model
    otherwise (same numbers, far fewer states)."""

    uses_compact = True
    statistical = False

    def check_point(self, point: PointModel) -> CheckRun:
        engine = with_budget(self.engine, point.budget)
        if point.compact is None:
            return engine.check(
                model=point.model, properties=point.properties, constants=point.constants, exact=point.exact
            )
        return check_with_compact(
            engine,
            full_path=point.model,
            full_text=point.model_text,
            compact_path=point.compact.path,
            horizon=point.compact.horizon,
            properties=point.properties,
            constants=point.constants,
            exact=point.exact,
        )


@dataclass(frozen=True)
class FullModelChecker(_OnEngine):
    """An engine on the full model: an independent check of the fast path."""

    uses_compact = False
    statistical = False

    def check_point(self, point: PointModel) -> CheckRun:
        return with_budget(self.engine, point.budget).check(
            model=point.model, properties=point.properties, constants=point.constants, exact=point.exact
        )


def with_budget(engine: Engine, budget: float | None) -> Engine:
    """The engine with the point's time budget (storm and prism have a ``budget`` field; the
    batched engine passes it to the Storm engine it checks per property with)."""
    if budget is None:
        return engine
    if hasattr(engine, "budget"):
        return dataclasses.replace(engine, budget=budget)  # type: ignore[type-var]
    inner = getattr(engine, "storm", None)
    if inner is not None and hasattr(inner, "budget"):
        return dataclasses.replace(engine, storm=dataclasses.replace(inner, budget=budget))  # type: ignore[type-var]
    return engine


_POINT_CHECKERS: dict[str, Callable[[], PointChecker]] = {
    "storm": lambda: FastPathChecker(BatchedStormEngine()),
    # PrismEngine that first reads the runs verify asked PRISM for ahead, one call per model
    # file (engines/prism/batch.py); the same engine otherwise
    "prism": lambda: FastPathChecker(PrefetchedPrismEngine()),
    "sim": SimulationEngine,
    "forward": ForwardEngine,
}


def _names(choice: str) -> tuple[str, ...]:
    if choice not in CHOICES:
        raise UnknownEngine(f"unknown engine {choice!r}; expected one of {', '.join(CHOICES)}")
    return CHOICES[choice]


def get_engine(name: str) -> Engine:
    """``"storm"`` or ``"prism"`` with default settings."""
    if name not in ENGINES:
        raise UnknownEngine(f"unknown engine {name!r} ({', '.join(ENGINES)})")
    return ENGINES[name]()


def _available(engines: Sequence[Engine | PointChecker], choice: str) -> None:
    for e in engines:
        if not e.available():
            raise EngineUnavailable(f"--engine {choice}: {e.unavailable_reason()}")


def engines_for(choice: str) -> list[Engine]:
    """The model-file engines of ``choice`` (storm, prism, both), each available here."""
    names = _names(choice)
    if any(n not in ENGINES for n in names):
        raise UnknownEngine(
            f"--engine {choice}: checks a sweep point's game, not a model file; "
            f"expected one of {', '.join(ENGINES)} or both"
        )
    engines = [get_engine(n) for n in names]
    _available(engines, choice)
    return engines


REFERENCE_MODES: dict[str, int] = {"none": 0, "sample": REFERENCE_SAMPLE, "all": 1}
"""``reference`` (``[sweep] reference``, ``--reference``): which batched values Storm's
per-property engine checks again on the same model -- none, 1 in REFERENCE_SAMPLE of each
point's (rotating over the points; ``hrc verify``'s default), or all of them."""


def point_checkers(choice: str, reference: str = "none") -> list[PointChecker]:
    """The checkers of a sweep's ``engine`` choice, first = primary, each available here;
    ``reference`` (REFERENCE_MODES): Storm per property again on the batched values."""
    names = _names(choice)
    if reference not in REFERENCE_MODES:
        raise UnknownEngine(f"reference {reference!r}: expected one of {', '.join(REFERENCE_MODES)}")
    checkers = [_POINT_CHECKERS[n]() for n in names]
    if names[0] == "storm" and REFERENCE_MODES[reference]:
        checkers[0] = FastPathChecker(BatchedStormEngine(reference=REFERENCE_MODES[reference]))
    _available(checkers, choice)
    return checkers
