"""Arguments and output helpers shared by several subcommands."""

from __future__ import annotations

__all__ = ["params_arg", "report_missing", "run_folder", "warn"]

import argparse
import sys
from pathlib import Path
from typing import Sequence

from generator.model.params import load_params
from generator.paths import DEFAULT_PARAMS, sweep_results
from generator.pipeline.records import Record
from generator.pipeline.sweep import SweepSpec


def params_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--params", type=Path, default=DEFAULT_PARAMS, help=f"parameter file (default {DEFAULT_PARAMS.name})"
    )


def warn(message: str) -> None:
    print(message, file=sys.stderr)


def report_missing(name: str, records: Sequence[Record], out_dir: Path) -> None:
    """On stderr: the points of a sweep whose task never finished (no record was written)."""
    missing = [r for r in records if r.missing]
    if not missing:
        return
    warn(
        f"sweep {name}: {len(missing)} of {len(records)} point(s) missing (their task "
        f"failed permanently; the {len(records) - len(missing)} finished records are "
        f"kept in {out_dir}):"
    )
    for r in missing:
        warn(f"  MISSING {r.label}: {r.error}")


def run_folder(spec: SweepSpec, results: Path | None) -> tuple[Path, str]:
    """Where ``hrc sweep`` / ``hrc verify`` write: ``--results`` when given; else the
    sweep's folder (results/ for the paper sweep) if it holds the results of the same
    inputs (parameter file, sweep file, property files), else a folder of their own,
    results/runs/<sweep>-<digest>/ (pipeline/evidence.py). The line says which and why."""
    # pandas (pipeline/evidence.py): only when a sweep runs, not at every hrc start-up
    from generator.pipeline.evidence import results_folder, run_inputs

    default = sweep_results(spec.name, spec.source, results)
    inputs = run_inputs(
        spec.params_file, load_params(spec.params_file).digest(), (), files=(spec.source, *spec.property_files)
    )
    return results_folder(default, inputs, spec.name, results)
