"""``hrc figures``: the model figures and, from the paper sweep's records, the result figures."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.cli.common import params_arg
from generator.model.params import load_params
from generator.paths import RESULTS
from generator.pipeline.sweep import load_records, load_sweep


def register(sub: Any) -> None:
    s = sub.add_parser("figures", help="draw results/figures")
    s.add_argument("--results", type=Path, default=None)
    params_arg(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # pandas and matplotlib: only for this subcommand
    from generator.pipeline.collate import records_frame
    from generator.pipeline.figures import model_figures, result_figures

    params = load_params(args.params)
    results = args.results or RESULTS
    out = results / "figures"
    paths = list(model_figures(params, out))
    spec = load_sweep(None)
    df = records_frame(load_records(results, spec.name, spec))
    if not df.empty:
        paths += result_figures(df, out, params.accuracy_requirement)
    print(f"{len(paths)} figure files written to {out}")
    return 0
