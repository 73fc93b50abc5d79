"""`make bench`, part 1d: the batched Storm engine (engines/batched/, issue 28), every number
measured in this run, every point recomputed:

* the paper sweep (levels, 1 job, all its properties) against the bare stormpy build of the
  same compact models (parse, set constants, build with the same translated properties; no
  check): the floor of any engine that answers from Storm's model;
* the same sweep with a held-out property file added (properties/held_out/safety.props),
  1 job: the cost of a user's questions;
* the paper sweep with ``fatigue.model = "spells"`` and the paper's own property files (no
  questions), 2 jobs;
* one spells point's compact model (656k states) built by Storm and by engines/batched/
  direct.py, no properties: what the spells sweep's builds cost either way.

Each row has the wall seconds, the CPU seconds (this process and the sweep's worker
processes: load-independent, so their ratios are the ones to compare on a shared machine)
and the 1-minute load average when the row finished. Measurements only, nothing asserted.
"""

from __future__ import annotations

__all__ = ["HELD_OUT", "PAPER_FILES", "batched_cost"]

import dataclasses
import os
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

from generator.model.game import build_tables
from generator.paths import PROPERTIES
from generator.pipeline.sweep import (
    SweepSpec,
    compact_model_for,
    load_sweep,
    model_text_for,
    params_for,
    points,
    run_sweep,
    value_properties,
)
from generator.props.files import read_properties
from generator.studies.fastpath import compact_text

HELD_OUT = PROPERTIES / "held_out" / "safety.props"
PAPER_FILES = ("trust.props", "efficiency.props", "fatigue.props", "accuracy.props", "requirements.props")


def _cpu() -> float:
    """CPU seconds of this process and of its finished (waited-for) child processes."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _bare_build(spec: SweepSpec) -> dict[str, float]:
    """Wall and CPU seconds to parse, instantiate and build every point's compact model with
    stormpy, with the point's translated properties (so that Storm builds their labels and
    rewards)."""
    # stormpy: heavy, and only this measurement needs it directly
    import stormpy

    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
    props = [p for f in spec.property_files for p in read_properties(path=f)]
    texts = [p.text for p in props + value_properties(props)]
    total = cpu = 0.0
    for pt in points(spec):
        tables = build_tables(params_for(spec, pt), pt.robot)
        _, full_text = model_text_for(spec, pt, tables)
        compact = compact_model_for(pt, tables)
        ctexts = [compact_text(t, compact.horizon, full_text) for t in texts]
        t0, c0 = time.perf_counter(), _cpu()
        prog = stormpy.parse_prism_program(str(compact.path))
        prog, _ = stormpy.instantiate_constants(prog, f"x={pt.x},p={pt.p}")
        stormpy.build_model(prog, stormpy.parse_properties(";\n".join(ctexts), prog))
        total += time.perf_counter() - t0
        cpu += _cpu() - c0
    return {"seconds": total, "cpu_seconds": cpu, "load_1min": os.getloadavg()[0]}


def _spells_builds(spec: SweepSpec) -> list[dict[str, Any]]:
    """Storm's build and direct.py's of the first point's compact model (no properties)."""
    # stormpy and the builder: heavy, and only this measurement calls them directly
    import stormpy

    from generator.engines.batched import direct

    pt = points(spec)[0]
    compact = compact_model_for(pt, build_tables(params_for(spec, pt), pt.robot))
    prog = stormpy.parse_prism_program(str(compact.path))
    prog, _ = stormpy.instantiate_constants(prog, f"x={pt.x},p={pt.p}")
    out = []
    for run, build in (
        ("spells point: Storm's build", lambda: stormpy.build_model(prog).nr_states),
        ("spells point: direct.py's build", lambda: direct.build_program(stormpy, prog, compact.text, {}).states),
    ):
        t0, c0 = time.perf_counter(), _cpu()
        states = build()
        out.append(
            {
                "run": run,
                "points": 1,
                "jobs": 1,
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": _cpu() - c0,
                "load_1min": os.getloadavg()[0],
                "states": states,
            }
        )
    return out


def _sweep(spec: SweepSpec, jobs: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as d:
        t0, c0 = time.perf_counter(), _cpu()
        recs = run_sweep(spec, results=Path(d), jobs=jobs, force=True, progress=False)
        seconds, cpu = time.perf_counter() - t0, _cpu() - c0
    runs = [r.run for r in recs if r.ok]
    results = [x for run in runs for x in run.results]
    return {
        "points": len(recs),
        "jobs": jobs,
        "seconds": seconds,
        "cpu_seconds": cpu,
        "load_1min": os.getloadavg()[0],
        "properties": len(runs[0].results) if runs else 0,
        "errors": sum(not r.ok for r in recs) + sum(x.error is not None for x in results),
        "batched": sum("batched" in (x.note or "") and "per property" not in (x.note or "") for x in results),
        "full_model_builds": sum(any("full form" in n and "not built" not in n for n in run.notes) for run in runs),
    }


def batched_cost(*, quick: bool = False, spells: bool = True) -> pd.DataFrame:
    spec = load_sweep(None)
    if quick:
        spec = dataclasses.replace(spec, robots=spec.robots[:1], design_mixes=spec.design_mixes[:1])
    held = dataclasses.replace(spec, property_files=spec.property_files + (HELD_OUT,))
    rows = [
        {
            "run": "bare stormpy build (compact models)",
            "points": len(points(spec)),
            "jobs": 1,
            **_bare_build(spec),
        }
    ]
    rows.append({"run": "paper sweep (levels)", **_sweep(spec, 1)})
    rows.append({"run": "paper sweep + held-out file", **_sweep(held, 1)})
    if spells:
        sp = dataclasses.replace(
            spec,
            property_files=tuple(f for f in spec.property_files if f.name in PAPER_FILES),
            overrides=spec.overrides + (("fatigue.model", ("spells",)),),
        )
        rows.append({"run": "paper sweep (spells, paper properties)", **_sweep(sp, 2)})
        rows += _spells_builds(sp)
    df = pd.DataFrame(rows)
    df["ratio_to_bare_build"] = df["seconds"] / df["seconds"].iloc[0]
    df["ratio_to_paper_sweep"] = df["seconds"] / df["seconds"].iloc[1]
    df["cpu_ratio_to_bare_build"] = df["cpu_seconds"] / df["cpu_seconds"].iloc[0]
    df["cpu_ratio_to_paper_sweep"] = df["cpu_seconds"] / df["cpu_seconds"].iloc[1]
    return df
