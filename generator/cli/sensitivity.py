"""``hrc sensitivity``: tornado figures and tables of a one-at-a-time sweep's records
(run ``hrc sweep generator/config/sweep_sensitivity.toml``, which writes results/sensitivity/,
first)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.paths import RESULTS, SENSITIVITY_SWEEP


def register(sub: Any) -> None:
    s = sub.add_parser(
        "sensitivity",
        help="tornado figures of a one-at-a-time sweep (after hrc sweep .../sweep_sensitivity.toml)",
        description=__doc__,
    )
    s.add_argument("sweep_file", nargs="?", type=Path, default=SENSITIVITY_SWEEP)
    s.add_argument(
        "--results",
        type=Path,
        default=RESULTS / "sensitivity",
        help="the results directory the sweep wrote (default results/sensitivity)",
    )
    s.add_argument("--out", type=Path, default=None, help="default: --results")
    s.add_argument(
        "--metric",
        action="append",
        default=None,
        help="metric (property name), repeatable; default: the study's (efficiency, mean fatigue)",
    )
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from generator.studies.sensitivity import sensitivity_from_sweep  # matplotlib: only here

    res = sensitivity_from_sweep(args.sweep_file, results=args.results, out=args.out, metrics=args.metric)
    print(
        f"sensitivity: {res.points_found} of {res.points_wanted} points; wrote " + ", ".join(str(p) for p in res.paths)
    )
    return 0
