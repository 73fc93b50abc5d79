"""Certification report: results/report/report.{html,md,pdf}.

Built from templates/report/ (Jinja) with a screen and a print stylesheet. Everything the
report states is computed from the run it describes: the sweep records (engines, versions,
arithmetic, precision, cross-check, evidence), the verdicts, the goldens, the measured
approximation error and the parameter file; the report id is a hash of those inputs.

Sections: summary verdict, document control, requirements traceability matrix, assurance
case (GSN), evidence per requirement, deviations, assumptions and approximations, tool
confidence, paper comparison with the figures beside their tables, results per point,
parameters with sources, beyond-the-paper tables (other runs, with their file hashes),
reproduction.
"""

from __future__ import annotations

__all__ = [
    "Banner",
    "GROUPS",
    "MODEL_FIGURES",
    "RESULT_COLUMNS",
    "ReportFiles",
    "ReportInputs",
    "TITLE",
    "context",
    "write_report",
]

import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator import __version__
from generator.model.params import Params
from generator.model.vocabulary import STRATEGIES
from generator.paths import ROOT
from generator.pipeline.collate import (
    dimension_columns,
    metric_table,
    paper_comparison,
    records_frame,
    swept_parameters,
)
from generator.pipeline.records import Record, property_errors
from generator.pipeline.report import provenance as pv
from generator.pipeline.report import render as rd
from generator.pipeline.report import tables as tb
from generator.pipeline.report.gsn import assurance_case
from generator.pipeline.timing import cpu_seconds
from generator.pipeline.report.robustness import robustness
from generator.pipeline.report.requirements_view import count, matrix, requirement_views

TITLE = "Certification report: trust-aware robot strategies for warehouse picking"
# figure beside the table it illustrates: group -> (figure stem, properties of its table)
GROUPS = (
    ("efficiency", "Table 3 and Fig. 12: efficiency", "fig12_efficiency", ("efficiency",)),
    ("fatigue", "Table 4 and Fig. 13: fatigue", "fig13_fatigue", ("fatigue_end", "fatigue_mean")),
    ("accuracy", "Table 5 and Fig. 14: accuracy", "fig14_accuracy", ("accuracy", "errors")),
    ("trust", "Fig. 11: trust", "fig11_trust", ("trust_end", "trust_mean")),
)
MODEL_FIGURES = ("fig6_fatigue", "fig7_trust_matrices", "fig8_intervention")
RESULT_COLUMNS = (
    "efficiency",
    "accuracy",
    "fatigue_end",
    "fatigue_mean",
    "trust_end",
    "trust_mean",
    "checks",
    "rexec",
    "errors",
)


@dataclass(frozen=True)
class ReportInputs:
    results: Path
    params: Params
    records: Sequence[Record]
    verdicts: Sequence[Any]
    requirements: Sequence[Any] = ()
    requirements_file: Path | None = None
    goldens: Sequence[Any] = ()
    belief: pd.DataFrame = field(default_factory=pd.DataFrame)
    figures: Sequence[Path] = ()
    stale: Sequence[str] = ()
    wall_seconds: float = 0.0
    sweep_file: Path | None = None
    command: str | None = None  # None: this process's command line
    pdf: bool = True
    coverage: Any = None  # props.requirements.Coverage: requirements per configuration
    evidence: Sequence[Any] = ()  # pipeline.evidence.SectionEvidence of other runs' sections
    changes: Any = None  # pipeline.diff.Diff: what moved against the baseline
    inputs: Any = None  # pipeline.evidence.Inputs: what this run computed from
    approximation: Sequence[str] = ()  # evaluator vs Storm disagreements (model_error.py)
    game: str = ""  # the game layer's method and assumptions ("" = not run)
    game_assumption: str = ""  # the same, short (the GSN's node A1)


@dataclass(frozen=True)
class ReportFiles:
    md: Path
    html: Path
    pdf: Path | None
    pdf_message: str
    report_id: str
    verdict: str  # PASS | INCONCLUSIVE | FAIL
    pdf_seconds: float = 0.0  # printing the PDF (wall; 0 when not printed)
    pdf_cpu_seconds: float = 0.0  # its CPU seconds (Chromium's included)


@dataclass(frozen=True)
class Banner:
    verdict: str
    reasons: tuple[str, ...]
    counts: Any
    engines: str
    arithmetic: str
    crosscheck: str
    approximation: str
    goldens: str


def _rel(path: Path | None) -> str:
    if path is None:
        return ""
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _requirements(inp: ReportInputs) -> list[Any]:
    if inp.requirements:
        return list(inp.requirements)
    seen: dict[str, Any] = {}
    for v in inp.verdicts:
        seen.setdefault(v.requirement.name, v.requirement)
    return list(seen.values())


def _banner(inp: ReportInputs, prov: pv.Provenance, approx: str) -> Banner:
    c = count(inp.verdicts)
    bad_points = [r for r in inp.records if not r.ok]
    g_failed = sum(g.failed for g in inp.goldens)
    errored = property_errors(inp.records)
    reasons = tuple(
        r
        for r in (
            f"{c.errors} requirement verdicts are ERROR (listed first below)" if c.errors else "",
            f"{c.failed} requirement verdicts FAIL" if c.failed else "",
            f"{c.inconclusive - c.accepted} requirement verdicts are INCONCLUSIVE (neither layer "
            f"decides them) and not accepted"
            if c.inconclusive - c.accepted
            else "",
            f"{len(errored)} properties errored at some sweep point (listed first below)" if errored else "",
            f"{len(bad_points)} sweep points failed" if bad_points else "",
            f"{len(inp.stale)} committed models differ from a fresh render" if inp.stale else "",
            f"{g_failed} RESULT goldens failed" if g_failed else "",
            f"{c.xpass} expected failures passed (their XFAIL lines are stale)" if c.xpass else "",
            f"{len(inp.coverage.uncovered)} swept configurations have no requirement in scope"
            if inp.coverage is not None and inp.coverage.uncovered
            else "",
            f"the approximation gate failed: {len(inp.approximation)} "
            f"finding{'s' if len(inp.approximation) != 1 else ''} (the evaluator against Storm, "
            f"{_rel(inp.results / 'tables' / 'approximation_summary.md')} and the verify output)"
            if inp.approximation
            else "",
        )
        if r
    )
    gp = sum(g.passed for g in inp.goldens)
    goldens = (
        f"{gp} passed, {g_failed} failed, {sum(g.unsupported for g in inp.goldens)} "
        f"unsupported ({len(inp.goldens)} runs)"
        if inp.goldens
        else "not run in this run"
    )
    engines = ", ".join(f"{e.engine} ({e.version})" for e in prov.engines) or "none"
    # PASS only when every verdict in scope is decided; accepted INCONCLUSIVE verdicts do not
    # fail the gate, but the banner still says that not everything was decided
    verdict = "FAIL" if reasons else ("INCONCLUSIVE" if c.inconclusive else "PASS")
    if c.accepted:
        reasons += (
            f"{c.accepted} INCONCLUSIVE requirement verdicts accepted explicitly "
            f"(listed below, each with who accepted it and why)",
        )
    return Banner(verdict, reasons, c, engines, prov.arithmetic, prov.crosscheck.statement, approx, goldens)


def _errors(inp: ReportInputs) -> list[str]:
    """What could not be checked, listed before everything else: broken requirements,
    verdicts that errored, failed points and properties that errored at a point."""
    out = [v.message().removeprefix("ERROR ") for v in inp.verdicts if v.status == "ERROR"]
    out += [f"point {r.label} failed: {r.error}" for r in inp.records if not r.ok]
    broken = {v.requirement.name for v in inp.verdicts if v.point is None}
    for name, where in property_errors(inp.records).items():
        if name in broken:  # listed above, with its file:line
            continue
        out.append(f"property {name} errored at {len(where)} point(s), e.g. {where[0][0]}: {where[0][1]}")
    return out


def _figure(inp: ReportInputs, stem: str) -> dict[str, str] | None:
    png = next((f for f in inp.figures if f.stem == stem and f.suffix == ".png"), None)
    if png is None or not png.exists():
        return None
    return {
        "stem": stem,
        "uri": rd.data_uri(png),
        "rel": Path("..", png.relative_to(inp.results)).as_posix() if png.is_relative_to(inp.results) else str(png),
    }


def _paper_groups(inp: ReportInputs, df: pd.DataFrame, signs: tb.SignMatrix) -> list[dict]:
    out = []
    for key, title, stem, props in GROUPS:
        frames = []
        for prop in props:
            t = metric_table(df, prop) if not df.empty else pd.DataFrame()
            if not t.empty:
                t.insert(0, "property", prop)
                frames.append(t)
        values = tb.table(pd.concat(frames, ignore_index=True) if frames else None)
        rows = [r for r in signs.rows if r.metric == key]
        if values.empty and not rows:
            continue
        out.append({"key": key, "title": title, "signs": rows, "table": values, "figure": _figure(inp, stem)})
    return out


def _beyond(results: Path) -> list[dict[str, Any]]:
    out = []
    for md in sorted((results / "beyond").glob("*.md")):
        out.append(
            {
                "name": md.name,
                "rel": f"../beyond/{md.name}",
                "sha256": pv.file_sha256(md),
                "blocks": tb.markdown_blocks(md.read_text()),
            }
        )
    return out


def context(inp: ReportInputs) -> dict[str, Any]:
    records = list(inp.records)
    prov = pv.provenance(records)
    df = records_frame(records)
    reqs = _requirements(inp)
    views = requirement_views(reqs, inp.verdicts, records, inp.requirements_file, ROOT)
    approx_rows = tb.approximation_summary(inp.belief)
    approx = tb.approximation_sentence(approx_rows)
    banner = _banner(inp, prov, approx)
    cmp = paper_comparison(df) if not df.empty and set(STRATEGIES) <= set(df["strategy"]) else pd.DataFrame()
    signs = tb.sign_matrix(cmp)
    params_src = Path(inp.params.source)
    beyond = _beyond(inp.results)
    inputs = [("params", inp.params.digest())]
    if inp.requirements_file is not None and inp.requirements_file.exists():
        inputs.append(("requirements", pv.file_sha256(inp.requirements_file)))
    inputs += [(f"golden:{g.props}:{g.model}", f"{g.passed}/{g.failed}/{g.unsupported}") for g in inp.goldens]
    if not inp.belief.empty:
        inputs.append(("belief", pd.util.hash_pandas_object(inp.belief, index=False).astype(str).str.cat()))
    inputs += [(f"beyond:{b['name']}", b["sha256"]) for b in beyond]
    commit, tree = pv.git_state()
    sweeps = sorted({r.sweep for r in records})
    doc = pv.DocumentControl(
        report_id=pv.report_id(records, inputs),
        toolkit=f"hrc-trust-verify {__version__}",
        commit=commit,
        tree=tree,
        date=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M:%S"),
        command=inp.command or pv.invoked_command(),
        params_file=_rel(params_src),
        params_sha256=pv.file_sha256(params_src),
        sweep=", ".join(sweeps) or "(none)",
        records=len(records),
    )
    evidence = [e for v in views for e in v.evidence]
    robust = robustness(views, records, approx_rows)
    thin = frozenset(a for r in robust.values() for a in r.thin)
    ok = [r for r in records if r.ok]
    scope = (
        f"{len(records)} points: robots {', '.join(sorted({r.point.robot for r in records}))}; "
        f"strategies {', '.join(sorted({r.point.strategy for r in records}))}; task "
        f"mixes {', '.join(f'{p:g}' for p in sorted({r.point.p for r in records}, reverse=True))}"
    )
    diagram = assurance_case(
        views,
        scope=scope,
        parameters=f"{doc.params_file} sha256 {doc.params_sha256[:12]}",
        approximation=tb.approximation_claim(approx_rows),
        overall=banner.verdict,
        game=inp.game_assumption,
    )
    models = sorted({(r.model.path, r.model.sha256) for r in ok if r.model is not None})
    metrics = [c for c in RESULT_COLUMNS if c in df]
    # every dimension that varies stays a column (issue 19): design mix, swept parameters
    dims = (
        ([c for c in dimension_columns(df) if c == "design_mix"] + [f"param:{k}" for k in swept_parameters(df)])
        if not df.empty
        else []
    )
    per_point = df[["robot", "strategy", *dims, "p", *metrics]] if not df.empty else df
    ptab = tb.parameter_frame(params_src)
    sweep_rel = _rel(inp.sweep_file) if inp.sweep_file else ""
    return {
        "title": TITLE,
        "doc": doc,
        "game": inp.game,
        "banner": banner,
        "prov": prov,
        "views": views,
        "errors": _errors(inp),
        "inconclusive": [v.message() for v in inp.verdicts if v.status == "INCONCLUSIVE"],
        "matrix": matrix(views, thin),
        "gsn": diagram,
        "evidence": evidence,
        "robust": robust,
        "thin": thin,
        "deviations": [e for e in evidence if e.status in ("XFAIL", "XPASS", "FAIL", "ERROR", "INCONCLUSIVE")],
        "approx_rows": approx_rows,
        "approx_sentence": approx,
        "belief": tb.table(inp.belief),
        "assumptions": tb.table(ptab[ptab["parameter"].str.match(r"^(estimator|fatigue|numerics)\.")]),
        "goldens": tb.table(
            pd.DataFrame(
                [
                    {
                        "properties": g.props,
                        "model": g.model,
                        "passed": g.passed,
                        "failed": g.failed,
                        "unsupported": g.unsupported,
                    }
                    for g in inp.goldens
                ]
            )
        ),
        "stale": list(inp.stale),
        "signs": signs,
        "paper_groups": _paper_groups(inp, df, signs),
        "per_point": tb.table(per_point),
        "parameters": tb.table(ptab),
        "model_figures": [f for f in (_figure(inp, s) for s in MODEL_FIGURES) if f],
        "models": tb.table(pd.DataFrame(models, columns=["model", "sha256"])),
        "beyond": beyond,
        "sweep_file": sweep_rel,
        "wall_seconds": inp.wall_seconds,
        "failed_points": [r for r in records if not r.ok],
        "evidence_table": _evidence_table(evidence),
        "deviation_table": _evidence_table([e for e in evidence if e.status != "PASS"]),
        "css": rd.css(),
        # issue 19: coverage, stale evidence, what changed (data from verify)
        "coverage": tb.table(pd.DataFrame(inp.coverage.rows())) if inp.coverage is not None else None,
        "coverage_sentence": _coverage_sentence(inp.coverage),
        "stale_evidence": [e.line() for e in inp.evidence if e.stale],
        "beyond_evidence": next((e for e in inp.evidence if e.section == "Beyond the paper"), None),
        "inputs_line": inp.inputs.describe() if inp.inputs is not None else "",
        "changes_sentence": inp.changes.summary()
        if inp.changes is not None
        else "No baseline to compare with (no committed or earlier metrics table).",
        "changes": tb.table(inp.changes.frame()) if inp.changes is not None else None,
    }


def _coverage_sentence(cov: Any) -> str:
    if cov is None:
        return "Not computed."
    n = len(cov.configurations)
    return (
        f"{n - len(cov.uncovered) - len(cov.out_of_scope)} of {n} swept configurations "
        f"(robot, strategy, design mix, parameter set) have a requirement in scope, "
        f"{len(cov.out_of_scope)} are out of scope on purpose (OUT_OF_SCOPE in the "
        f"requirements file), {len(cov.uncovered)} are uncovered (verify fails on them)."
    )


def _evidence_table(evidence: Sequence[Any]) -> tb.Table:
    rows = [
        {
            "requirement": e.requirement,
            "robot": e.robot,
            "strategy": e.strategy,
            "p": e.p,
            "verdict": e.status,
            "finite": e.finite,
            "value": e.value,
            "margin": e.margin,
            "model": f"{e.model.split('/')[-1]} {e.model_sha256[:12]}".strip(),
            "engine": e.engine,
            "game": e.game_status,
            "note": e.note,
        }
        for e in evidence
    ]
    return tb.table(pd.DataFrame(rows))


def write_report(inp: ReportInputs) -> ReportFiles:
    out = inp.results / "report"
    out.mkdir(parents=True, exist_ok=True)
    ctx = context(inp)
    md_path, html_path, pdf_path = out / "report.md", out / "report.html", out / "report.pdf"
    md_path.write_text(rd.render("report.md.j2", ctx))
    html_path.write_text(rd.render("report.html.j2", ctx))
    pdf_wall = pdf_cpu = 0.0
    if inp.pdf:
        t, c = time.perf_counter(), cpu_seconds()
        outcome = rd.print_pdf(html_path, pdf_path)
        pdf_wall, pdf_cpu = time.perf_counter() - t, cpu_seconds() - c
    else:  # an older PDF beside this HTML would describe another run
        pdf_path.unlink(missing_ok=True)
        outcome = rd.PdfOutcome(None, "PDF skipped: not requested")
    return ReportFiles(
        md_path,
        html_path,
        outcome.path,
        outcome.message,
        ctx["doc"].report_id,
        ctx["banner"].verdict,
        pdf_wall,
        pdf_cpu,
    )
