"""The search: every evaluation is the calibration sweep (high robot, 3 strategies x the
target mixes) at one candidate parameter set, run through the sweep runner
(pipeline/sweep.run_point on the executor of ``--jobs``/``--executor``, records cached
under <out>/records/<name>, so a rerun with the same seed recomputes nothing).

Phases, in this order, with the budget of the calibration file:

1. ``default``: the parameter file's values (and the fixed overrides);
2. ``screen``: a seeded Latin-hypercube sample (scipy.stats.qmc) of ``screen`` points of the
   free parameters' box, all points of all candidates in one batch;
3. ``local``: Nelder-Mead (scipy.optimize.minimize, bounded to the box) from the best
   candidate so far, at most ``local`` objective calls (one candidate each);
4. ``sensitivity``: at the best candidate, each free parameter moved by ``sensitivity_step``
   of its range (down when that would leave the box), one batch.

Candidate values are rounded to ``digits`` decimals, so the same candidate is the same
sweep point (and the same cached record) on every run; a repeated candidate is not
evaluated twice.
"""

from __future__ import annotations

__all__ = ["Evaluation", "STAND_IN", "Search", "Values"]

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc
from tqdm import tqdm

from generator.model.params import Params, load_params
from generator.pipeline.collate import paper_comparison, records_frame
from generator.pipeline.executors import DEFAULT_RETRIES, execute
from generator.pipeline.records import Point, Record
from generator.pipeline.sweep import SweepSpec, run_point
from generator.studies.calibrate.admissible import admissibility
from generator.studies.calibrate.config import CalibrationConfig
from generator.studies.calibrate.objective import Score, cell_name, ours_from_comparison, score

STAND_IN = 1e9  # what the local optimiser sees for an infinite objective (it needs numbers)

Values = tuple[tuple[str, Any], ...]  # a candidate: sorted (dotted key, value) pairs


@dataclass(frozen=True)
class Evaluation:
    index: int
    phase: str
    values: Values  # the free parameters' values ((): the file's defaults)
    reasons: tuple[str, ...]  # why inadmissible or failed (empty: scored)
    score: Score | None
    seconds: float
    points_cached: int = 0

    @property
    def objective(self) -> float:
        return self.score.objective if self.score is not None else math.inf

    @property
    def ok(self) -> bool:
        return self.score is not None and math.isfinite(self.score.objective)


@dataclass
class Search:
    config: CalibrationConfig
    out_dir: Any  # the records directory
    jobs: int = 1
    executor: str = "local"
    scheduler: str | None = None
    force: bool = False
    progress: bool = True
    point_fn: Callable[..., Record] = run_point
    evaluations: list[Evaluation] = field(default_factory=list)
    points_run: int = 0  # sweep points checked (this run)
    points_cached: int = 0  # sweep points whose record came from the cache
    _memo: dict[Values, Evaluation] = field(default_factory=dict)

    def __post_init__(self) -> None:
        c = self.config
        self.base: Params = load_params(c.params_file)
        self.spec = SweepSpec(
            c.name, c.source, c.engine, c.params_file, (c.properties,), (c.robot,), c.mixes, (0, 1, 2), None, ()
        )
        self.defaults = {p.key: _lookup(self.base, p.key) for p in c.free}

    # ------------------------------------------------------------------ candidates
    def values_at(self, u: Sequence[float]) -> Values:
        return tuple(sorted((p.key, p.value(float(ui), self.config.digits)) for p, ui in zip(self.config.free, u)))

    def position(self, values: Values) -> np.ndarray:
        d = dict(values) or self.defaults
        return np.array([p.position(float(d[p.key])) for p in self.config.free])

    def overrides(self, values: Values) -> tuple[tuple[str, Any], ...]:
        return tuple(sorted((dict(self.config.fixed) | dict(values)).items()))

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, candidates: Sequence[Values], phase: str) -> list[Evaluation]:
        """Evaluate candidates (all their points in one batch); repeated ones come from memory."""
        t0 = time.perf_counter()
        fresh = [v for v in dict.fromkeys(candidates) if v not in self._memo]
        checked = {v: admissibility(self.base, self.overrides(v)) for v in fresh}
        pts = [
            Point(self.config.robot, mix, x, mix, self.overrides(v))
            for v in fresh
            if not checked[v][1]
            for mix in self.config.mixes
            for x in (0, 1, 2)
        ]
        by_over: dict[tuple, list[Record]] = {}
        failures: dict[tuple, list[str]] = {}
        bar = tqdm(
            total=len(pts),
            desc=f"calibrate {phase} ({len(fresh)} candidates)",
            unit="pt",
            disable=not self.progress or not pts,
        )
        try:
            for out in execute(
                self.executor,
                self.point_fn,
                self.spec,
                pts,
                self.out_dir,
                self.force,
                jobs=self.jobs,
                scheduler=self.scheduler,
                retries=DEFAULT_RETRIES,
            ):
                key = out.point.overrides
                if out.record is not None and out.record.cached:
                    self.points_cached += 1
                else:
                    self.points_run += 1
                if out.record is None or not out.record.ok:
                    why = out.failure if out.record is None else out.record.error
                    failures.setdefault(key, []).append(f"{out.point.label()}: {why}")
                else:
                    by_over.setdefault(key, []).append(out.record)
                bar.update()
        finally:
            bar.close()
        seconds = (time.perf_counter() - t0) / max(1, len(fresh))
        for v in fresh:
            _, reasons = checked[v]
            key = self.overrides(v)
            sc = None
            cached = 0
            if not reasons and key in failures:
                reasons = failures[key][:3]
            elif not reasons:
                recs = by_over.get(key, [])
                cached = sum(r.cached for r in recs)
                cmp = paper_comparison(records_frame(recs), robot=self.config.robot)
                sc = score(ours_from_comparison(cmp), self.config.cells(), self.config.objective)
                if not math.isfinite(sc.objective):
                    reasons = [
                        f"cell {cell_name(c.cell)}: ours = {c.ours!r} (a relative difference to 0)"
                        for c in sc.cells
                        if not math.isfinite(c.term)
                    ][:3]
            ev = Evaluation(len(self.evaluations), phase, v, tuple(reasons), sc, seconds, cached)
            self.evaluations.append(ev)
            self._memo[v] = ev
        return [self._memo[v] for v in candidates]

    def best(self, phases: Sequence[str] | None = None) -> Evaluation:
        """The lowest objective (of the given phases; default all), earliest on ties."""
        ok = [e for e in self.evaluations if e.ok and (phases is None or e.phase in phases)]
        if not ok:
            raise ValueError("calibration: no admissible candidate was scored")
        return min(ok, key=lambda e: (e.objective, e.index))

    # ------------------------------------------------------------------ phases
    def run(self) -> None:
        b = self.config.budget
        self.evaluate([()], "default")
        d = len(self.config.free)
        if b.screen:
            u = qmc.LatinHypercube(d=d, seed=b.seed).random(b.screen)
            self.evaluate([self.values_at(row) for row in u], "screen")
        if b.local:
            self.local(b.local, b.local_step)
        if b.sensitivity:
            self.sensitivity(b.sensitivity_step)

    def local(self, maxfev: int, step: float) -> None:
        best = self.best()
        x0 = self.position(best.values)
        d = len(x0)
        simplex = [x0]
        for i in range(d):
            e = x0.copy()
            e[i] = e[i] + step if e[i] + step <= 1 else e[i] - step
            simplex.append(e)

        def f(u: np.ndarray) -> float:
            ev = self.evaluate([self.values_at(u)], "local")[0]
            return ev.objective if ev.ok else STAND_IN

        minimize(
            f,
            x0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * d,
            options={
                "maxfev": maxfev,
                "initial_simplex": np.array(simplex),
                "xatol": 10.0**-self.config.digits,
                "fatol": 1e-6,
            },
        )

    def search_optimum(self) -> Evaluation:
        """The best candidate of the search proper (default, screen, local): the point the
        sensitivity steps start from."""
        return self.best(("default", "screen", "local"))

    def sensitivity(self, step: float) -> list[tuple[str, Evaluation | None]]:
        best = self.search_optimum()
        x0 = self.position(best.values)
        cands = []
        for i, _ in enumerate(self.config.free):
            u = x0.copy()
            u[i] = u[i] + step if u[i] + step <= 1 else u[i] - step
            cands.append(self.values_at(u))
        evs = self.evaluate(cands, "sensitivity")
        return list(zip([p.key for p in self.config.free], evs))


def _lookup(params: Params, dotted: str) -> Any:
    node: Any = params.to_dict()
    alias = {"fatigue.lambda": "fatigue.lam", "game.rounds": "rounds"}
    for part in alias.get(dotted, dotted).split("."):
        node = node[part]
    return node
