"""``hrc sweep``: run a sweep (default: the paper's), then write its tables and figures."""

from __future__ import annotations

__all__ = ["add_sweep_arguments", "budget_arg", "register", "run"]

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from generator.cli.common import report_missing, run_folder
from generator.model.params import load_params
from generator.pipeline.executors import EXECUTORS
from generator.pipeline.records import property_error_line, property_errors
from generator.pipeline.sweep import ENGINES, REFERENCE_MODES, load_sweep, run_sweep, with_engine
from generator.pipeline.validate import validate_sweep
from generator.tolerances import ENGINE_TIME_BUDGET


def add_sweep_arguments(s: argparse.ArgumentParser) -> None:
    """The arguments ``hrc sweep`` and ``hrc verify`` share."""
    s.add_argument("sweep_file", nargs="?", type=Path, default=None)
    s.add_argument(
        "--engine",
        choices=list(ENGINES),
        default=None,
        help="storm (sound numerics), prism (CLI), both (storm and prism, cross-checked), sim "
        "(statistical estimates), forward (the finite chain's end-of-game values by "
        "forward propagation: fast, floating point, library shapes only). One rule: given, it overrides the sweep file's "
        "`engine`; not given, the file's `engine` is used (storm if the file names none)",
    )
    s.add_argument("--jobs", type=int, default=2)
    s.add_argument("--force", action="store_true", help="recompute cached points")
    s.add_argument(
        "--results",
        type=Path,
        default=None,
        help="results directory (default: results/ for the paper sweep, results/<sweep name>/ for any other)",
    )
    s.add_argument(
        "--executor",
        choices=list(EXECUTORS),
        default="local",
        help="where points run: local processes (--jobs of them, default) or "
        "a dask.distributed cluster (needs the [cluster] extra)",
    )
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="with --executor dask: address of a running Dask scheduler, e.g. "
        "tcp://HOST:8786 (workers must see --results at the same path); "
        "default: a LocalCluster of --jobs worker processes",
    )
    s.add_argument(
        "--params", type=Path, default=None, help="parameter file (default: the sweep file's [sweep] params)"
    )
    budget_arg(s)
    s.add_argument(
        "--reference",
        choices=list(REFERENCE_MODES),
        default=None,
        help="batched values Storm's per-property engine checks again on the same model: none, "
        f"sample (1 in {REFERENCE_MODES['sample']} of each point's, rotating over the points) or all "
        "(default: the sweep file's [sweep] reference, else sample for engine both and hrc verify, "
        "none otherwise)",
    )


def budget_arg(s: argparse.ArgumentParser) -> None:
    s.add_argument(
        "--budget",
        type=_seconds,
        default=None,
        metavar="SECONDS",
        help="time an engine may spend on one property before it is given up as "
        f"timed out (default: the sweep file's [sweep] budget, else "
        f"{ENGINE_TIME_BUDGET:g} s; PRISM is killed at it, stormpy is checked "
        "between properties)",
    )


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected seconds > 0, got {text!r}")
    return v


def timed_out(records: Any) -> dict[str, list[str]]:
    """Property name -> labels of the points where it ran out of its time budget."""
    out: dict[str, list[str]] = {}
    for rec in records:
        for run in rec.runs[:1]:
            for r in run.results:
                if r.timed_out:
                    out.setdefault(r.name.removesuffix("__value"), []).append(rec.label)
    return out


def register(sub: Any) -> None:
    s = sub.add_parser("sweep", help="run a sweep (default: the paper's)")
    add_sweep_arguments(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # pandas and matplotlib load only when a sweep runs, not at every hrc start-up
    from generator.pipeline.collate import records_frame, sweep_defaults, swept_parameters, write_tables
    from generator.pipeline.evidence import run_inputs, write_inputs
    from generator.pipeline.figures import model_figures, parameter_figure, result_figures

    spec = load_sweep(args.sweep_file)
    spec = with_engine(spec, args.engine)
    if args.params is not None:  # --params FILE
        spec = dataclasses.replace(spec, params_file=args.params.resolve())
    if args.budget is not None:  # --budget SECONDS
        spec = dataclasses.replace(spec, budget=args.budget)
    if args.reference is not None:  # --reference none|sample|all
        spec = dataclasses.replace(spec, reference=args.reference)
    params = load_params(spec.params_file)  # a bad file fails before the sweep
    validate_sweep(spec)  # robots, overrides, every property: before the first point
    results, note = run_folder(spec, args.results)
    if note:
        print(note)
    t0 = time.perf_counter()
    records = run_sweep(
        spec, results=results, jobs=args.jobs, force=args.force, executor=args.executor, scheduler=args.scheduler
    )
    wall = time.perf_counter() - t0
    out_dir = results / "records" / spec.name
    report_missing(spec.name, records, out_dir)
    errors = [r for r in records if not r.ok]
    missing = [r for r in errors if r.missing]
    cached = sum(1 for r in records if r.cached)
    where = "" if args.executor == "local" else f" on dask ({args.scheduler or f'LocalCluster of {args.jobs} workers'})"
    errored = property_errors(records)
    print(
        f"sweep {spec.name}: {len(records)} points ({cached} cached, {len(errors)} failed"
        + (f", {len(missing)} of them missing, listed above" if missing else "")
        + f"{property_error_line(errored)}) in {wall:.1f} s{where}; records in {out_dir}"
    )
    for r in errors:
        if not r.missing:
            print(f"  FAILED {r.label}: {r.error}")
    for name, where_ in errored.items():
        print(f"  ERROR property {name} at {len(where_)} point(s), e.g. {where_[0][0]}: {where_[0][1]}")
    late = timed_out(records)
    for name, labels in late.items():
        print(
            f"  TIMED OUT property {name} at {len(labels)} point(s), e.g. {labels[0]} "
            f"(budget {spec.budget:g} s per property; undecided: a rerun with a larger "
            "--budget recomputes these points only)"
        )
    defaults = sweep_defaults(spec)
    paths = write_tables(records, results, defaults)
    inputs = run_inputs(spec.params_file, params.digest(), records, files=(spec.source, *spec.property_files))
    if paths:
        write_inputs(results / "tables", inputs)  # what the tables were computed from
    print(f"tables: {results / 'tables'} ({len(paths)} files)")
    df = records_frame(records, defaults)
    if not df.empty and {"trust_end", "efficiency", "fatigue_end", "accuracy"} <= set(df.columns):
        try:
            figs = model_figures(params, results / "figures") + result_figures(
                df, results / "figures", params.accuracy_requirement
            )
            print(f"figures: {results / 'figures'} ({len(figs)} files)")
        except ValueError as exc:  # e.g. several design mixes per (robot, strategy, p)
            print(f"figures: Figs. 11-14 not drawn for this sweep ({exc})")
        swept = swept_parameters(df)
        if len(swept) == 1:  # value vs the swept parameter, per strategy
            figs = parameter_figure(df, swept[0], results / "figures")
            print(f"figures: {figs[0]} (across {swept[0]})")
        write_inputs(results / "figures", inputs)
    return 1 if errors or errored else 0
