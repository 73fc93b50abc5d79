"""`make bench`, part 1c: the paper sweep through the forward engine (--engine forward) for
each fatigue representation and estimator resolution, 2 jobs, every point recomputed in
this run: seconds, the chain's states per round, and how many of the sweep's properties
it answers (the rest, the questions, are UNSUPPORTED by that engine and need Storm).
Measurements only, nothing asserted; the Storm cost of the same representations is in
results/tables/representations.md (`hrc verify --convergence`)."""

from __future__ import annotations

__all__ = ["REPRESENTATIONS", "forward_cost"]

import dataclasses
import tempfile
import time
from pathlib import Path

import pandas as pd

from generator.pipeline.sweep import load_sweep, run_sweep

REPRESENTATIONS = (("levels", 1), ("spells", 1), ("spells", 2))


def forward_cost(*, quick: bool = False, jobs: int = 2) -> pd.DataFrame:
    base = load_sweep(None)
    if quick:
        base = dataclasses.replace(base, robots=base.robots[:1], design_mixes=base.design_mixes[:1])
    rows = []
    for fatigue, r in REPRESENTATIONS:
        spec = dataclasses.replace(
            base, engine="forward", overrides=(("estimator.resolution", (r,)), ("fatigue.model", (fatigue,)))
        )
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            recs = run_sweep(spec, results=Path(d) / "res", jobs=jobs, force=True, progress=False)
            seconds = time.perf_counter() - t0
        runs = [x.run for x in recs if x.ok]
        answered = [sum(res.error is None for res in run.results) for run in runs]
        rows.append(
            {
                "fatigue": fatigue,
                "resolution": r,
                "points": len(recs),
                "jobs": jobs,
                "seconds": seconds,
                "states_per_round": max((run.states or 0) for run in runs) if runs else 0,
                "properties": len(runs[0].results) if runs else 0,
                "answered": min(answered) if answered else 0,
                "errors": sum(not x.ok for x in recs),
            }
        )
    return pd.DataFrame(rows)
