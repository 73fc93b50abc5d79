"""``hrc check MODEL PROPS``: check any PRISM model against a property file.

    hrc check MODEL PROPS [--const SPEC] [--engine storm|prism|both] [--exact]
              [--prop NAME ...] [--json] [--export results.csv] [--test] [--strict]
              [--tol 1e-5] [--no-args-file] [--parametric NAMES] [--explain]

Prints a table property × constants → value (exact fractions with ``--exact``).
``--export`` writes PRISM's CSV results layout (as ``prism -exportresults F:csv``).
``--test`` works like ``prism -test``: every applicable ``// RESULT`` annotation is checked
(relative tolerance ``--tol``) and reported as one ``PASS``/``FAIL``/``UNSUPPORTED`` line; the
last line is ``N passed, N failed, N unsupported``. A ``PROPS.args`` file beside the property
file (one run's PRISM options per line: ``-const``, ``-exact``, ``-dtmc``...) makes one run per
line (unless ``--const`` is given, which replaces those runs). Each property is checked on its own: one that cannot be parsed or answered is reported
and the others still run.

``--explain`` checks nothing: it prints, per property, how the sweep runner's Storm fast path
answers it on this model -- on the compact form (the translation and its rule) or on the full
model (the reason), batched in one pass or by Storm per property (the reason).

Exit codes: 0 nothing failed; 1 a test FAILed, the engines disagree, or a property errored
(with ``--test`` too: an unexpected error such as a misspelt label is a failure, only an
engine's ``UNSUPPORTED`` is not); ``--strict`` also 1 on any unsupported property; 2 bad input
(one ``hrc check: error: ...`` line on stderr), including models PRISM rejects (undeclared
identifiers, probabilities that do not sum to one), in PRISM's words whatever the engine.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from generator.cli.sweep import budget_arg
from generator.errors import HrcError
from generator.pipeline.check import CheckRequest, explain_request, run_request
from generator.pipeline.check_output import error_lines, format_json, format_text, results_csv
from generator.tolerances import RESULT_REL_TOL


def add_check_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, help="PRISM model file (.pm, .nm, .sm, .pomdp, ...)")
    parser.add_argument("props", type=Path, help="PRISM property file")
    parser.add_argument(
        "--const",
        action="append",
        default=[],
        metavar="SPEC",
        help="undefined constants, PRISM syntax: N=3,p=0.1:0.1:0.9,T=0:4 (repeatable)",
    )
    parser.add_argument(
        "--engine",
        choices=("storm", "prism", "both"),
        default="storm",
        help="model checker (both: run both and cross-check)",
    )
    parser.add_argument("--exact", action="store_true", help="exact rational arithmetic; fractions in the output")
    parser.add_argument(
        "--prop",
        action="append",
        default=[],
        metavar="NAME",
        help="check only these properties (name or 1-based index; repeatable or comma-separated)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    parser.add_argument("--export", type=Path, metavar="results.csv", help="write results in PRISM's CSV layout")
    parser.add_argument("--test", action="store_true", help="check the // RESULT annotations, like prism -test")
    parser.add_argument("--strict", action="store_true", help="exit 1 also when a property is unsupported")
    parser.add_argument(
        "--no-args-file", action="store_true", help="with --test: ignore a PROPS.args file beside the property file"
    )
    parser.add_argument(
        "--tol",
        type=float,
        default=RESULT_REL_TOL,
        help="relative tolerance for --test and cross-checks (default 1e-5)",
    )
    parser.add_argument(
        "--explain",
        action="store_true",
        help="print, per property, how the sweep runner answers it on this model (compact "
        "form or full model, batched or by Storm per property) and why; checks nothing",
    )
    parser.add_argument(
        "--parametric",
        metavar="NAMES",
        default=None,
        help="leave these double constants open (comma-separated, e.g. p) and print "
        "exact rational functions of them (stormpy's parametric engine; small models)",
    )
    parser.add_argument(
        "--pomdp-resolution",
        type=int,
        default=16,
        metavar="N",
        help="POMDPs: refine Storm's belief discretisation (resolution 2, 4, ...) up to N while "
        "its bound and the unfolding bound differ (default 16)",
    )
    budget_arg(parser)


def _request(args: argparse.Namespace) -> CheckRequest:
    names = tuple(n.strip() for item in args.prop for n in item.split(",") if n.strip())
    parametric = tuple(n.strip() for n in (args.parametric or "").split(",") if n.strip())
    return CheckRequest(
        model=args.model,
        props=args.props,
        const=tuple(args.const),
        engine=args.engine,
        exact=args.exact,
        prop_names=names,
        test=args.test,
        tol=args.tol,
        parametric=parametric,
        use_args_file=not getattr(args, "no_args_file", False),
        budget=getattr(args, "budget", None),
        pomdp_max_resolution=getattr(args, "pomdp_resolution", 16),
    )


def run_check(args: argparse.Namespace) -> int:
    """Run ``hrc check`` with parsed arguments; returns the exit code (never exits)."""
    try:
        if getattr(args, "explain", False):
            for name, how in explain_request(_request(args)):
                sys.stdout.write(f"{name}: {how}\n")
            return 0
        report = run_request(_request(args))
        if args.export is not None:
            first = report.configs[0]
            primary = next(iter(first.runs_by_engine.values()))
            try:
                args.export.write_text(
                    results_csv(properties=first.properties, runs=primary, exact=first.options.exact), encoding="utf-8"
                )
            except OSError as exc:
                raise HrcError(f"--export {args.export}: cannot write: {exc}") from None
    except HrcError as exc:
        sys.stderr.write(f"hrc check: error: {' '.join(str(exc).split())}\n")
        return 2
    sys.stdout.write(format_json(report) if args.json else format_text(report))
    for line in error_lines(report):
        sys.stderr.write(line + "\n")
    return report.exit_code(strict=getattr(args, "strict", False))


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add ``hrc check`` to the ``hrc`` subcommands."""
    s = sub.add_parser("check", help="check any PRISM model against a property file")
    add_check_arguments(s)
    s.set_defaults(func=run_check)
