"""``hrc tables``: collate the newest records of the paper sweep into results/tables."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.paths import RESULTS
from generator.pipeline.sweep import load_records, load_sweep


def register(sub: Any) -> None:
    s = sub.add_parser("tables", help="collate results/records into results/tables")
    s.add_argument("--results", type=Path, default=None)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from generator.pipeline.collate import write_tables  # pandas: only for this subcommand

    spec = load_sweep(None)
    results = args.results or RESULTS
    paths = write_tables(load_records(results, spec.name, spec), results)
    print(f"{len(paths)} tables written to {results / 'tables'}")
    return 0 if paths else 1
