"""`make bench`: speed and memory figures, printed and written to results/bench/.
Measurements only -- nothing here asserts a time.

1. the default sweep through the runner (fresh, --force) vs bare stormpy calls (parse,
   build, check the same properties on the same models), i.e. the runner's overhead;
1b. the paper sweep alone and with properties/questions.props, 1 job each, same run (the
   cost of user questions on the compact fast path, issue 15);
1c. the paper sweep through the forward engine for each fatigue representation (states
   per round, seconds, properties answered; generator/studies/bench_forward.py);
1d. the game verdicts of the paper sweep (statistical model checking of every requirement
   at every point, pipeline/game_verdicts.py) on 2 jobs, as a ratio to the finite-model
   sweep on 2 jobs measured in the same run (issue 26);
1e. the batched Storm engine (generator/studies/bench_batched.py): the paper sweep against
   the bare stormpy build of the same compact models, with a held-out property file, and
   with fatigue spells, all in one run;
2. PRISM, when it is installed (else the reason it is skipped): the same sweep through the
   PRISM CLI, PRISM on the full model and PRISM's simulator, each as a ratio to the runner
   (generator/studies/bench_prism.py);
3. scaling of build and check time and peak memory with the rounds N, with the fitted
   growth exponent (log-log least squares);
4. ISTSG solve time (the whole strategy table) vs look-ahead depth and grid step;
5. ``make verify``'s phases, fresh, with the PRISM cross-check when PRISM is installed
   (generator/studies/bench_verify.py).
"""

from __future__ import annotations

__all__ = ["QUESTIONS", "bench", "questions_cost"]

import dataclasses
import multiprocessing as mp
import resource
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import stormpy
from matplotlib.figure import Figure

from generator.model.game import build_tables
from generator.model.params import load_params
from generator.model.strategies import istsg
from generator.paths import PROPERTIES, REQUIREMENTS_FILE, RESULTS
from generator.pipeline.game_verdicts import game_tasks, game_verdicts
from generator.pipeline.plotting import save, style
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
from generator.props.requirements import read_requirement_file
from generator.render.prism import COMPACT, horizon_steps, render_model
from generator.studies.bench_batched import batched_cost
from generator.studies.bench_forward import forward_cost
from generator.studies.bench_prism import prism_bench
from generator.studies.bench_verify import verify_phases
from generator.studies.fastpath import compact_text


def _bare_point(model: str, props_text: list[str], consts: str) -> dict[str, float]:
    stormpy.developer.set_log_level(stormpy.developer.LogLevel.OFF)
    t0 = time.perf_counter()
    prog = stormpy.parse_prism_program(model)
    prog, _ = stormpy.instantiate_constants(prog, consts)
    props = stormpy.parse_properties(";\n".join(props_text), prog)
    t1 = time.perf_counter()
    m = stormpy.build_model(prog, props)
    t2 = time.perf_counter()
    init = m.initial_states[0]
    for p in props:
        res = stormpy.model_checking(m, p, only_initial_states=True)
        _ = res[init]  # read the value (bool or number) like the runner
    t3 = time.perf_counter()
    return {
        "parse": t1 - t0,
        "build": t2 - t1,
        "check": t3 - t2,
        "states": m.nr_states,
        "transitions": m.nr_transitions,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def _in_fresh_process(fn: Any, *args: Any) -> Any:
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        return pool.apply(fn, args)


def _scaling_point(form: str, rounds: int, resolution: int) -> dict[str, float]:

    params = load_params().replace("game.rounds", rounds).replace("estimator.resolution", resolution)
    tables = build_tables(params, "high")
    full = render_model(tables, "dtmc", 0.5)
    texts = ['R{"time"}=? [ F "end" ]', 'R{"c_rate"}=? [ F "end" ]', 'P=? [ F "end" & trust=7 ]']
    with tempfile.TemporaryDirectory() as d:
        if form == "compact":
            rm = render_model(tables, COMPACT, 0.5)
            k = horizon_steps(rounds)
            texts = [compact_text(t, k, full.text) for t in texts]  # untranslatable: an error
        else:
            rm = full
        path = Path(d) / "m.pm"
        path.write_text(rm.text)
        out = _bare_point(str(path), texts, "x=2,p=0.5")
    out.update({"form": form, "rounds": rounds, "resolution": resolution})
    return out


def _fit_exponent(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


QUESTIONS = "questions.props"


def questions_cost(*, quick: bool = False) -> pd.DataFrame:
    """The paper sweep alone and with properties/questions.props (issue 15), 1 job each,
    one after the other in this run, every point recomputed: the cost of a user's questions.
    ``quick``: the first robot and design mix only."""
    spec = load_sweep(None)
    if quick:
        spec = dataclasses.replace(spec, robots=spec.robots[:1], design_mixes=spec.design_mixes[:1])
    alone = dataclasses.replace(spec, property_files=tuple(f for f in spec.property_files if f.name != QUESTIONS))
    with_q = dataclasses.replace(alone, property_files=alone.property_files + (PROPERTIES / QUESTIONS,))
    rows = []
    for label, s in (("paper", alone), ("paper + questions", with_q)):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            recs = run_sweep(s, results=Path(d), jobs=1, force=True, progress=False)
            seconds = time.perf_counter() - t0
        runs = [r.run for r in recs if r.ok]
        rows.append(
            {
                "sweep": label,
                "points": len(recs),
                "properties": sum(len(r.results) for r in runs) // max(1, len(runs)),
                "seconds": seconds,
                "errors": sum(not r.ok for r in recs),
                "full_model_builds": sum(any("full form" in n and "not built" not in n for n in r.notes) for r in runs),
            }
        )
    df = pd.DataFrame(rows)
    df["ratio"] = df["seconds"] / df["seconds"].iloc[0]
    return df


def smc_cost(spec: SweepSpec, records: list[Any], finite_seconds: float) -> pd.DataFrame:
    """The game verdicts of ``records``' points on 2 jobs, beside the finite sweep's time."""
    reqs = read_requirement_file(REQUIREMENTS_FILE).requirements
    t0 = time.perf_counter()
    game = game_verdicts(spec, game_tasks(reqs, records), jobs=2)
    seconds = time.perf_counter() - t0
    st = [g.evidence.status for g in game]
    return pd.DataFrame(
        [
            {
                "points": len({g.point for g in game}),
                "verdicts": len(game),
                "paths": sum(g.evidence.paths for g in game),
                "smc_2jobs_s": seconds,
                "finite_sweep_2jobs_s": finite_seconds,
                "ratio": seconds / finite_seconds,
                **{k.lower(): st.count(k) for k in ("PASS", "FAIL", "UNDECIDED", "UNSUPPORTED", "ERROR")},
            }
        ]
    )


def bench(*, quick: bool = False, out_dir: Path = RESULTS / "bench") -> dict[str, pd.DataFrame]:

    out_dir.mkdir(parents=True, exist_ok=True)
    frames: dict[str, pd.DataFrame] = {}

    # 1. runner vs bare stormpy
    spec = load_sweep(None)
    pts = points(spec)
    if quick:
        pts = pts[:2]
    props = [p for f in spec.property_files for p in read_properties(path=f)]
    props += value_properties(props)
    texts = [p.text for p in props]
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        if quick:
            spec = SweepSpec(
                **{**spec.__dict__, "robots": spec.robots[:1], "design_mixes": spec.design_mixes[:1], "xs": spec.xs[:2]}
            )
        run_sweep(spec, results=Path(d), jobs=1, force=True, progress=False)
        runner = time.perf_counter() - t0
        t0 = time.perf_counter()
        recs_j2 = run_sweep(spec, results=Path(d) / "j2", jobs=2, force=True, progress=False)
        runner_j2 = time.perf_counter() - t0
    t0 = time.perf_counter()
    bare_rows = []
    for pt in points(spec):
        tables_pt = build_tables(params_for(spec, pt), pt.robot)
        path, full_text = model_text_for(spec, pt, tables_pt)
        compact = compact_model_for(pt, tables_pt)
        # bare stormpy on the compact form: every property must translate (no wrong-model fallback)
        r = _bare_point(
            str(compact.path), [compact_text(t, compact.horizon, full_text) for t in texts], f"x={pt.x},p={pt.p}"
        )
        bare_rows.append({**r, "point": pt.label()})
    bare = time.perf_counter() - t0
    frames["overhead"] = pd.DataFrame(
        [
            {
                "points": len(points(spec)),
                "runner_s": runner,
                "runner_2jobs_s": runner_j2,
                "bare_stormpy_s": bare,
                "ratio": runner / bare,
            }
        ]
    )
    frames["bare_points"] = pd.DataFrame(bare_rows)

    # 1d. the game verdicts (SMC) vs the finite-model sweep, both on 2 jobs, this run
    frames["smc"] = smc_cost(spec, recs_j2, runner_j2)

    # 1b. the cost of the user questions (issue 15)
    frames["questions"] = questions_cost(quick=quick)

    # 1c. the paper sweep through the forward engine, per fatigue representation (issue 16)
    frames["forward"] = forward_cost(quick=quick)

    # 1e. the batched Storm engine: paper sweep vs bare build, held-out file, spells (issue 28)
    frames["batched"] = batched_cost(quick=quick)

    # 2. PRISM: the same sweep through the PRISM CLI, the full model, the simulator (bench_prism)
    frames["prism"] = prism_bench(spec, runner_seconds=runner, runner_points=len(points(spec)), quick=quick)

    # 3. scaling with N (compact form: what the runner builds; full form: the committed
    #    models) and with the estimator resolution
    plan = (
        [("compact", n, 1) for n in (50, 100, 200)] + [("full", n, 1) for n in (25, 50)]
        if quick
        else [("compact", n, 1) for n in (50, 100, 200, 400, 800)]
        + [("full", n, 1) for n in (25, 50, 100, 200)]
        + [("compact", 100, r) for r in (2, 4)]
    )
    rows = [_in_fresh_process(_scaling_point, *args) for args in plan]
    sc = pd.DataFrame(rows)
    for form in ("compact", "full"):
        sub = sc[(sc["form"] == form) & (sc["resolution"] == 1)]
        for col in ("build", "check", "states"):
            sc.loc[sc["form"] == form, f"exponent_{col}"] = (
                _fit_exponent(list(sub["rounds"]), list(sub[col])) if len(sub) > 1 else float("nan")
            )
    frames["scaling"] = sc

    # 5. make verify's phases, fresh (with the PRISM cross-check when installed)
    frames["verify"] = verify_phases(quick=quick)

    # 4. ISTSG
    params = load_params()
    rows = []
    for step in (0.1, 0.05, 0.01):
        p2 = params.replace("strategy.grid_step", step)
        for depth in (0, 1, 3, 5, 10):
            tables = build_tables(p2, "high")
            tables.estimator_np, tables.fatigue_np  # noqa: B018 - table construction not timed
            t0 = time.perf_counter()
            istsg(tables, depth=depth, task_mix=0.5)
            rows.append({"grid_step": step, "depth": depth, "seconds": time.perf_counter() - t0})
    frames["istsg"] = pd.DataFrame(rows)

    for name, df in frames.items():
        df.to_csv(out_dir / f"{name}.csv", index=False, float_format="%.6g")
    _figure(frames, out_dir)
    return frames


def _figure(frames: dict[str, pd.DataFrame], out_dir: Path) -> None:
    with style():
        fig = _draw(frames)
    save(fig, out_dir, "bench", svg=False)


def _draw(frames: dict[str, pd.DataFrame]) -> Figure:
    fig = Figure(figsize=(10, 4))
    ax1, ax2 = fig.subplots(1, 2)
    sc = frames["scaling"]
    for form, mark in (("compact", "o"), ("full", "s")):
        sub = sc[(sc["form"] == form) & (sc["resolution"] == 1)]
        ax1.loglog(
            sub["rounds"], sub["build"] + sub["check"], f"{mark}-", label=f"{form}: build + check (3 properties)"
        )
    ax1.set_xlabel("rounds N")
    ax1.set_ylabel("seconds")
    ax1.set_title("scaling with the horizon")
    ax1.legend()
    ist = frames["istsg"]
    for step, g in ist.groupby("grid_step"):
        ax2.plot(g["depth"], g["seconds"], "o-", label=f"grid step {step:g}")
    ax2.set_xlabel("look-ahead depth")
    ax2.set_ylabel("seconds (whole table)")
    ax2.set_title("ISTSG solve time")
    ax2.legend()
    fig.tight_layout()
    return fig
