"""`hrc verify` / `make verify`: the CI gate.

Render check -> default sweep -> tables -> requirements -> RESULT goldens -> belief
approximation error -> figures -> certification report. Exits non-zero when models/ is
stale, a sweep point fails, a requirement fails (unless marked XFAIL) or a golden fails.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.render.prism import MODELS, ROOT, render_all, stale
from generator.pipeline.sweep import PROPERTIES, RESULTS, load_sweep, run_sweep


@dataclass(frozen=True)
class GoldenRun:
    props: str
    model: str
    passed: int
    failed: int
    unsupported: int
    lines: tuple[str, ...]


GOLDEN_CONSTANTS = "x=0,p=0:1:1"   # the RESULT lines of properties/ are for x=0, p in {0, 1}


def _golden_files() -> list[Path]:
    return [f for f in sorted(PROPERTIES.glob("*.props")) if "// RESULT" in f.read_text()]


def run_goldens(models: list[Path], prop_files: list[Path]) -> list[GoldenRun]:
    """`hrc check MODEL PROPS --test` for each pair; parses its summary line."""
    from generator.cli.main import main

    out = []
    for model in models:
        for props in prop_files:
            buf, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
                code = main(["check", str(model), str(props), "--test",
                             "--const", GOLDEN_CONSTANTS])
            lines = tuple(l for l in buf.getvalue().splitlines() if l.strip())
            passed = failed = unsupported = 0
            for line in lines:
                if line.endswith("unsupported") and "passed" in line:
                    parts = line.replace(",", "").split()
                    passed, failed, unsupported = int(parts[0]), int(parts[2]), int(parts[4])
            if code != 0 and failed == 0:
                failed = 1
                lines += tuple(err.getvalue().splitlines())
            out.append(GoldenRun(props.name, model.name, passed, failed, unsupported, lines))
    return out


def belief_error(records: list[dict[str, Any]], spec: Any, paths: int = 4000, seed: int = 7
                 ) -> list[dict[str, Any]]:
    """DTMC (finite estimator, fatigue levels) vs the exact-belief, continuous-fatigue
    simulation of the same strategy: the approximation error of the finite model."""
    from generator.model.game import build_tables
    from generator.model.simulate import simulate
    from generator.model.strategies import strategy
    from generator.pipeline.sweep import Point, params_for

    rows = []
    for rec in records:
        if rec.get("status") != "ok" or rec["point"]["robot"] != "high":
            continue
        pt = rec["point"]
        params = params_for(spec, Point(pt["robot"], pt["design_mix"], pt["x"], pt["p"],
                                         tuple(sorted(pt.get("overrides", {}).items()))))
        tables = build_tables(params, pt["robot"])
        table = strategy(tables, pt["strategy"], pt["design_mix"])
        vals = {r["name"]: r["value"] for r in rec["runs"][0]["results"]}
        sim = simulate(tables, table, task_mix=pt["p"], paths=paths, seed=seed,
                       belief="exact", fatigue="continuous")
        for metric, prop in (("efficiency", "efficiency"), ("accuracy", "accuracy"),
                             ("trust_end", "trust_end"), ("fatigue_end", "fatigue_end")):
            e = sim.estimates[metric]
            v = vals.get(prop)
            if not isinstance(v, (int, float)):
                continue
            rows.append({"robot": pt["robot"], "strategy": pt["strategy"], "p": pt["p"],
                         "metric": metric, "dtmc": v, "exact_sim": e.mean,
                         "ci95": e.half_width, "diff": v - e.mean,
                         "within_ci": abs(v - e.mean) <= e.half_width + 1e-9})
    return rows


def exit_code(*, stale_models: list[str], sweep_errors: list[Any], verdicts: list[Any],
              goldens: list[GoldenRun]) -> int:
    """Non-zero when models are stale, a point failed, a requirement failed (not XFAIL),
    a requirement could not be evaluated, or a golden failed."""
    bad = [v for v in verdicts if v.status in ("FAIL", "ERROR")]
    return 1 if (stale_models or sweep_errors or bad or any(g.failed for g in goldens)) else 0


def verify(*, results: Path = RESULTS, jobs: int = 2, force: bool = False,
           sweep_file: Path | None = None, requirements_file: Path | None = None,
           goldens: bool = True, belief: bool = True, progress: bool = True,
           executor: str = "local", scheduler: str | None = None, engine: str | None = None
           ) -> int:
    import pandas as pd

    from generator.pipeline.collate import paper_comparison, records_frame, sign_agreement, write_tables
    from generator.pipeline.figures import model_figures, result_figures
    from generator.model.params import load_params
    from generator.pipeline.report import write_report
    from generator.props.requirements import evaluate, read_requirements

    t0 = time.perf_counter()
    params = load_params()
    problems = stale(render_all(params))
    for p in problems:
        print(f"STALE {p}")
    spec = load_sweep(sweep_file)
    from generator.props.requirements import REQUIREMENTS_FILE
    req_file = (requirements_file or REQUIREMENTS_FILE).resolve()
    if req_file not in [f.resolve() for f in spec.property_files]:
        # the requirements are always checked, whatever the sweep file lists
        spec = dataclasses.replace(spec, property_files=spec.property_files + (req_file,))
    if engine and engine != spec.engine:
        spec = dataclasses.replace(spec, engine=engine)
    records = run_sweep(spec, results=results, jobs=jobs, force=force, progress=progress,
                        executor=executor, scheduler=scheduler)
    errors = [r for r in records if r.get("status") != "ok"]
    write_tables(records, results)
    df = records_frame(records)
    verdicts = evaluate(read_requirements(req_file), records)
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
    report = write_report(results=results, params=params, records=records, df=df,
                          verdicts=verdicts, goldens=gold_runs, comparison=cmp, agreement=agree,
                          belief=berr, figures=figs, stale=problems, wall_seconds=wall)
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v.status] = counts.get(v.status, 0) + 1
    gp = sum(g.passed for g in gold_runs)
    gf = sum(g.failed for g in gold_runs)
    gu = sum(g.unsupported for g in gold_runs)
    engines = sorted({f"{r['runs'][0]['engine']} {r['runs'][0]['engine_version']}"
                      for r in records if r.get("status") == "ok"})
    print(f"requirements: {counts.get('PASS', 0)} passed, {counts.get('FAIL', 0)} failed, "
          f"{counts.get('XFAIL', 0)} expected failures, {counts.get('XPASS', 0)} unexpected "
          f"passes, {counts.get('ERROR', 0)} errors")
    for v in verdicts:
        if v.status in ("FAIL", "ERROR", "XPASS"):
            print(f"  {v.status} {v.requirement.name} robot={v.point['robot']} "
                  f"x={v.point['x']} p={v.point['p']:g}: value={v.value} "
                  f"bound {v.requirement.op} {v.requirement.bound} {v.error or ''}")
    print(f"goldens: {gp} passed, {gf} failed, {gu} unsupported "
          f"({len(gold_runs)} property-file x model runs)")
    print(f"paper Tables 3-5 sign agreement: {agree[0]}/{agree[1]} cells")
    print(f"sweep: {len(records)} points, {len(errors)} failed; engines: {', '.join(engines)}")
    print(f"report: {report['html']} and {report['md']} ({wall:.0f} s)")
    return exit_code(stale_models=problems, sweep_errors=errors, verdicts=verdicts,
                     goldens=gold_runs)


def verify_cli(args: Any) -> int:
    return verify(results=args.results or RESULTS, jobs=args.jobs, force=args.force,
                  sweep_file=args.sweep_file, executor=args.executor, scheduler=args.scheduler,
                  engine=args.engine)
