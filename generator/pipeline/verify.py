"""`hrc verify` / `make verify`: the CI gate.

Render check -> default sweep -> tables -> requirements -> RESULT goldens -> belief
approximation error -> figures -> certification report. :func:`verify` returns a
:class:`VerifyResult` (it never prints); its ``exit_code`` is non-zero when models/ is
stale, a sweep point fails, a requirement fails (unless marked XFAIL) or a golden fails.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator.tolerances import CI_SLACK, RESULT_REL_TOL
from generator.engines.storm import StormEngine, load_program, program_constants
from generator.errors import HrcError
from generator.model.game import build_tables
from generator.model.params import load_params
from generator.model.simulate import simulate
from generator.model.strategies import strategy
from generator.paths import MODELS, PROPERTIES, REQUIREMENTS_FILE, RESULTS
from generator.pipeline.check import FAIL, PASS, UNSUPPORTED_STATUS, run_tests
from generator.pipeline.collate import paper_comparison, records_frame, sign_agreement, write_tables
from generator.pipeline.figures import model_figures, result_figures
from generator.pipeline.report import ReportFiles, ReportInputs, write_report
from generator.pipeline.records import Record
from generator.pipeline.sweep import SweepSpec, load_sweep, params_for, run_sweep
from generator.props.constants import parse_constant_spec
from generator.props.files import read_property_file
from generator.props.requirements import Verdict, evaluate, read_requirements
from generator.render.prism import render_all, stale


@dataclass(frozen=True)
class GoldenRun:
    """The ``// RESULT`` annotations of one property file checked on one model (what
    ``hrc check MODEL PROPS --test`` counts)."""

    props: str
    model: str
    passed: int
    failed: int
    unsupported: int
    lines: tuple[str, ...]      # why a run failed: FAIL outcomes, engine errors, bad input


GOLDEN_CONSTANTS = "x=0,p=0:1:1"   # the RESULT lines of properties/ are for x=0, p in {0, 1}


def _golden_files() -> list[Path]:
    return [f for f in sorted(PROPERTIES.glob("*.props")) if "// RESULT" in f.read_text()]


def golden_run(model: Path, props: Path, *, constants: str = GOLDEN_CONSTANTS,
               tol: float = RESULT_REL_TOL) -> GoldenRun:
    """Check the RESULT annotations of ``props`` on ``model`` with stormpy at ``constants``
    (the library side of ``hrc check MODEL PROPS --test --const CONSTANTS``). An engine
    error on a property without an annotation, or a file that cannot be read, counts as a
    failure."""
    try:
        program = load_program(model)
        properties = read_property_file(path=props).properties
        order = [c.name for c in program_constants(program) if not c.defined]
        bindings = parse_constant_spec(constants, order=order)
        runs = StormEngine().check_sweep(model=model, properties=properties, bindings=bindings,
                                         exact=False)
    except HrcError as exc:
        return GoldenRun(props.name, model.name, 0, 1, 0, (str(exc),))
    outcomes = run_tests(properties=properties, runs_by_engine={"storm": runs}, tol=tol,
                         exact=False)
    tested = {o.property for o in outcomes if o.status != "SKIP"}
    errors = [f"{r.name}: {r.error}" for run in runs for r in run.results
              if r.error is not None and not r.unsupported and r.name not in tested]
    n = {s: sum(1 for o in outcomes if o.status == s) for s in (PASS, FAIL, UNSUPPORTED_STATUS)}
    failed = n[FAIL] or (1 if errors else 0)
    lines = tuple(f"FAIL {o.property}:{o.line}: got {o.got}, expected {o.expected}"
                  for o in outcomes if o.status == FAIL) + tuple(errors)
    return GoldenRun(props.name, model.name, n[PASS], failed, n[UNSUPPORTED_STATUS], lines)


def run_goldens(models: list[Path], prop_files: list[Path]) -> list[GoldenRun]:
    """:func:`golden_run` for each model and property file."""
    return [golden_run(m, p) for m in models for p in prop_files]


def belief_error(records: Sequence[Record], spec: SweepSpec, paths: int = 4000, seed: int = 7
                 ) -> list[dict[str, Any]]:
    """DTMC (finite estimator, fatigue levels) vs the exact-belief, continuous-fatigue
    simulation of the same strategy: the approximation error of the finite model."""
    rows = []
    for rec in records:
        pt = rec.point
        if not rec.ok or pt.robot != "high":
            continue
        tables = build_tables(params_for(spec, pt), pt.robot)
        table = strategy(tables, pt.strategy, pt.design_mix)
        vals = {r.name: r.value for r in rec.run.results}
        sim = simulate(tables, table, task_mix=pt.p, paths=paths, seed=seed,
                       belief="exact", fatigue="continuous")
        for metric, prop in (("efficiency", "efficiency"), ("accuracy", "accuracy"),
                             ("trust_end", "trust_end"), ("fatigue_end", "fatigue_end")):
            e = sim.estimates[metric]
            v = vals.get(prop)
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                continue
            rows.append({"robot": pt.robot, "strategy": pt.strategy, "p": pt.p,
                         "metric": metric, "dtmc": v, "exact_sim": e.mean,
                         "ci95": e.half_width, "diff": v - e.mean,
                         "within_ci": abs(v - e.mean) <= e.half_width + CI_SLACK})
    return rows


@dataclass(frozen=True)
class VerifyResult:
    """Everything ``hrc verify`` found; :attr:`exit_code` is the gate."""

    stale: tuple[str, ...]                 # models/ files that differ from a fresh render
    records: tuple[Record, ...]            # the sweep's records, grid order
    verdicts: tuple[Verdict, ...]
    goldens: tuple[GoldenRun, ...]
    agreement: tuple[int, int]             # paper Tables 3-5: cells whose sign agrees, cells
    report: ReportFiles                    # html, md, pdf (or why not), report id, verdict
    wall_seconds: float

    @property
    def sweep_errors(self) -> list[Record]:
        return [r for r in self.records if not r.ok]

    @property
    def engines(self) -> list[str]:
        """"name version" of every engine run in the ok records."""
        return sorted({f"{run.engine} {run.engine_version}"
                       for r in self.records if r.ok for run in r.runs})

    def counts(self) -> dict[str, int]:
        """Requirement verdicts by status (PASS, FAIL, XFAIL, XPASS, ERROR)."""
        out: dict[str, int] = {}
        for v in self.verdicts:
            out[v.status] = out.get(v.status, 0) + 1
        return out

    @property
    def exit_code(self) -> int:
        """Non-zero when models are stale, a point failed, a requirement failed (not XFAIL),
        a requirement could not be evaluated, or a golden failed."""
        bad = [v for v in self.verdicts if v.status in ("FAIL", "ERROR")]
        return 1 if (self.stale or self.sweep_errors or bad
                     or any(g.failed for g in self.goldens)) else 0


def verify(*, results: Path = RESULTS, jobs: int = 2, force: bool = False,
           sweep_file: Path | None = None, requirements_file: Path | None = None,
           goldens: bool = True, belief: bool = True, progress: bool = True,
           executor: str = "local", scheduler: str | None = None, engine: str | None = None,
           pdf: bool = True) -> VerifyResult:
    t0 = time.perf_counter()
    params = load_params()
    problems = stale(render_all(params))
    spec = load_sweep(sweep_file)
    req_file = (requirements_file or REQUIREMENTS_FILE).resolve()
    if req_file not in [f.resolve() for f in spec.property_files]:
        # the requirements are always checked, whatever the sweep file lists
        spec = dataclasses.replace(spec, property_files=spec.property_files + (req_file,))
    if engine and engine != spec.engine:
        spec = dataclasses.replace(spec, engine=engine)
    records = run_sweep(spec, results=results, jobs=jobs, force=force, progress=progress,
                        executor=executor, scheduler=scheduler)
    write_tables(records, results)
    df = records_frame(records)
    requirements = read_requirements(req_file)
    verdicts = evaluate(requirements, records)
    gold_runs = run_goldens(sorted(MODELS.glob("hrc_*_p0.5.pm")), _golden_files()) if goldens else []
    berr = pd.DataFrame(belief_error(records, spec) if belief else [])
    if not berr.empty:
        berr.to_csv(results / "tables" / "belief_error.csv", index=False, float_format="%.10g")
        (results / "tables" / "belief_error.md").write_text(
            berr.to_markdown(index=False, floatfmt=".6g") + "\n")
    figs = model_figures(params, results / "figures")
    if not df.empty:
        figs += result_figures(df, results / "figures", params.accuracy_requirement)
    cmp = paper_comparison(df) if not df.empty else pd.DataFrame()
    agree = sign_agreement(cmp) if not cmp.empty else (0, 0)
    wall = time.perf_counter() - t0
    report = write_report(ReportInputs(
        results=results, params=params, records=records, verdicts=verdicts,
        requirements=requirements, requirements_file=req_file, goldens=gold_runs, belief=berr,
        figures=figs, stale=problems, wall_seconds=wall, sweep_file=spec.source, pdf=pdf))
    return VerifyResult(tuple(problems), tuple(records), tuple(verdicts), tuple(gold_runs),
                        agree, report, wall)
