"""How far the finite model is from the paper's game: the approximation table.

For every point of the paper's sweep (both robots, 5 task mixes, 3 strategies) the finite
model's expected metrics are computed exactly (model/evaluate.py: forward propagation of
the same chain Storm builds, tested equal to Storm) for both fatigue representations, the
level chain ("levels") and the spells ("spells"), and set beside the paper's game: the
same strategy table simulated with the exact Bayes filter and the continuous curves of
eqs. 8-9 (model/simulate.py, belief="exact", fatigue="continuous"), with 95 % confidence
intervals. A metric is within its bound when |model - game| is at most the larger of the
simulation's 95 % half-width and 0.5 % of |game| (0.05 levels for trust and fatigue).

Simulations and evaluations are cached under results/cache/model_error/, keyed by a hash
of everything they depend on (parameters, strategy table, mix, paths, seed, code version),
so `make verify` recomputes only what a change touched.
"""

from __future__ import annotations

__all__ = [
    "CONVERGENCE_GRIDS",
    "ErrorReport",
    "ErrorSettings",
    "LEVEL_BOUND",
    "LEVEL_METRICS",
    "METRICS",
    "RECORD_PROPERTY",
    "REL_BOUND",
    "REPORT_COLUMNS",
    "REPRESENTATIONS",
    "STORM_AGREEMENT",
    "bound",
    "convergence_table",
    "error_table",
    "exact_game",
    "finite_model",
    "paper_tables",
    "simulated",
    "storm_disagreements",
    "summary",
    "write_convergence_table",
    "write_error_tables",
]

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from generator import __version__, code_digest
from generator.pipeline.collate import paper_comparison, sign_agreement
from generator.pipeline.json_cache import cached_at, json_key
from generator.pipeline.markdown import markdown_table
from generator.pipeline.records import Record
from generator.model.evaluate import evaluate
from generator.model.game import GameTables, build_tables
from generator.model.params import Params
from generator.model.simulate import simulate
from generator.model.strategies import MODELS, StrategyTable, strategy
from generator.paths import CACHE

METRICS = ("efficiency", "accuracy", "trust_end", "fatigue_end", "fatigue_mean")
LEVEL_METRICS = frozenset({"trust_end", "fatigue_end", "fatigue_mean"})
REL_BOUND = 0.005  # 0.5 % of the game's value (efficiency, accuracy)
LEVEL_BOUND = 0.05  # levels (trust, fatigue)
REPRESENTATIONS = ("levels", "spells")
_VERSION = "model_error/1"  # bump when the simulator or the evaluator changes meaning


def bound(metric: str, game: float, ci95: float) -> float:
    """The looser of the simulation's 95 % half-width and the fixed tolerance."""
    fixed = LEVEL_BOUND if metric in LEVEL_METRICS else REL_BOUND * abs(game)
    return max(ci95, fixed)


@dataclass(frozen=True)
class ErrorSettings:
    paths: int = 10000
    seed: int = 7
    cache: Path | None = CACHE / "model_error"


def _key(*parts: Any) -> str:
    return json_key(_VERSION, parts)


def _cached(settings: ErrorSettings, key: str, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    if settings.cache is None:
        return compute()
    return cached_at(settings.cache / f"{key}.json", compute, dump=lambda d: d, load=lambda d: d)


def _table_id(table: StrategyTable) -> str:
    return hashlib.sha256(table.numerators.tobytes()).hexdigest()[:16]


def simulated(
    tables: GameTables,
    table: StrategyTable,
    mix: float,
    settings: ErrorSettings,
    belief: str = "exact",
    fatigue: str = "continuous",
    simplex_denominator: int | None = None,
) -> dict[str, Any]:
    """{metric: [mean, ci95]} of one simulation of the point with these belief and fatigue
    modes (model/simulate.py; cached). The defaults are the paper's game."""
    key = _key(
        "sim",
        tables.params.digest(),
        tables.robot.name,
        _table_id(table),
        mix,
        belief,
        fatigue,
        settings.paths,
        settings.seed,
        simplex_denominator,
    )

    def run() -> dict[str, Any]:
        sim = simulate(
            tables,
            table,
            task_mix=mix,
            paths=settings.paths,
            seed=settings.seed,
            belief=belief,
            fatigue=fatigue,
            simplex_denominator=simplex_denominator,
        )
        return {m: [sim.estimates[m].mean, sim.estimates[m].half_width] for m in METRICS}

    return _cached(settings, key, run)


def exact_game(tables: GameTables, table: StrategyTable, mix: float, settings: ErrorSettings) -> dict[str, Any]:
    """The paper's game for one strategy table: {metric: [mean, ci95]} (cached): the exact
    Bayes filter and the continuous curves of eqs. 8-9."""
    return simulated(tables, table, mix, settings)


def finite_model(tables: GameTables, table: StrategyTable, mix: float, settings: ErrorSettings) -> dict[str, Any]:
    """The finite model's exact metrics plus its chain size (cached)."""
    key = _key("model", tables.params.digest(), tables.robot.name, _table_id(table), mix)

    def run() -> dict[str, Any]:
        ev = evaluate(tables, table, task_mix=mix)
        return {**{m: ev.values[m] for m in METRICS}, "fatigue_states": ev.fatigue_states}

    return _cached(settings, key, run)


def error_table(
    params: Params,
    *,
    robots: Sequence[str] | None = None,
    mixes: Sequence[float] | None = None,
    strategies: Sequence[str] = MODELS,
    representations: Sequence[str] = REPRESENTATIONS,
    settings: ErrorSettings = ErrorSettings(),
) -> pd.DataFrame:
    """One row per (robot, strategy, mix, metric): the game (mean, ci95), and per
    representation the model's value, its difference, the bound and whether it holds.
    The strategy tables do not depend on the fatigue representation (the ISTSG look-ahead
    predicts fatigue with the level chain), so both representations are compared against
    one simulation of the same table."""
    rows: list[dict[str, Any]] = []
    default = params.fatigue.model
    for robot in robots or list(params.robots):
        tabs = {rep: build_tables(params.replace("fatigue.model", rep), robot) for rep in representations}
        for mix in mixes or params.design_task_mixes:
            for model in strategies:
                table = strategy(tabs[representations[0]], model, mix)
                game = exact_game(tabs[default] if default in tabs else tabs[representations[0]], table, mix, settings)
                vals = {rep: finite_model(tabs[rep], table, mix, settings) for rep in representations}
                for metric in METRICS:
                    g, ci = game[metric]
                    b = bound(metric, g, ci)
                    row: dict[str, Any] = {
                        "robot": robot,
                        "strategy": model,
                        "p": mix,
                        "metric": metric,
                        "exact_sim": g,
                        "ci95": ci,
                        "bound": b,
                    }
                    for rep in representations:
                        v = vals[rep][metric]
                        row[rep] = v
                        row[f"{rep}_diff"] = v - g
                        row[f"{rep}_within"] = abs(v - g) <= b + 1e-12
                    # the columns of the selected representation, as the report reads them
                    if default in representations:
                        row["dtmc"] = row[default]
                        row["diff"] = row[f"{default}_diff"]
                        row["within_ci"] = abs(row["diff"]) <= ci + 1e-12
                        row["within_bound"] = row[f"{default}_within"]
                    rows.append(row)
    return pd.DataFrame(rows)


def summary(df: pd.DataFrame, representations: Sequence[str] = REPRESENTATIONS) -> pd.DataFrame:
    """Per representation and metric: rows within bound and the largest |difference|."""
    out = []
    for rep in representations:
        for metric, g in df.groupby("metric", sort=False):
            worst = g.loc[g[f"{rep}_diff"].abs().idxmax()]
            out.append(
                {
                    "representation": rep,
                    "metric": metric,
                    "rows": len(g),
                    "within_bound": int(g[f"{rep}_within"].sum()),
                    "max_abs_diff": float(g[f"{rep}_diff"].abs().max()),
                    "worst_point": f"{worst['robot']} {worst['strategy']} p={worst['p']:g}",
                }
            )
        out.append(
            {
                "representation": rep,
                "metric": "all",
                "rows": len(df),
                "within_bound": int(df[f"{rep}_within"].sum()),
                "max_abs_diff": float("nan"),
                "worst_point": "",
            }
        )
    return pd.DataFrame(out)


# ---- convergence as the grids refine ----------------------------------------------------

CONVERGENCE_GRIDS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("levels, 10 levels", {"fatigue.model": "levels"}),
    ("spells, d=1, sat 0.05", {"fatigue.model": "spells", "fatigue.saturation": 0.05}),
    ("spells, d=1, sat 0.01", {"fatigue.model": "spells", "fatigue.saturation": 0.01}),
    (
        "spells, d=1/2, sat 0.01",
        {"fatigue.model": "spells", "fatigue.anchors_per_level": 2, "fatigue.saturation": 0.01},
    ),
    (
        "spells, d=1/4, sat 0.002",
        {"fatigue.model": "spells", "fatigue.anchors_per_level": 4, "fatigue.saturation": 0.002},
    ),
)


def convergence_table(
    params: Params,
    *,
    robot: str = "high",
    mix: float = 0.3,
    resolutions: Sequence[int] = (1, 2, 4),
    grids: Sequence[tuple[str, dict[str, Any]]] = CONVERGENCE_GRIDS,
    strategies: Sequence[str] = MODELS,
    settings: ErrorSettings = ErrorSettings(),
) -> pd.DataFrame:
    """Error of every metric against the game as the estimator (r) and fatigue grids
    refine, at one point of the sweep. The strategy table depends on r (it is solved on the
    estimate grid), so each r has its own simulation; the fatigue grid does not change it."""
    rows = []
    for r in resolutions:
        base = params.replace("estimator.resolution", r)
        t0 = build_tables(base, robot)
        for model in strategies:
            table = strategy(t0, model, mix)
            game = exact_game(t0, table, mix, settings)
            for label, changes in grids:
                p = base
                for k, v in changes.items():
                    p = p.replace(k, v)
                vals = finite_model(build_tables(p, robot), table, mix, settings)
                row: dict[str, Any] = {
                    "resolution": r,
                    "fatigue": label,
                    "strategy": model,
                    "estimates": t0.n_est,
                    "fatigue_states": vals["fatigue_states"],
                }
                inside = 0
                for metric in METRICS:
                    g, ci = game[metric]
                    d = vals[metric] - g
                    row[f"{metric}_diff"] = d
                    inside += abs(d) <= bound(metric, g, ci) + 1e-12
                row["within_bound"] = f"{inside}/{len(METRICS)}"
                rows.append(row)
    return pd.DataFrame(rows)


# ---- what `make verify` writes and gates on -----------------------------------------------

RECORD_PROPERTY = {
    "efficiency": "efficiency",
    "accuracy": "accuracy",
    "trust_end": "trust_end",
    "fatigue_end": "fatigue_end",
    "fatigue_mean": "fatigue_mean",
}
STORM_AGREEMENT = 1e-6  # relative: the evaluator and Storm compute the same chain
REPORT_COLUMNS = (
    "robot",
    "strategy",
    "p",
    "metric",
    "exact_sim",
    "ci95",
    "bound",
    "levels",
    "spells",
    "diff",
    "within_ci",
    "within_bound",
)


@dataclass(frozen=True)
class ErrorReport:
    table: pd.DataFrame  # every row, both representations
    summary: pd.DataFrame
    selected: str  # the representation of the committed models (fatigue.model)
    outside: tuple[str, ...]  # rows of the selected representation outside their bound
    disagreements: tuple[str, ...]  # evaluator vs the sweep's Storm records (must be empty)
    files: tuple[Path, ...]

    @property
    def failures(self) -> tuple[str, ...]:
        """What fails `make verify` here: every disagreement with Storm. The rows outside
        their bound are documented, not gated: the game's own test of every requirement
        (pipeline/game_verdicts.py, gate.py) replaced the spells-only gate on them."""
        return self.disagreements

    @property
    def report_frame(self) -> pd.DataFrame:
        """The columns the certification report shows (at most 12)."""
        return self.table[[c for c in REPORT_COLUMNS if c in self.table.columns]]


def storm_disagreements(
    df: pd.DataFrame, records: Sequence[Record], selected: str, overrides: tuple[tuple[str, Any], ...] = ()
) -> list[str]:
    """The evaluator's numbers for the selected representation against the sweep's Storm
    records of the same points (they are the same chain, so they must agree). ``overrides``:
    the ones the table's parameters carry (records with others are other chains)."""
    out = []
    index = {
        (r["robot"], r["strategy"], round(float(r["p"]), 9), r["metric"]): r[selected] for r in df.to_dict("records")
    }
    for rec in records:
        pt = rec.point
        if not rec.ok or pt.overrides != overrides or pt.p != pt.design_mix or not rec.runs:
            continue
        vals = {r.name: r.value for r in rec.run.results}
        for metric, prop in RECORD_PROPERTY.items():
            ours = index.get((pt.robot, pt.strategy, round(float(pt.p), 9), metric))
            theirs = vals.get(prop)
            if ours is None or isinstance(theirs, bool) or not isinstance(theirs, (int, float)):
                continue
            if abs(ours - theirs) > STORM_AGREEMENT * max(1.0, abs(theirs)):
                out.append(
                    f"{pt.robot} {pt.strategy} p={pt.p:g} {metric}: evaluator {ours:.10g} vs Storm {theirs:.10g}"
                )
    return out


def write_error_tables(
    params: Params,
    results: Path,
    records: Sequence[Record] = (),
    settings: ErrorSettings = ErrorSettings(),
    robots: Sequence[str] | None = None,
    mixes: Sequence[float] | None = None,
    overrides: tuple[tuple[str, Any], ...] = (),
) -> ErrorReport:
    """results/tables/approximation{,_summary}.{csv,md}; failures gate `make verify`.
    ``overrides``: those ``params`` carries over the sweep's file (the records compared)."""
    df = error_table(params, settings=settings, robots=robots, mixes=mixes)
    summ = summary(df)
    selected = params.fatigue.model
    outside = [
        f"{r['robot']} {r['strategy']} p={r['p']:g} {r['metric']}: {selected} "
        f"{r[selected]:.6g} vs game {r['exact_sim']:.6g} (|diff| "
        f"{abs(r[f'{selected}_diff']):.3g} > bound {r['bound']:.3g})"
        for r in df.to_dict("records")
        if not r[f"{selected}_within"]
    ]
    disagree = storm_disagreements(df, records, selected, overrides)
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    head = (
        f"# The finite model vs the paper's game\n\nModel: exact expected values of the "
        f"finite DTMC (estimator resolution {params.estimator.resolution}) with the level "
        f"chain (`levels`) and with fatigue spells (`spells`); the committed models use "
        f"`{selected}`. Game: the same strategy table simulated with the exact Bayes filter "
        f"and the continuous curves of eqs. 8-9, {settings.paths} paths, seed "
        f"{settings.seed}, 95 % CI. Bound: the larger of the CI half-width and 0.5 % of the "
        f"game's value (0.05 levels for trust and fatigue).\n\n"
    )
    tables, signs = paper_tables(df)
    sign_text = ", ".join(f"{k} {a}/{b}" for k, (a, b) in signs.items())
    files = []
    for name, frame, text in (
        (
            "approximation_paper_tables",
            tables,
            head + f"Tables 3-5 (high robot) from each; sign agreement with the paper: "
            f"{sign_text}.\n\n" + markdown_table(tables) + "\n",
        ),
        (
            "approximation",
            df,
            head + markdown_table(df[list(REPORT_COLUMNS[:9]) + ["levels_within", "spells_within"]]) + "\n",
        ),
        ("approximation_summary", summ, head + markdown_table(summ) + "\n"),
    ):
        frame.to_csv(out / f"{name}.csv", index=False, float_format="%.10g")
        (out / f"{name}.md").write_text(text)
        files += [out / f"{name}.csv", out / f"{name}.md"]
    return ErrorReport(df, summ, selected, tuple(outside), tuple(disagree), tuple(files))


def paper_tables(
    df: pd.DataFrame, representations: Sequence[str] = REPRESENTATIONS
) -> tuple[pd.DataFrame, dict[str, tuple[int, int]]]:
    """The paper's Tables 3-5 (multi-round vs the others, high robot) computed from each
    representation and from the simulated game itself, beside the paper's numbers; and the
    sign agreement of each."""
    cols = {"game": "exact_sim", **{rep: rep for rep in representations}}
    out: pd.DataFrame | None = None
    signs = {}
    for name, col in cols.items():
        wide = df.pivot_table(index=["robot", "strategy", "p"], columns="metric", values=col).reset_index()
        cmp = paper_comparison(wide)
        signs[name] = sign_agreement(cmp)
        cmp = cmp.rename(columns={"ours_%": f"{name}_%", "sign_agrees": f"{name}_sign"})
        out = (
            cmp
            if out is None
            else out.merge(
                cmp[["metric", "vs", "task_mix", f"{name}_%", f"{name}_sign"]], on=["metric", "vs", "task_mix"]
            )
        )
    assert out is not None
    return out, signs


def write_convergence_table(params: Params, results: Path, settings: ErrorSettings = ErrorSettings()) -> list[Path]:
    """results/tables/convergence.{csv,md} (see convergence_table)."""
    df = convergence_table(params, settings=settings)
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    head = (
        "# Convergence of the finite model to the paper's game as the grids refine\n\n"
        "High robot, P(nrm) = 0.3; difference model - game per metric (game: exact filter "
        f"and continuous curves, {settings.paths} paths); r = estimator resolution, d = "
        "anchor grid of F(t0) in levels, sat = saturation tolerance.\n\n"
        f"Provenance: parameters {Path(params.source).name} (digest "
        f"{params.digest()[:16]}) with the changes each row names; model values by "
        f"forward propagation (model/evaluate.py), the game by model/simulate.py (seed "
        f"{settings.seed}); toolkit {__version__}, code digest {code_digest()}; "
        "regenerate with `hrc verify --convergence`.\n\n"
    )
    df.to_csv(out / "convergence.csv", index=False, float_format="%.10g")
    (out / "convergence.md").write_text(head + markdown_table(df) + "\n")
    return [out / "convergence.csv", out / "convergence.md"]
