"""`make bench`, PRISM part (printed, never asserted): three ratios to the runner, measured
in the same run as the runner's own time.

a. the paper sweep through the PRISM CLI on the same model files (the compact DTMCs) and
   the same properties (translated exactly as the runner translates them): one PRISM call
   per model file, ``-const x=0:2,p=<mix>`` (PRISM's own way of sweeping a constant);
   ratio = PRISM wall time / runner wall time (1 job) for the whole sweep;
b. PRISM on the full 100-round DTMC (``models/hrc_high_p0.5.pm``, untranslated properties)
   for one point (high robot, x=2, p=0.5); ratio = PRISM / runner on that point;
c. PRISM's simulator (``-sim -simmethod ci``, 10,000 paths, confidence 0.99: the paper's
   statistical method) for the paper's four queries (efficiency, accuracy, final trust,
   final fatigue) on the full model at the same point; ratio = PRISM / runner on that point.

PRISM's settings are the engine's defaults (:class:`~generator.engines.prism.PrismEngine`:
explicit engine, -relative -epsilon 1e-10), so the numbers are those the cross-check uses.
"""

from __future__ import annotations

__all__ = ["ONE_POINT", "PAPER_QUERIES", "SIM_PATHS", "prism_bench", "prism_lines"]

import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

from generator.engines.compact import plan
from generator.engines.prism import PrismEngine
from generator.model.game import build_tables
from generator.pipeline.records import Point
from generator.pipeline.sweep import (
    SweepSpec,
    compact_model_for,
    model_text_for,
    params_for,
    points,
    run_point,
    value_properties,
)
from generator.props.files import NamedProperty, read_properties

ONE_POINT = Point("high", 0.5, 2, 0.5)
PAPER_QUERIES = ("efficiency", "accuracy", "trust_end", "fatigue_end")
SIM_PATHS = 10_000


def _properties(spec: SweepSpec) -> list[NamedProperty]:
    props = [p for f in spec.property_files for p in read_properties(path=f)]
    return props + value_properties(props)


def _prism_sweep(
    spec: SweepSpec, prism: PrismEngine, props: list[NamedProperty], *, per_point: bool = False
) -> tuple[float, int, int, int]:
    """(seconds, PRISM calls, points, properties per point): every point of ``spec`` on its
    compact model file, one call per model file (``-const x=0:2``, what verify's cross-check
    does) or, ``per_point``, one call per point (what a sweep did before)."""
    groups: dict[Path, tuple[list[dict[str, Any]], list[NamedProperty]]] = {}
    for pt in points(spec):
        tables = build_tables(params_for(spec, pt), pt.robot)
        _, full_text = model_text_for(spec, pt, tables)
        compact = compact_model_for(pt, tables)
        # the runner's translations (a complement 1 - F costs what F costs: PRISM checks the F)
        translated = [
            dataclasses.replace(p, text=t.text, declarations=())
            for p in props
            if (t := plan(p.text, full_text, compact.text, horizon=compact.horizon)) is not None
        ]
        bindings, _ = groups.setdefault(compact.path, ([], translated))
        bindings.append({"x": pt.x, "p": pt.p})
    t0 = time.perf_counter()
    n = 0
    calls = 0
    for path, (bindings, translated) in groups.items():
        for group in [[b] for b in bindings] if per_point else [bindings]:
            n += len(prism.check_sweep(model=path, properties=translated, bindings=group))
            calls += 1
    per_prop = min((len(t) for _, t in groups.values()), default=0)
    return time.perf_counter() - t0, calls, n, per_prop


def _runner_point(spec: SweepSpec) -> float:
    """The runner (storm on the compact form, every property) on ONE_POINT, fresh."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        rec = run_point(dataclasses.replace(spec, engine="storm"), ONE_POINT, Path(d), force=True)
        seconds = time.perf_counter() - t0
    if not rec.ok:
        raise RuntimeError(f"runner failed on {ONE_POINT.label()}: {rec.error}")
    return seconds


def prism_bench(spec: SweepSpec, *, runner_seconds: float, runner_points: int, quick: bool = False) -> pd.DataFrame:
    """One row per measurement (``what``, ``prism_s``, ``runner_s``, ``ratio``, ``note``);
    a single row saying why when PRISM is not installed."""
    prism = PrismEngine()
    if not prism.available():
        return pd.DataFrame(
            [
                {
                    "what": "PRISM",
                    "prism_s": None,
                    "runner_s": None,
                    "ratio": None,
                    "note": f"skipped: {prism.unavailable_reason()}",
                }
            ]
        )
    props = _properties(spec)
    rows = []
    seconds, calls, n, translated = _prism_sweep(spec, prism, props)
    rows.append(
        {
            "what": "sweep",
            "prism_s": seconds,
            "runner_s": runner_seconds,
            "ratio": seconds / runner_seconds,
            "note": f"{n} points in {calls} PRISM calls, compact models, {translated} of {len(props)} properties, "
            f"{prism.version()}; runner: {runner_points} points, 1 job",
        }
    )
    if not quick:
        one, calls1, n1, _ = _prism_sweep(spec, prism, props, per_point=True)
        rows.append(
            {
                "what": "sweep per point",
                "prism_s": one,
                "runner_s": seconds,
                "ratio": one / seconds,
                "note": f"{n1} points in {calls1} PRISM calls (one per point) vs {calls} calls (one per "
                f"model file, verify's cross-check): ratio = per point / per model file",
            }
        )
    runner_one = _runner_point(spec)
    model = Path(model_text_for(spec, ONE_POINT, build_tables(params_for(spec, ONE_POINT), ONE_POINT.robot))[0])
    consts = {"x": ONE_POINT.x, "p": ONE_POINT.p}
    if quick:
        rows.append(
            {
                "what": "full model",
                "prism_s": None,
                "runner_s": runner_one,
                "ratio": None,
                "note": "skipped with --quick (700k states, about a minute)",
            }
        )
    else:
        t0 = time.perf_counter()
        run = prism.check(model=model, properties=props, constants=consts)
        seconds = time.perf_counter() - t0
        errors = sum(1 for r in run.results if not r.ok)
        rows.append(
            {
                "what": "full model",
                "prism_s": seconds,
                "runner_s": runner_one,
                "ratio": seconds / runner_one,
                "note": f"{model.name}: {run.states} states, {len(props)} properties ({errors} errors), "
                f"{ONE_POINT.label()}",
            }
        )
    sim = dataclasses.replace(prism, simulate=True, sim_samples=SIM_PATHS)
    four = [p for p in props if p.name in PAPER_QUERIES]
    t0 = time.perf_counter()
    run = sim.check(model=model, properties=four, constants=consts)
    seconds = time.perf_counter() - t0
    shown = ", ".join(
        f"{r.name} {r.value:.4g} ± {(r.upper - r.lower) / 2:.2g}"
        if r.ok and r.upper is not None
        else f"{r.name}: {r.error}"
        for r in run.results
    )
    rows.append(
        {
            "what": "simulation",
            "prism_s": seconds,
            "runner_s": runner_one,
            "ratio": seconds / runner_one,
            "note": f"-sim, {SIM_PATHS} paths, 99 % CI, {model.name}, {ONE_POINT.label()}: {shown}",
        }
    )
    return pd.DataFrame(rows)


def prism_lines(frame: pd.DataFrame) -> list[str]:
    """The printed lines of :func:`prism_bench` (cli/bench prints them)."""
    out = []
    titles = {
        "sweep": "paper sweep, PRISM CLI vs runner",
        "sweep per point": "PRISM, one call per point vs one per model file",
        "full model": "PRISM on the full 100-round DTMC vs runner",
        "simulation": "PRISM simulation vs runner",
        "PRISM": "PRISM",
    }
    for _, r in frame.iterrows():
        if r["ratio"] is None or pd.isna(r["ratio"]):
            out.append(f"   {titles[r['what']]}: {r['note']}")
        elif r["what"] == "sweep per point":
            out.append(
                f"   {titles[r['what']]}: ratio {r['ratio']:.1f} ({r['prism_s']:.1f} s vs "
                f"{r['runner_s']:.1f} s; {r['note']})"
            )
        else:
            out.append(
                f"   {titles[r['what']]}: ratio {r['ratio']:.1f} (PRISM {r['prism_s']:.1f} s, runner "
                f"{r['runner_s']:.1f} s; {r['note']})"
            )
    return out
