"""Game verdicts: every requirement in scope at every sweep point tested on the paper's game
by statistical model checking (issue 26, docs/game-verdicts.md).

For each (requirement, point): the requirement's own formula is read as a path quantity of
the game (engines/game_query.py), paths are drawn from model/simulate.py with the reference
robot (REFERENCE below), and the sequential test of engines/smc_stats.py decides PASS /
FAIL / UNDECIDED with its paths, estimate, interval and confidence; a formula the game cannot
read is UNSUPPORTED with the reason, an exception an ERROR. Points run on the sweep's
executors (pipeline/executors.py: local processes or Dask), one task per point. Every
(requirement, point) has its own numpy SeedSequence, derived from SMC_SEED, the parameter
digest, the point and the requirement's name and text (batch i of its looks: spawn key
(i,)), so the tables are the same to the byte whatever the number of jobs or the order in
which points finish.
"""

from __future__ import annotations

__all__ = [
    "COLUMNS",
    "GameTask",
    "GameVerdict",
    "REFERENCE",
    "SMC_SEED",
    "assumption_text",
    "check_point",
    "game_frame",
    "game_tasks",
    "game_verdicts",
    "method_text",
    "reference_text",
    "write_game_tables",
]

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from generator import __version__, code_digest
from generator.engines.game_query import game_query
from generator.engines.smc_stats import decide
from generator.errors import GameUnsupported, HrcError
from generator.model.game import build_tables
from generator.model.params import Params
from generator.model.simulate import simulate_paths
from generator.model.strategies import strategy
from generator.pipeline.executors import execute
from generator.pipeline.json_cache import cached_json
from generator.pipeline.markdown import markdown_table
from generator.pipeline.records import Point, Record
from generator.pipeline.sweep import SweepSpec, params_for
from generator.props.layers import GameEvidence
from generator.props.requirements import Requirement
from generator.tolerances import SMC_ALPHA, SMC_BETA, SMC_LOOKS

SMC_SEED = 26
# The reference robot: the exact Bayes filter, the finite model's strategy table (its
# estimate grid, resolution r) read by the finite model's rule -- a mean-preserving random
# split between the two grid estimates around the posterior mean (simulate's "exact-split":
# in expectation the table interpolated linearly) -- and the continuous fatigue of eqs. 8-9,
# the robot reading the nearest fatigue level.
REFERENCE = {"belief": "exact-split", "fatigue": "continuous"}


def reference_text(params: Params) -> str:
    r = params.estimator.resolution
    return (
        f"reference robot: exact Bayes filter; the finite model's strategy table on its "
        f"estimate grid (resolution r = {r}, step {1 / r:g} trust level), read by the "
        f"finite model's rule (a mean-preserving random split between the two grid "
        f"estimates around the posterior mean; simulate belief={REFERENCE['belief']}); "
        f"continuous fatigue (eqs. 8-9), read at the nearest level"
    )


def method_text(params: Params) -> str:
    """The game layer's method and assumptions in one paragraph (report, GSN)."""
    return (
        f"{reference_text(params)}; i.i.d. seeded paths of model/simulate.py; probabilities "
        f"by Clopper-Pearson, expected rewards by empirical Bernstein bounds (range from "
        f"the model); looks after {', '.join(map(str, SMC_LOOKS))} paths; P(FAIL | holds) "
        f"<= alpha = {SMC_ALPHA:g}, P(PASS | fails) <= beta = {SMC_BETA:g} per requirement "
        f"and point"
    )


def assumption_text(params: Params) -> str:
    """The same, short (the GSN's assumption node)."""
    return (
        f"the paper's game (exact filter, continuous fatigue); reference robot: the finite "
        f"model's table (r = {params.estimator.resolution}), split read; i.i.d. paths; "
        f"alpha = beta = {SMC_ALPHA:g} per verdict"
        if SMC_ALPHA == SMC_BETA
        else f"the paper's game; reference robot r = {params.estimator.resolution}, split read; "
        f"alpha = {SMC_ALPHA:g}, beta = {SMC_BETA:g} per verdict"
    )


@dataclass(frozen=True)
class GameTask:
    point: Point
    requirements: tuple[tuple[str, str], ...]  # (name, formula text) in scope
    seed: int = SMC_SEED  # the SeedSequence's first word


@dataclass(frozen=True)
class GameVerdict:
    requirement: str
    text: str
    point: Point
    evidence: GameEvidence


def _seed(seed: int, params: Params, point: Point, name: str, text: str) -> list[int]:
    blob = json.dumps([params.digest(), point.to_json(), name, text], sort_keys=True)
    digest = hashlib.sha256(blob.encode()).digest()
    return [seed] + [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 32, 4)]


def check_point(
    spec: SweepSpec, task: GameTask, out_dir: Path | None = None, force: bool = False
) -> tuple[GameVerdict, ...]:
    """The game verdicts of one point (the executors' point function; out_dir and force are
    the sweep signature's and unused: nothing is written)."""
    pt = task.point
    try:
        params = params_for(spec, pt)
        tables = build_tables(params, pt.robot)
        table = strategy(tables, pt.strategy, pt.design_mix)
    except HrcError as exc:
        return tuple(
            GameVerdict(n, t, pt, GameEvidence("ERROR", 0, None, None, None, None, "", f"the point's game: {exc}"))
            for n, t in task.requirements
        )
    out = []
    for name, text in task.requirements:
        ev = cached_json(  # by everything the paths and the test depend on (json_cache.py)
            "game",
            [params.digest(), pt.robot, pt.strategy, pt.design_mix, pt.p, name, text, task.seed],
            lambda: _check(params, tables, table, pt, name, text, task.seed),
            dump=dataclasses.asdict,
            load=lambda d: GameEvidence(**d),
            keep=lambda e: e.status != "ERROR",
        )
        out.append(GameVerdict(name, text, pt, ev))
    return tuple(out)


def _check(params: Params, tables: Any, table: Any, pt: Point, name: str, text: str, seed: int) -> GameEvidence:
    try:
        q = game_query(text, tables)
    except GameUnsupported as exc:
        return GameEvidence("UNSUPPORTED", 0, None, None, None, None, "", str(exc))
    entropy = _seed(seed, params, pt, name, text)

    def draw(i: int, n: int) -> np.ndarray:
        s = simulate_paths(
            tables, table, task_mix=pt.p, paths=n, seed=np.random.SeedSequence(entropy, spawn_key=(i,)), **REFERENCE
        )
        return q.quantity(s, params.rounds)

    try:
        d = decide(draw, q.kind, q.op, q.bound, q.lo, q.hi)
    except HrcError as exc:
        return GameEvidence("ERROR", 0, None, None, None, None, "", f"simulation: {exc}")
    b = d.bounds
    return GameEvidence(d.status, d.paths, b.estimate, b.lower, b.upper, d.confidence, d.method, q.reads)


def game_tasks(requirements: Sequence[Requirement], records: Sequence[Record]) -> list[GameTask]:
    """One task per swept point with the requirements in its scope (grid order)."""
    tasks = []
    for rec in records:
        reqs = tuple((r.name, r.text) for r in requirements if r.in_scope(rec.point, rec.params_file))
        if reqs:
            tasks.append(GameTask(rec.point, reqs))
    return tasks


def game_verdicts(
    spec: SweepSpec, tasks: Sequence[GameTask], *, executor: str = "local", jobs: int = 2, scheduler: str | None = None
) -> list[GameVerdict]:
    """The tasks on the sweep's executor; verdicts in task order, whatever finished first."""
    by_point: dict[Point, tuple[GameVerdict, ...]] = {}
    for outcome in execute(executor, check_point, spec, list(tasks), Path("."), False, jobs=jobs, scheduler=scheduler):
        task = outcome.point
        if outcome.record is None:
            by_point[task.point] = tuple(
                GameVerdict(
                    n,
                    t,
                    task.point,
                    GameEvidence("ERROR", 0, None, None, None, None, "", outcome.failure or "no result"),
                )
                for n, t in task.requirements
            )
        else:
            by_point[task.point] = outcome.record
    return [v for t in tasks for v in by_point[t.point]]


COLUMNS = (
    "requirement",
    "robot",
    "strategy",
    "design_mix",
    "p",
    "overrides",
    "status",
    "paths",
    "estimate",
    "lower",
    "upper",
    "confidence",
    "method",
    "reads",
)


def game_frame(
    verdicts: Sequence[GameVerdict], combined: dict[tuple[str, Point], tuple[str, str]] | None = None
) -> pd.DataFrame:
    """One row per game verdict; with ``combined`` {(requirement, point): (finite status,
    verdict)} the finite model's status and the combined verdict beside it."""
    rows = []
    for v in verdicts:
        e, pt = v.evidence, v.point
        row: dict[str, Any] = {
            "requirement": v.requirement,
            "robot": pt.robot,
            "strategy": pt.strategy,
            "design_mix": pt.design_mix,
            "p": pt.p,
            "overrides": " ".join(f"{k}={x}" for k, x in pt.overrides),
            "status": e.status,
            "paths": e.paths,
            "estimate": e.estimate,
            "lower": e.lower,
            "upper": e.upper,
            "confidence": e.confidence,
            "method": e.method,
            "reads": e.reason,
        }
        if combined is not None:
            finite, verdict = combined.get((v.requirement, pt), ("", ""))
            row["finite_model"], row["verdict"] = finite, verdict
        rows.append(row)
    return pd.DataFrame(rows, columns=list(COLUMNS) + (["finite_model", "verdict"] if combined is not None else []))


def write_game_tables(
    verdicts: Sequence[GameVerdict],
    results: Path,
    params: Params,
    combined: dict[tuple[str, Point], tuple[str, str]] | None = None,
) -> list[Path]:
    """results/tables/game_verdicts.{csv,md}: nothing in them depends on time or jobs."""
    df = game_frame(verdicts, combined)
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    head = (
        "# Game verdicts: the requirements tested on the paper's game\n\n"
        f"Statistical model checking (docs/game-verdicts.md) of every requirement in scope "
        f"at every point: {len(df)} verdicts ("
        + ", ".join(f"{counts[k]} {k}" for k in sorted(counts))
        + "). "
        + reference_text(params)
        + ". Probabilities: Clopper-Pearson bounds; expected "
        "rewards: empirical Bernstein bounds (Maurer-Pontil), the range from the model. "
        f"Looks after {', '.join(map(str, SMC_LOOKS))} paths; FAIL of a requirement that "
        f"holds on the game with probability <= alpha = {SMC_ALPHA:g}, PASS of one that "
        f"does not <= beta = {SMC_BETA:g} (union bound over the looks); `confidence` is "
        f"that of [lower, upper]. Seed: SeedSequence({SMC_SEED}, parameter digest, point, "
        f"requirement).\n\nProvenance: parameters {Path(params.source).name} (digest "
        f"{params.digest()[:16]}); toolkit {__version__}, code digest {code_digest()}.\n\n"
    )
    df.to_csv(out / "game_verdicts.csv", index=False, float_format="%.10g")
    (out / "game_verdicts.md").write_text(head + markdown_table(df) + "\n")
    return [out / "game_verdicts.csv", out / "game_verdicts.md"]
