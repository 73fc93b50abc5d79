"""Statistical checking: the paper's queries estimated by seeded simulation of the game
(generator/simulate.py), for configurations too large to build (long horizons, fine
estimator grids: the simulator needs no state space at all).

Results have kind "estimate": value = the sample mean, lower/upper = its confidence
interval (normal approximation, default 95 %), note = paths, seed and confidence. Only the
queries of the property library's shapes are understood -- `R{r}=? [ F "end" ]` for the
model's reward structures and `P=? [ F "end" & trust=n ]` / `& fa=n` -- anything else is
UNSUPPORTED, never guessed.
"""

from __future__ import annotations

__all__ = ["SimulationEngine", "simulate_properties"]

import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy

from generator import __version__
from generator.engines.base import UNSUPPORTED, CheckRun, PropertyResult
from generator.model.game import GameTables
from generator.model.simulate import simulate
from generator.model.strategies import StrategyTable, strategy
from generator.engines.shapes import REWARD_METRIC, end_query, level_atom
from generator.props.pctl import Query, classify
from generator.props.prism_lang import Node


def _end_query(q: Query, operator: str) -> tuple[Node, ...] | None:
    """The target's conjuncts after "end" of `<op>=? [ F "end" & ... ]` (None: other shapes)."""
    return end_query(q, operator) if q.is_value_query else None


def simulate_properties(
    tables: GameTables,
    table: StrategyTable,
    *,
    task_mix: float,
    properties: Sequence[object],
    paths: int = 10000,
    seed: int = 1,
    confidence: float = 0.95,
    belief: str = "finite",
    fatigue: str = "levels",
) -> list[PropertyResult]:
    t0 = time.perf_counter()
    sim = simulate(
        tables, table, task_mix=task_mix, paths=paths, seed=seed, belief=belief, fatigue=fatigue, confidence=confidence
    )
    secs = time.perf_counter() - t0
    note = f"estimate: {paths} paths, seed {seed}, {confidence:.0%} CI, belief={belief}, fatigue={fatigue}"
    out = []
    for prop in properties:
        name, text = prop.name, prop.text  # type: ignore[attr-defined]
        est = None
        q = classify(text)
        if _end_query(q, "R") == () and q.reward in REWARD_METRIC:
            est = sim.estimates[REWARD_METRIC[q.reward]]
        rest = _end_query(q, "P")
        atom = level_atom(rest) if rest else None
        if atom is not None and atom[1] == "=":  # `trust=n` / `fa=n`: the end distribution
            key = f"{'trust' if atom[0] == 'trust' else 'fatigue'}_end_{atom[2]}"
            est = sim.distribution.get(key)
        if rest == ():
            out.append(
                PropertyResult(
                    name=name,
                    text=text,
                    value=1.0,
                    exact=None,
                    lower=1.0,
                    upper=1.0,
                    kind="estimate",
                    error=None,
                    seconds=0.0,
                    note=note + "; every simulated path plays N rounds",
                )
            )
            continue
        if est is None:
            out.append(
                PropertyResult(
                    name=name,
                    text=text,
                    value=None,
                    exact=None,
                    lower=None,
                    upper=None,
                    kind="estimate",
                    seconds=0.0,
                    note=None,
                    error=f"{UNSUPPORTED}the simulation engine answers only "
                    f'R{{r}}=? [ F "end" ] and P=? [ F "end" & '
                    f"trust=n | fa=n ] of the library's rewards",
                )
            )
            continue
        out.append(
            PropertyResult(
                name=name,
                text=text,
                value=est.mean,
                exact=None,
                lower=est.lower,
                upper=est.upper,
                kind="estimate",
                error=None,
                seconds=secs / max(1, len(properties)),
                note=note,
            )
        )
    return out


@dataclass(frozen=True)
class SimulationEngine:
    """The statistical engine behind the registry's interface: it simulates the game from a
    sweep point's tables and strategy (:class:`generator.engines.registry.PointModel`)
    instead of reading the model file, ``paths`` paths with seed ``seed`` per point."""

    name: str = "sim"
    uses_compact = False  # it needs no PRISM text at all
    statistical = True  # its answers depend on the sweep's paths and seed

    def available(self) -> bool:
        return True

    def unavailable_reason(self) -> str:
        return ""

    def version(self) -> str:
        return f"hrc-sim {__version__} (numpy {numpy.__version__})"

    def check_point(self, point: Any) -> CheckRun:
        table = strategy(point.tables, point.strategy, point.design_mix)
        t0 = time.perf_counter()
        results = simulate_properties(
            point.tables,
            table,
            task_mix=point.task_mix,
            properties=point.properties,
            paths=point.sim_paths,
            seed=point.sim_seed,
        )
        return CheckRun(
            engine=self.name,
            engine_version=self.version(),
            constants=dict(point.constants),
            states=None,
            transitions=None,
            choices=None,
            observations=None,
            build_seconds=0.0,
            results=tuple(results),
            model_type="DTMC (simulated)",
            notes=(f"statistical: {point.sim_paths} paths, seed {point.sim_seed}, {time.perf_counter() - t0:.2f} s",),
        )
