"""``hrc verify``: the CI gate (render check, sweep, requirements, goldens, report)."""

from __future__ import annotations

import argparse
from typing import Any

from generator.cli.common import report_missing, run_folder
from generator.cli.sweep import add_sweep_arguments
from generator.pipeline.records import property_error_line


def register(sub: Any) -> None:
    s = sub.add_parser("verify", help="CI gate: render check, sweep, requirements, report")
    add_sweep_arguments(s)
    s.add_argument(
        "--baseline",
        default=None,
        help="what 'results moved' compares with, as for hrc diff (default: the "
        "committed results, else the results folder's previous run)",
    )
    s.add_argument(
        "--no-prism-cross-check",
        action="store_true",
        help="with PRISM installed and no --engine, verify cross-checks every point "
        "of a float storm sweep against PRISM (engine both); this turns it off",
    )
    s.add_argument(
        "--convergence",
        action="store_true",
        help="also write results/tables/convergence.* (finite model vs the game as "
        "the grids refine), representations.* (every candidate "
        "representation's error and its cost to Storm), error_sources.* "
        "(how much of that error each ingredient causes) and belief_grid.* "
        "(how large a finite belief must be to follow the game); ~35 min the "
        "first time on 2 cores, cached",
    )
    s.add_argument(
        "--accept-inconclusive",
        action="store_true",
        help="INCONCLUSIVE requirement verdicts (margin inside the measured "
        "approximation error, engine undecided) do not fail the exit code; the "
        "report still shows them, marked accepted (docs/verdicts.md)",
    )
    s.set_defaults(func=run)


def gate_lines(res: Any) -> list[str]:
    """Coverage of the swept configurations, evidence from earlier runs that is not current,
    notes, and what moved against the baseline (top 10): the summary lines of issue 19."""
    out: list[str] = []
    if res.coverage is not None:
        cov = res.coverage
        n = len(cov.configurations)
        out.append(
            f"coverage: {n - len(cov.uncovered) - len(cov.out_of_scope)} of {n} swept "
            f"configurations covered by a requirement, {len(cov.out_of_scope)} out of "
            f"scope on purpose, {len(cov.uncovered)} uncovered"
        )
        out += [f"  {c.message()}" for c in cov.uncovered + cov.out_of_scope]
    out += [ev.line() for ev in res.evidence if ev.status != "CURRENT"]
    out += list(res.notes)
    if res.changes is not None and res.changes.moved:
        lines = res.changes.lines(top=10)
        out += [f"results moved: {lines[0]}", *lines[1:]]
    return out


def run(args: argparse.Namespace) -> int:
    # pandas, matplotlib and stormpy: only for this subcommand
    from generator.pipeline.verify import verify, verify_spec

    spec, _ = verify_spec(args.sweep_file, args.params)
    results, note = run_folder(spec, args.results)
    if note:
        print(note)
    res = verify(
        results=results,
        jobs=args.jobs,
        force=args.force,
        sweep_file=args.sweep_file,
        executor=args.executor,
        scheduler=args.scheduler,
        engine=args.engine,
        params_file=args.params,
        baseline=args.baseline,
        prism_cross_check=not args.no_prism_cross_check,
        convergence=args.convergence,
        budget=args.budget,
        reference=args.reference,
        accept_inconclusive=args.accept_inconclusive,
    )
    for p in res.stale:
        print(f"STALE {p}")
    if res.records:
        name = res.records[0].sweep
        report_missing(name, res.records, results / "records" / name)
    counts = res.counts()
    print(
        f"requirements: {counts['ERROR']} errors, {counts['PASS']} passed, {counts['FAIL']} "
        f"failed, {counts['INCONCLUSIVE']} inconclusive ({counts['accepted']} accepted), "
        f"{counts['XFAIL']} expected failures, {counts['XPASS']} unexpected passes (finite "
        f"model and game combined)"
    )
    for status in ("ERROR", "FAIL", "XPASS", "INCONCLUSIVE"):  # errors first
        for v in res.verdicts:
            if v.status == status:
                print(f"  {v.message()}")
    if res.game:
        g: dict[str, int] = {}
        for gv in res.game:
            g[gv.evidence.status] = g.get(gv.evidence.status, 0) + 1
        print(
            f"game (statistical model checking): {len(res.game)} verdicts, "
            + ", ".join(f"{n} {k}" for k, n in sorted(g.items()))
            + f" ({res.smc_seconds:.1f} s; {results / 'tables' / 'game_verdicts.md'})"
        )
    for line in gate_lines(res):
        print(line)
    gp = sum(g.passed for g in res.goldens)
    gf = sum(g.failed for g in res.goldens)
    gu = sum(g.unsupported for g in res.goldens)
    print(f"goldens: {gp} passed, {gf} failed, {gu} unsupported ({len(res.goldens)} property-file x model runs)")
    for g in res.goldens:
        for line in g.lines if g.failed else ():
            print(f"  {g.props} on {g.model}: {line}")
    print(
        f"approximation (finite model vs the paper's game): {len(res.deviations)} metrics "
        f"outside their bound (documented; the game gates), {len(res.approximation)} "
        f"evaluator/Storm disagreements "
        f"(results/tables/approximation_summary.md)"
    )
    for line in res.approximation[:10]:
        print(f"  FAIL {line}")
    print(f"paper Tables 3-5 sign agreement: {res.agreement[0]}/{res.agreement[1]} cells")
    errored = res.property_errors
    print(
        f"sweep: {len(res.records)} points, {len(res.sweep_errors)} failed"
        f"{property_error_line(errored)}; engines: {', '.join(res.engines)}"
    )
    for name, where in errored.items():
        print(f"  ERROR property {name} at {len(where)} point(s), e.g. {where[0][0]}: {where[0][1]}")
    print(res.cross_check.line())
    print(res.reference.line())
    print(
        f"report: {res.report.html} and {res.report.md} ({res.wall_seconds:.0f} s): "
        f"{res.report.verdict}, report id {res.report.report_id}"
    )
    print(res.report.pdf_message)
    print(phase_line(res.phases, res.wall_seconds))
    return res.exit_code


def phase_line(phases: Any, wall: float) -> str:
    """``time: sweep 14.2 s (cpu 27.5), goldens ...; total 41 s``: where verify's time went
    (CPU above wall: the phase used both cores; far below: the machine was busy)."""
    parts = [f"{p.name} {p.seconds:.1f} s (cpu {p.cpu_seconds:.1f})" for p in phases]
    return f"time: {', '.join(parts)}; total {wall:.0f} s"
