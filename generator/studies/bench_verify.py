"""`make bench`, verify part (printed, never asserted): ``make verify``'s phases, fresh.

verify of the paper sweep into a temporary results folder (every record computed; the
approximation table's simulation cache, results/cache/model_error, as found), with the
PRISM cross-check when PRISM is installed: each phase's wall and CPU seconds
(:class:`~generator.pipeline.timing.Phase`), and the run's total."""

from __future__ import annotations

__all__ = ["verify_lines", "verify_phases"]

import tempfile
from pathlib import Path

import pandas as pd

from generator.engines.prism import PrismEngine
from generator.pipeline.verify import verify


def verify_phases(*, quick: bool = False, jobs: int = 2) -> pd.DataFrame:
    """One row per phase (``phase``, ``seconds``, ``cpu_seconds``, ``note``) and a total row;
    one row saying why with ``quick``."""
    if quick:
        return pd.DataFrame(
            [
                {
                    "phase": "verify",
                    "seconds": None,
                    "cpu_seconds": None,
                    "note": "skipped with --quick (the paper sweep, fresh: minutes)",
                }
            ]
        )
    prism = PrismEngine().available()
    with tempfile.TemporaryDirectory(prefix="hrc-bench-verify-") as d:
        res = verify(results=Path(d), jobs=jobs, progress=False, prism_cross_check=prism)
    note = (
        f"{len(res.records)} points, {jobs} jobs, engine {res.engine}"
        f"{'' if prism else ' (PRISM not installed: no cross-check)'}, exit {res.exit_code}"
    )
    rows = [{"phase": p.name, "seconds": p.seconds, "cpu_seconds": p.cpu_seconds, "note": ""} for p in res.phases]
    rows.append(
        {
            "phase": "total",
            "seconds": res.wall_seconds,
            "cpu_seconds": sum(p.cpu_seconds for p in res.phases),
            "note": note,
        }
    )
    return pd.DataFrame(rows)


def verify_lines(frame: pd.DataFrame) -> list[str]:
    """The printed lines of :func:`verify_phases` (cli/bench prints them)."""
    out = []
    for _, r in frame.iterrows():
        if r["seconds"] is None or pd.isna(r["seconds"]):
            out.append(f"   {r['phase']}: {r['note']}")
        else:
            extra = f" ({r['note']})" if r["note"] else ""
            out.append(f"   {r['phase']:13s} {r['seconds']:6.1f} s wall, {r['cpu_seconds']:6.1f} s CPU{extra}")
    return out
