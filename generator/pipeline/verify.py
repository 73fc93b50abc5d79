"""`hrc verify` / `make verify`: the CI gate.

Render check -> default sweep -> tables -> requirements -> RESULT goldens -> belief
approximation error -> figures -> certification report. :func:`verify` returns a
:class:`VerifyResult` (it never prints); its ``exit_code`` is non-zero when models/ is
stale, a sweep point fails, a requirement fails (unless marked XFAIL) or passes against
its XFAIL line, a swept configuration has no requirement in scope (unless declared
OUT_OF_SCOPE) or a golden fails. It also records what the results were computed from
(``inputs.json``), checks sections read from earlier runs against it (STALE) and compares
the metrics with a baseline (what moved).
"""

from __future__ import annotations

__all__ = [
    "CrossCheckSummary",
    "VerifyResult",
    "cross_check_summary",
    "verify",
    "verify_spec",
    "warm_approximation",
    "ApproximationScope",
    "approximation_scope",
]

import concurrent.futures as cf
import contextlib
import dataclasses
import os
import tempfile
import time
from collections.abc import Iterator
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any
from pathlib import Path

import pandas as pd

from generator.engines.prism import PrismEngine
from generator.engines.prism.batch import BATCH_ENV
from generator.model.params import Params, load_params
from generator.paths import MODELS, REQUIREMENTS_FILE, RESULTS
from generator.pipeline.collate import (
    dimension_columns,
    paper_comparison,
    records_frame,
    sign_agreement,
    sweep_defaults,
    swept_parameters,
    write_tables,
)
from generator.errors import DiffError
from generator.pipeline.diff import Diff, compare, read_metrics, resolve_baseline
from generator.pipeline.evidence import Inputs, SectionEvidence, check_folder, run_inputs, write_inputs
from generator.pipeline.goldens import GoldenRun, golden_files, goldens_started, run_goldens
from generator.pipeline.prism_batch import Prefetched, prefetch_sweep
from generator.pipeline.figures import model_figures, parameter_figure, result_figures
from generator.pipeline.game_verdicts import (
    GameVerdict,
    game_tasks,
    game_verdicts,
    assumption_text,
    method_text,
    write_game_tables,
)
from generator.pipeline.gate import GatedVerdict, gate
from generator.pipeline.model_error import (
    ErrorReport,
    ErrorSettings,
    error_table,
    write_convergence_table,
    write_error_tables,
)
from generator.pipeline.representations import write_belief_grid, write_choice_table, write_error_sources
from generator.pipeline.report import ReportFiles, ReportInputs, write_report
from generator.pipeline.records import Record, property_errors
from generator.pipeline.validate import validate_sweep
from generator.pipeline.verdicts import approximation_from, evaluate
from generator.pipeline.verdicts import counts as verdict_counts
from generator.pipeline.sweep import SweepSpec, load_sweep, params_for, run_sweep, with_engine
from generator.pipeline.timing import Clock, Phase
from generator.pipeline.cross_checks import CrossCheckSummary, ReferenceSummary, cross_check_summary, reference_summary
from generator.props.coverage import Coverage, coverage
from generator.props.layers import read_layers
from generator.props.requirements import read_requirement_file
from generator.render.prism import render_all, stale


@dataclass(frozen=True)
class VerifyResult:
    """Everything ``hrc verify`` found; :attr:`exit_code` is the gate."""

    stale: tuple[str, ...]  # models/ files that differ from a fresh render
    records: tuple[Record, ...]  # the sweep's records, grid order
    verdicts: tuple[GatedVerdict, ...]  # finite model and game, combined (pipeline/gate.py)
    goldens: tuple[GoldenRun, ...]
    agreement: tuple[int, int]  # paper Tables 3-5: cells whose sign agrees, cells
    report: ReportFiles  # html, md, pdf (or why not), report id, verdict
    wall_seconds: float
    coverage: Coverage | None = None  # which requirements apply to each configuration
    evidence: tuple[SectionEvidence, ...] = ()  # sections read from earlier runs, checked
    changes: Diff | None = None  # results vs the baseline (None: no baseline)
    inputs: Inputs | None = None  # what this run computed from
    notes: tuple[str, ...] = ()  # e.g. figures not drawn for this sweep
    engine: str = ""  # the sweep's engine choice (storm, prism, both, sim)
    approximation: tuple[str, ...] = ()  # gated approximation failures (model_error.py)
    deviations: tuple[str, ...] = ()  # rows of the selected representation outside bound
    game: tuple[GameVerdict, ...] = ()  # the game verdicts (statistical model checking)
    smc_seconds: float = 0.0  # wall time of the game verdicts
    phases: tuple[Phase, ...] = ()  # render check, validate, sweep, tables, goldens,
    #                                        figures, approximation, game, report, PDF

    @property
    def sweep_errors(self) -> list[Record]:
        return [r for r in self.records if not r.ok]

    @property
    def engines(self) -> list[str]:
        """ "name version" of every engine run in the ok records."""
        return sorted({f"{run.engine} {run.engine_version}" for r in self.records if r.ok for run in r.runs})

    @property
    def cross_check(self) -> CrossCheckSummary:
        return cross_check_summary(self.records, self.engine)

    @property
    def reference(self) -> ReferenceSummary:
        """Batched values checked again by Storm per property (engines/batched/engine.py)."""
        return reference_summary(self.records)

    def counts(self) -> dict[str, int]:
        """Requirement verdicts by status (PASS, FAIL, XFAIL, XPASS, ERROR, INCONCLUSIVE)
        and ``accepted`` (the INCONCLUSIVE ones accepted explicitly)."""
        return verdict_counts(self.verdicts)

    @property
    def property_errors(self) -> dict[str, list[tuple[str, str]]]:
        """Properties that errored at some ok point (name -> (point, error))."""
        return property_errors(self.records)

    @property
    def stale_evidence(self) -> list[SectionEvidence]:
        return [e for e in self.evidence if e.stale]

    @property
    def exit_code(self) -> int:
        """Non-zero when models are stale, a point failed, a requirement failed (not XFAIL),
        passed although an XFAIL line expects it to fail (XPASS: the documented reason no
        longer describes the system), could not be evaluated, a swept configuration has no
        requirement in scope (and is not declared OUT_OF_SCOPE), a golden failed, the
        evaluator disagrees with Storm (pipeline/model_error.py), a property errored at some
        point, or a verdict is INCONCLUSIVE and not accepted. A verdict combines the finite
        model's and the game's (pipeline/gate.py: model PASS and game FAIL is a FAIL), which
        replaces the spells-only approximation gate."""
        bad = [v for v in self.verdicts if v.fails_gate]
        uncovered = self.coverage is not None and not self.coverage.ok
        return (
            1
            if (
                self.stale
                or self.sweep_errors
                or bad
                or uncovered
                or self.approximation
                or self.property_errors
                or any(g.failed for g in self.goldens)
            )
            else 0
        )


def _baseline(baseline: str | None, metrics_csv: Path) -> tuple[str, pd.DataFrame | None]:
    """What "results moved" compares with: ``baseline`` (an error if it cannot be read), else
    the committed metrics.csv, else this folder's previous run (None: nothing to compare)."""
    if baseline is not None:
        return resolve_baseline(baseline, metrics_csv)
    try:
        return resolve_baseline(None, metrics_csv)
    except DiffError:
        if metrics_csv.exists():
            return f"the previous run ({metrics_csv})", read_metrics(metrics_csv)
        return "", None


def _approximation_cell(params: Params, robot: str, mix: float, settings: ErrorSettings) -> None:
    error_table(params, robots=[robot], mixes=[mix], settings=settings)  # fills the cache


@dataclass(frozen=True)
class ApproximationScope:
    """The points the approximation table measures: the sweep's own parameters (the file
    with the one set of overrides every record shares), robots and task mixes."""

    params: Params
    robots: tuple[str, ...]
    mixes: tuple[float, ...]
    overrides: tuple[tuple[str, Any], ...] = ()


def approximation_scope(spec: SweepSpec, records: Sequence[Record]) -> ApproximationScope | None:
    """The sweep's points for the approximation table, or None when the records do not share
    one parameter set (a swept parameter: the table is one value per (robot, strategy, p))."""
    points = [r.point for r in records]
    if not points or len({pt.overrides for pt in points}) != 1:
        return None
    return ApproximationScope(
        params=params_for(spec, points[0]),
        robots=tuple(dict.fromkeys(pt.robot for pt in points)),  # in the sweep's grid order
        mixes=tuple(dict.fromkeys(pt.p for pt in points)),
        overrides=points[0].overrides,
    )


def warm_approximation(scope: ApproximationScope, jobs: int, settings: ErrorSettings = ErrorSettings()) -> None:
    """The approximation table's game simulations and model evaluations (one process did all
    30 points), one (robot, design mix) per process and ``jobs`` at a time: each computes
    its cells through error_table itself, which caches them (pipeline/model_error.py), so
    the table that follows is read from the cache."""
    params = scope.params
    cells = [(robot, mix) for robot in scope.robots for mix in scope.mixes]
    if jobs <= 1 or len(cells) <= 1 or settings.cache is None:
        return
    with cf.ProcessPoolExecutor(max_workers=jobs) as pool:
        list(pool.map(_approximation_cell, [params] * len(cells), *zip(*cells), [settings] * len(cells)))


def _asks_prism(spec: SweepSpec) -> bool:
    return spec.engine in ("both", "prism")


@contextlib.contextmanager
def _prism_ahead(spec: SweepSpec, results: Path, jobs: int, force: bool, executor: str) -> Iterator[Prefetched | None]:
    """For a sweep with PRISM in it (``both``: the cross-check), PRISM's runs of every point
    to compute, one call per model file and ``jobs`` at a time, in a folder the sweep's
    workers read for the length of the sweep (engines/prism/batch.py). Not for a remote
    Dask cluster (its workers do not see this machine's temporary folder)."""
    if not _asks_prism(spec) or executor != "local":
        yield None
        return
    with tempfile.TemporaryDirectory(prefix="hrc-prism-ahead-") as folder:
        before = os.environ.get(BATCH_ENV)
        os.environ[BATCH_ENV] = folder  # inherited by the sweep's worker processes
        try:
            yield prefetch_sweep(spec, Path(folder), results / "records" / spec.name, jobs=jobs, force=force)
        finally:
            if before is None:
                os.environ.pop(BATCH_ENV, None)
            else:
                os.environ[BATCH_ENV] = before


def verify_spec(
    sweep_file: Path | None, params_file: Path | None = None, requirements_file: Path | None = None
) -> tuple[SweepSpec, Path]:
    """The sweep verify runs (``params_file`` replaces the sweep file's, the requirements
    are always among its property files) and the requirements file."""
    spec = load_sweep(sweep_file)
    if params_file is not None:
        spec = dataclasses.replace(spec, params_file=Path(params_file).resolve())
    req_file = (requirements_file or REQUIREMENTS_FILE).resolve()
    if req_file not in [f.resolve() for f in spec.property_files]:
        # the requirements are always checked, whatever the sweep file lists
        spec = dataclasses.replace(spec, property_files=spec.property_files + (req_file,))
    return spec, req_file


def verify(
    *,
    results: Path = RESULTS,
    jobs: int = 2,
    force: bool = False,
    sweep_file: Path | None = None,
    requirements_file: Path | None = None,
    goldens: bool = True,
    belief: bool = True,
    progress: bool = True,
    executor: str = "local",
    scheduler: str | None = None,
    engine: str | None = None,
    params_file: Path | None = None,
    baseline: str | None = None,
    figures: bool = True,
    pdf: bool = True,
    prism_cross_check: bool = False,
    reference: str | None = None,
    convergence: bool = False,
    budget: float | None = None,
    smc: bool = True,
    accept_inconclusive: bool = False,
) -> VerifyResult:
    """``prism_cross_check``: with PRISM installed, a float storm sweep (engine not given)
    runs as ``both`` (``hrc verify`` asks for it; the library default keeps the engine).
    ``params_file`` replaces the sweep file's parameter file (``--params``); models/ is
    always checked against the default parameter file it is rendered from. ``baseline``:
    what "results moved" compares with (see :mod:`generator.pipeline.diff`).
    ``figures=False`` skips drawing the figures (tests of the gate itself). ``belief``: the
    approximation table (finite model vs the paper's game, pipeline/model_error.py) for a
    sweep with one point per (robot, strategy, mix); ``convergence`` adds its convergence
    table. ``smc``: test every requirement on the paper's game too (game_verdicts.py) and
    gate on both layers (gate.py). ``accept_inconclusive``: INCONCLUSIVE verdicts do not fail the exit
    code (they stay INCONCLUSIVE in the report, marked accepted)."""
    t0 = time.perf_counter()
    clock = Clock()  # each step's time, for the summary
    problems = stale(render_all(load_params()))  # models/ is rendered from paper.toml
    clock.lap("render check")
    spec, req_file = verify_spec(sweep_file, params_file, requirements_file)
    if budget is not None:  # --budget: seconds per property
        spec = dataclasses.replace(spec, budget=budget)
    # Storm per property again on batched values: --reference, else the sweep file's, else
    # a sample of every point's (1 in REFERENCE_SAMPLE, rotating over the points)
    spec = dataclasses.replace(spec, reference=reference or spec.reference or "sample")
    params = load_params(spec.params_file)
    if engine is not None:
        spec = with_engine(spec, engine)
    elif prism_cross_check and spec.engine == "storm" and not spec.exact and PrismEngine().available():
        # `hrc verify` with PRISM installed cross-checks every point against it (same compact
        # models, same properties); --engine storm runs Storm alone. Not for exact sweeps:
        # PRISM's exact engine has no bounded until, which every compact-form property is
        spec = dataclasses.replace(spec, engine="both")
    req_doc = read_requirement_file(req_file)  # a malformed line fails before the sweep
    # robots, overrides and every property against the model, before the first point runs;
    # a requirement that cannot be checked is an ERROR verdict (the others still run)
    problems_of = validate_sweep(spec, requirements=req_file)
    req_doc = dataclasses.replace(
        req_doc,
        requirements=tuple(
            r if r.error or r.name not in problems_of else dataclasses.replace(r, error=problems_of[r.name])
            for r in req_doc.requirements
        ),
    )
    metrics_csv = results / "tables" / "metrics.csv"
    base_label, base_df = _baseline(baseline, metrics_csv)
    clock.lap("validate")
    gold_models = sorted(MODELS.glob("hrc_*_p0.5.pm"))
    gold_runs: list[GoldenRun] | None = None
    beside = goldens and executor == "local" and _asks_prism(spec)
    with contextlib.ExitStack() as early:
        gold = early.enter_context(goldens_started(gold_models, golden_files(), jobs=jobs)) if beside else None
        with _prism_ahead(spec, results, jobs, force, executor) as ahead:
            clock.lap("cross-check", ahead is not None)  # PRISM, one call per model file
            if gold is not None:  # the goldens ran beside PRISM: the wait that is left
                gold_runs = gold()
                early.close()  # their processes end before the sweep starts its own
                clock.lap("goldens (beside the cross-check)")
            records = run_sweep(
                spec, results=results, jobs=jobs, force=force, progress=progress, executor=executor, scheduler=scheduler
            )
    clock.lap("sweep")
    defaults = sweep_defaults(spec)
    write_tables(records, results, defaults)
    df = records_frame(records, defaults)
    current = run_inputs(spec.params_file, params.digest(), records, files=(spec.source, *spec.property_files))
    if metrics_csv.exists():
        write_inputs(results / "tables", current)
    changes = (
        compare(base_df, read_metrics(metrics_csv), baseline=base_label, current=str(metrics_csv))
        if base_df is not None and metrics_csv.exists()
        else None
    )
    cover = coverage(req_doc, records)
    clock.lap("tables")
    if gold_runs is None:
        gold_runs = run_goldens(gold_models, golden_files(), jobs=jobs if executor == "local" else 1) if goldens else []
        clock.lap("goldens", goldens)
    notes: list[str] = [ahead.line()] if ahead is not None else []
    figs = model_figures(params, results / "figures") if figures else []
    if figures and not df.empty:
        try:
            figs += result_figures(df, results / "figures", params.accuracy_requirement)
        except ValueError as exc:  # several points per (robot, strategy, p)
            notes.append(f"figures: Figs. 11-14 not drawn for this sweep ({exc})")
        swept = swept_parameters(df)
        if len(swept) == 1:  # value vs the swept parameter, per strategy
            figs += parameter_figure(df, swept[0], results / "figures")
    if figs:
        write_inputs(results / "figures", current)
    clock.lap("figures", figures)
    evidence = tuple(
        [check_folder("Beyond the paper", results / "beyond", current)] if (results / "beyond").is_dir() else []
    )
    one_per_mix = (
        not df.empty and not swept_parameters(df) and "design_mix" not in dimension_columns(df)
    )  # Tables 3-5: one value per (strategy, p)
    cmp = paper_comparison(df) if one_per_mix else pd.DataFrame()
    scope = approximation_scope(spec, records) if belief and one_per_mix else None
    if scope is not None and executor == "local":
        warm_approximation(scope, jobs)
    approx: ErrorReport | None = (
        write_error_tables(
            scope.params, results, records, robots=scope.robots, mixes=scope.mixes, overrides=scope.overrides
        )
        if scope is not None
        else None
    )
    berr = approx.report_frame if approx is not None else pd.DataFrame()
    clock.lap("approximation", approx is not None)
    finite = evaluate(
        req_doc.requirements,
        records,
        approximation_from(approx.table.to_dict("records")) if approx is not None else None,
        accept_all=accept_inconclusive,
    )
    layers = read_layers(req_file)
    t_smc = time.perf_counter()
    checkable = [r for r in req_doc.requirements if not r.error]  # broken ones: ERROR above
    game = (
        game_verdicts(spec, game_tasks(checkable, records), executor=executor, jobs=jobs, scheduler=scheduler)
        if smc
        else []
    )
    smc_seconds = time.perf_counter() - t_smc
    verdicts = gate(finite, game, layers)
    clock.lap("game", bool(game))
    if game:
        write_game_tables(
            game, results, params, {(v.requirement.name, v.point): (v.finite_status, v.status) for v in verdicts}
        )
    used = {v.accepted for v in verdicts if v.is_accepted}
    notes += [
        f"{a.location}: ACCEPT_INCONCLUSIVE names points of this run whose {r.name} "
        f"verdicts are decided: it accepts nothing here (remove it when it no longer "
        f"applies)"
        for r in req_doc.requirements
        for a in r.accept_inconclusive
        if a not in used and any(a.condition.matches(x.point, x.params_file) for x in records)
    ]
    if convergence:
        write_convergence_table(params, results)
        write_choice_table(params, results)
        write_error_sources(params, results)
        write_belief_grid(params, results)
    clock.lap("convergence", convergence)
    agree = sign_agreement(cmp) if not cmp.empty else (0, 0)
    wall = time.perf_counter() - t0
    report = write_report(
        ReportInputs(
            results=results,
            params=params,
            records=records,
            verdicts=verdicts,
            requirements=req_doc.requirements,
            requirements_file=req_file,
            goldens=gold_runs,
            belief=berr,
            figures=figs,
            stale=problems,
            wall_seconds=wall,
            sweep_file=spec.source,
            pdf=pdf,
            coverage=cover,
            evidence=evidence,
            changes=changes,
            inputs=current,
            approximation=approx.failures if approx is not None else (),
            game=method_text(params) if game else "",
            game_assumption=assumption_text(params) if game else "",
        )
    )
    clock.lap("report")
    phases = clock.phases
    if report.pdf_seconds:  # the report step printed the PDF too: shown on its own
        rep = phases.pop()
        phases += [
            Phase("report", rep.seconds - report.pdf_seconds, max(0.0, rep.cpu_seconds - report.pdf_cpu_seconds)),
            Phase("PDF", report.pdf_seconds, report.pdf_cpu_seconds),
        ]
    return VerifyResult(
        tuple(problems),
        tuple(records),
        tuple(verdicts),
        tuple(gold_runs),
        agree,
        report,
        time.perf_counter() - t0,
        cover,
        evidence,
        changes,
        current,
        tuple(notes),
        spec.engine,
        approx.failures if approx is not None else (),
        approx.outside if approx is not None else (),
        tuple(game),
        smc_seconds,
        tuple(phases),
    )
