"""``hrc calibrate [calibration.toml]``: fit the [chosen] parameters to the paper's Tables 3-5
(generator/studies/calibrate/); writes the calibrated parameter file and results/calibration/.
Rerunning resumes from the cached sweep records."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from generator.pipeline.executors import EXECUTORS


def register(sub: Any) -> None:
    s = sub.add_parser(
        "calibrate",
        help="fit the paper-silent parameters to the paper's Tables 3-5 (results/calibration/)",
        description=__doc__,
    )
    s.add_argument(
        "calibration_file",
        nargs="?",
        type=Path,
        default=None,
        help="calibration file (default generator/config/calibration.toml)",
    )
    s.add_argument("--jobs", type=int, default=2, help="worker processes per batch of points")
    s.add_argument(
        "--executor",
        choices=list(EXECUTORS),
        default="local",
        help="local processes (default) or a dask.distributed cluster",
    )
    s.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="with --executor dask: a running scheduler (default: a LocalCluster)",
    )
    s.add_argument("--out", type=Path, default=None, help="results folder (default results/calibration)")
    s.add_argument(
        "--params-out",
        type=Path,
        default=None,
        help="calibrated parameter file (default generator/config/paper_calibrated.toml)",
    )
    s.add_argument("--force", action="store_true", help="recompute cached points")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # scipy, pandas, matplotlib and stormpy: only for this subcommand
    from generator.studies.calibrate import calibrate

    res = calibrate(
        args.calibration_file,
        out=args.out,
        params_out=args.params_out,
        jobs=args.jobs,
        executor=args.executor,
        scheduler=args.scheduler,
        force=args.force,
        progress=not args.no_progress,
    )
    d, b, n = res.default.score, res.best.score, res.n_cells
    print(
        f"calibrate: {len(res.evaluations)} evaluations ({res.points_run} points checked, "
        f"{res.points_cached} from the cache) in {res.wall_seconds:.0f} s"
    )
    print(f"sign agreement: default {d.signs}/{n}, calibrated {b.signs}/{n}")
    print(f"median |ln(ours/paper)|: default {d.median_abs_log:.3f}, calibrated {b.median_abs_log:.3f}")
    print(f"wrote {res.params_file} and " + ", ".join(str(p) for p in res.paths))
    return 0
