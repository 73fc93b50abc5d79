"""``hrc diff [BASELINE]``: what changed, per metric and point, old -> new and the relative
change, largest first (library side: :mod:`generator.pipeline.diff`)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from generator.paths import RESULTS


def register(sub: Any) -> None:
    s = sub.add_parser(
        "diff", help="what changed: per metric and point, old -> new and the relative change, largest first"
    )
    s.add_argument(
        "baseline",
        nargs="?",
        default=None,
        help="a metrics CSV, a results folder or a git revision (default: the "
        "committed version of the current metrics.csv, HEAD)",
    )
    s.add_argument(
        "--results", type=Path, default=None, help="results folder holding the current tables (default results/)"
    )
    s.add_argument("--top", type=int, default=None, help="show only the N largest changes")
    fmt = s.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="the change table as CSV")
    fmt.add_argument("--json", action="store_true", help="the change table as JSON")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from generator.pipeline.diff import diff_metrics  # pandas: only for this subcommand

    d = diff_metrics(args.baseline, (args.results or RESULTS) / "tables" / "metrics.csv")
    if args.csv:
        d.frame().to_csv(sys.stdout, index=False, float_format="%.10g")
    elif args.json:
        print(
            json.dumps(
                {
                    "baseline": d.baseline,
                    "current": d.current,
                    "points_compared": d.points_compared,
                    "inputs": list(d.input_changes),
                    "added_points": list(d.added_points),
                    "added_metrics": list(d.added_metrics),
                    "removed_metrics": list(d.removed_metrics),
                    "removed_points": list(d.removed_points),
                    "changes": json.loads(d.frame().to_json(orient="records")),
                },
                indent=2,
            )
        )
    else:
        print("\n".join(d.lines(top=args.top)))
    return 0
