"""``hrc figures [SWEEP]``: the model figures and, from a sweep's records (default: the
paper's), the result figures, into its figures folder."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.cli.common import params_arg
from generator.model.params import load_params
from generator.paths import sweep_results
from generator.pipeline.sweep import load_records, load_sweep


def register(sub: Any) -> None:
    s = sub.add_parser("figures", help="draw results/figures")
    s.add_argument(
        "sweep_file", nargs="?", type=Path, default=None, help="the sweep whose records to read (default: the paper's)"
    )
    s.add_argument(
        "--results", type=Path, default=None, help="default: the sweep's folder (results/, results/<sweep name>/)"
    )
    params_arg(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # pandas and matplotlib: only for this subcommand
    from generator.pipeline.collate import records_frame
    from generator.pipeline.figures import model_figures, result_figures

    params = load_params(args.params)
    spec = load_sweep(args.sweep_file)
    results = sweep_results(spec.name, spec.source, args.results)
    out = results / "figures"
    paths = list(model_figures(params, out))
    df = records_frame(load_records(results, spec.name, spec))
    if not df.empty:
        paths += result_figures(df, out, params.accuracy_requirement)
    print(f"{len(paths)} figure files written to {out}")
    return 0
