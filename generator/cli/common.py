"""Arguments and output helpers shared by several subcommands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from generator.paths import DEFAULT_PARAMS
from generator.pipeline.records import Record


def params_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS,
                   help=f"parameter file (default {DEFAULT_PARAMS.name})")


def warn(message: str) -> None:
    print(message, file=sys.stderr)


def report_missing(name: str, records: Sequence[Record], out_dir: Path) -> None:
    """On stderr: the points of a sweep whose task never finished (no record was written)."""
    missing = [r for r in records if r.missing]
    if not missing:
        return
    warn(f"sweep {name}: {len(missing)} of {len(records)} point(s) missing (their task "
         f"failed permanently; the {len(records) - len(missing)} finished records are "
         f"kept in {out_dir}):")
    for r in missing:
        warn(f"  MISSING {r.label}: {r.error}")
