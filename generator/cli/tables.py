"""``hrc tables [SWEEP]``: collate the newest records of a sweep (default: the paper's) into
its tables folder (results/tables, or results/<sweep name>/tables)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.paths import sweep_results
from generator.pipeline.sweep import load_records, load_sweep


def register(sub: Any) -> None:
    s = sub.add_parser("tables", help="collate results/records into results/tables")
    s.add_argument(
        "sweep_file", nargs="?", type=Path, default=None, help="the sweep whose records to read (default: the paper's)"
    )
    s.add_argument(
        "--results", type=Path, default=None, help="default: the sweep's folder (results/, results/<sweep name>/)"
    )
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # pandas: only for this subcommand
    from generator.pipeline.collate import sweep_defaults, write_tables

    spec = load_sweep(args.sweep_file)
    results = sweep_results(spec.name, spec.source, args.results)
    paths = write_tables(load_records(results, spec.name, spec), results, sweep_defaults(spec))
    print(f"{len(paths)} tables written to {results / 'tables'}")
    return 0 if paths else 1
