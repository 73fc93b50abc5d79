"""The finite trust estimator vs the exact Bayes filter, as the estimator is refined.

For each estimator resolution r (grid points per trust unit) the strategies are solved on
that grid, the compact DTMC is checked exactly, and the same strategy is simulated with
the exact filter (the robot looks its strategy up at the grid point nearest to its exact
posterior mean) and the *same* fatigue level chain, so the difference isolates the
estimator's error. Writes results/beyond/estimator.{csv,md,png,svg}.
"""

from __future__ import annotations

__all__ = ["METRICS", "estimator_tradeoff", "statistical_check", "write_estimator_study", "write_statistical_check"]

import tempfile
from pathlib import Path
from typing import Any, Sequence

import pandas as pd
from matplotlib.figure import Figure

from generator.engines.sim import simulate_properties
from generator.engines.storm import StormEngine
from generator.tolerances import CI_SLACK
from generator.model.game import build_tables
from generator.model.params import Params, load_params
from generator.render.prism import COMPACT, horizon_steps, render_model
from generator.model.simulate import simulate
from generator.model.strategies import strategy
from generator.model.vocabulary import STRATEGY_CODE, strategy_name
from generator.pipeline.markdown import markdown_table
from generator.pipeline.plotting import save, style
from generator.props.files import NamedProperty
from generator.studies.fastpath import check_compact_only

METRICS = (
    ("efficiency", 'R{"time"}=? [ C<={k} ]'),
    ("accuracy", 'R{"c_rate"}=? [ C<={k} ]'),
    ("trust_end", 'R{"trust_end"}=? [ I={k} ]'),
)


def estimator_tradeoff(
    params: Params | None = None,
    *,
    robot: str = "high",
    mix: float = 0.5,
    resolutions: Sequence[int] = (1, 2, 4),
    models: Sequence[str] = ("single-round", "multi-round"),
    paths: int = 10000,
    seed: int = 11,
) -> pd.DataFrame:
    base = params or load_params()
    engine = StormEngine()
    rows: list[dict[str, Any]] = []
    for r in resolutions:
        p = base.replace("estimator.resolution", r)
        tables = build_tables(p, robot)
        k = horizon_steps(p.rounds)
        with tempfile.TemporaryDirectory() as d:
            m = render_model(tables, COMPACT, mix, Path(d))
            m.path.write_text(m.text)
            props = [
                NamedProperty(name=n, text=t.replace("{k}", str(k)), line=i + 1) for i, (n, t) in enumerate(METRICS)
            ]
            for model in models:
                x = STRATEGY_CODE[model]
                run = engine.check(model=m.path, properties=props, constants={"x": x, "p": mix})
                table = strategy(tables, model, mix)
                sim = simulate(tables, table, task_mix=mix, paths=paths, seed=seed, belief="exact", fatigue="levels")
                for name, _ in METRICS:
                    v = run.result(name).value
                    e = sim.estimates[name]
                    rows.append(
                        {
                            "resolution": r,
                            "estimates": tables.n_est,
                            "states": run.states,
                            "transitions": run.transitions,
                            "strategy": model,
                            "metric": name,
                            "dtmc": v,
                            "exact_filter_sim": e.mean,
                            "ci95": e.half_width,
                            "abs_error": abs(v - e.mean),
                            "rel_error_%": abs(v - e.mean) / abs(e.mean) * 100,
                            "within_ci": abs(v - e.mean) <= e.half_width + CI_SLACK,
                            "model_sha256": m.sha256,
                            "engine": run.engine_version,
                            "paths": paths,
                            "seed": seed,
                        }
                    )
    return pd.DataFrame(rows)


def write_estimator_study(results: Path, **kw: Any) -> list[Path]:
    df = estimator_tradeoff(**kw)
    out = results / "beyond"
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "estimator.csv", index=False, float_format="%.10g")
    head = (
        "# Finite trust estimator vs exact Bayes filter\n\nDTMC (compact form, exact "
        "model checking) against a seeded simulation of the same strategy with the exact "
        "filter and the same fatigue level chain (95 % CI): the estimator's own error, "
        "by estimator resolution.\n\n"
    )
    cols = [
        "resolution",
        "estimates",
        "states",
        "strategy",
        "metric",
        "dtmc",
        "exact_filter_sim",
        "ci95",
        "abs_error",
        "rel_error_%",
        "within_ci",
    ]
    (out / "estimator.md").write_text(head + markdown_table(df[cols], floatfmt=".6g") + "\n")
    with style():
        fig = _estimator_figure(df)
    return [out / "estimator.csv", out / "estimator.md", *save(fig, out, "estimator")]


def _estimator_figure(df: pd.DataFrame) -> Figure:
    fig = Figure(figsize=(9, 4))
    ax1, ax2 = fig.subplots(1, 2)
    for model, g in df[df["metric"] == "trust_end"].groupby("strategy"):
        ax1.errorbar(g["states"], g["abs_error"], yerr=g["ci95"], marker="o", label=model, capsize=3)
    ax1.set_xscale("log")
    ax1.set_xlabel("compact DTMC states")
    ax1.set_ylabel("|E[final trust]: DTMC - exact filter|")
    ax1.set_title("estimator error vs state count")
    ax1.legend()
    for model, g in df[df["metric"] == "efficiency"].groupby("strategy"):
        ax2.errorbar(
            g["resolution"],
            g["rel_error_%"],
            yerr=g["ci95"] / g["exact_filter_sim"] * 100,
            marker="s",
            label=model,
            capsize=3,
        )
    ax2.set_xlabel("estimator resolution (grid points per trust unit)")
    ax2.set_ylabel("efficiency error, %")
    ax2.set_title("efficiency error vs resolution")
    ax2.legend()
    fig.tight_layout()
    return fig


def statistical_check(
    params: Params | None = None,
    *,
    robot: str = "high",
    mix: float = 0.5,
    x: int = 2,
    rounds: Sequence[int] = (100, 1000),
    paths: int = 10000,
    seed: int = 13,
) -> pd.DataFrame:
    """The statistical engine (engines/sim.py) beside exact model checking of the compact
    DTMC, at the paper's horizon and at one whose full DTMC (about 7 million states at
    1,000 rounds) is too large to build comfortably here."""
    base = params or load_params()
    queries = [
        ("efficiency", 'R{"time"}=? [ F "end" ]'),
        ("accuracy", 'R{"c_rate"}=? [ F "end" ]'),
        ("trust_end", 'R{"trust_end"}=? [ F "end" ]'),
        ("fatigue_mean", 'R{"fatigue"}=? [ F "end" ]'),
        ("trust_end_7", 'P=? [ F "end" & trust=7 ]'),
    ]
    model = strategy_name(x)
    rows = []
    for n in rounds:
        p = base.replace("game.rounds", n)
        tables = build_tables(p, robot)
        table = strategy(tables, model, mix)
        props = [NamedProperty(name=a, text=t, line=i + 1) for i, (a, t) in enumerate(queries)]
        est = {
            r.name: r
            for r in simulate_properties(tables, table, task_mix=mix, properties=props, paths=paths, seed=seed)
        }
        full = render_model(tables, "dtmc", mix)
        k = horizon_steps(n)
        with tempfile.TemporaryDirectory() as d:
            comp = render_model(tables, COMPACT, mix, Path(d))
            comp.path.write_text(comp.text)
            run = check_compact_only(
                StormEngine(),
                full=full,
                compact_path=comp.path,
                horizon=k,
                properties=props,
                constants={"x": x, "p": mix},
            )
        for a, _ in queries:
            e, r = est[a], run.result(a)
            v = r.value
            rows.append(
                {
                    "rounds": n,
                    "strategy": model,
                    "p": mix,
                    "query": a,
                    "exact": v,
                    "estimate": e.value,
                    "ci95_lower": e.lower,
                    "ci95_upper": e.upper,
                    "exact_in_ci": v is not None
                    and e.value is not None
                    and e.lower - CI_SLACK <= v <= e.upper + CI_SLACK,
                    "error": r.error or e.error,
                    "paths": paths,
                    "seed": seed,
                    "compact_states": run.states,
                    "engine": run.engine_version,
                }
            )
    return pd.DataFrame(rows)


def write_statistical_check(results: Path, **kw: Any) -> list[Path]:
    df = statistical_check(**kw)
    out = results / "beyond"
    out.mkdir(parents=True, exist_ok=True)
    df.to_csv(out / "statistical.csv", index=False, float_format="%.10g")
    head = (
        "# Statistical checking (engine `sim`) beside exact model checking\n\n"
        "Seeded simulation of the game (estimates with 95 % confidence intervals) and the "
        "exact value from the compact DTMC, at 100 rounds and at 1,000 rounds (where the "
        "full DTMC would have about 7 million states). `hrc sweep --engine sim` runs any "
        "sweep this way.\n\n"
    )
    cols = [
        "rounds",
        "strategy",
        "p",
        "query",
        "exact",
        "estimate",
        "ci95_lower",
        "ci95_upper",
        "exact_in_ci",
        "paths",
        "seed",
    ]
    (out / "statistical.md").write_text(head + markdown_table(df[cols], floatfmt=".6g") + "\n")
    return [out / "statistical.csv", out / "statistical.md"]
