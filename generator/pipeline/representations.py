"""Which finite model to commit: every candidate representation against the paper's game,
and what it costs the model checker (issue 16: "choose the default by the error table").

For each candidate (fatigue representation x estimator resolution) and every point of the
paper's sweep (both robots, 5 mixes, 3 strategies) the finite model's exact metrics
(model/evaluate.py, tested equal to Storm) are compared with the paper's game simulated
with the exact Bayes filter and the continuous curves (model_error.exact_game, same
settings and cache), under the same bound as the approximation table. Beside the error the
table prints what the candidate costs Storm, measured on one point: the compact model's
states and transitions, its build time, and the time of one 100-round cumulative reward
(``R{"time"}=? [ C<=K ]``, the commonest query shape). The sweep estimate is
30 points x (build + properties x that time) / jobs: measured parts, extrapolated total
(stated as such; a lower bound, see the table's header). Written by ``hrc verify --convergence`` into
results/tables/representations.{csv,md}.
"""

from __future__ import annotations

__all__ = [
    "BELIEF_GRID_CANDIDATE",
    "CANDIDATES",
    "COST_POINT",
    "Candidate",
    "SOURCE_CANDIDATES",
    "choice_table",
    "errors",
    "storm_cost",
    "write_belief_grid",
    "write_choice_table",
    "write_error_sources",
]

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator import __version__, code_digest

from generator.engines.batched import BatchedStormEngine
from generator.engines.compact import check_with_compact
from generator.model.game import build_tables
from generator.model.params import Params
from generator.model.vocabulary import STRATEGY_CODE
from generator.pipeline.markdown import markdown_table
from generator.pipeline.error_sources import (
    ERROR_SOURCES,
    belief_grid_table,
    error_sources_summary,
    error_sources_table,
)
from generator.pipeline.model_error import METRICS, ErrorSettings, error_table
from generator.pipeline.sweep import load_sweep, value_properties
from generator.props.files import NamedProperty, read_properties
from generator.render.prism import COMPACT, horizon_steps, render_model


@dataclass(frozen=True)
class Candidate:
    label: str
    changes: tuple[tuple[str, Any], ...]  # dotted parameter -> value

    def apply(self, params: Params) -> Params:
        for key, value in self.changes:
            params = params.replace(key, value)
        return params


CANDIDATES: tuple[Candidate, ...] = (
    Candidate("levels, r=1", (("fatigue.model", "levels"), ("estimator.resolution", 1))),
    Candidate("levels, r=4", (("fatigue.model", "levels"), ("estimator.resolution", 4))),
    Candidate("spells, r=1", (("fatigue.model", "spells"), ("estimator.resolution", 1))),
    Candidate("spells, r=2", (("fatigue.model", "spells"), ("estimator.resolution", 2))),
    Candidate("spells, r=4", (("fatigue.model", "spells"), ("estimator.resolution", 4))),
    # a finer anchor grid of F(t0) (half a level): does the spells' own rounding limit it?
    Candidate(
        "spells, r=2, d=1/2",
        (("fatigue.model", "spells"), ("estimator.resolution", 2), ("fatigue.anchors_per_level", 2)),
    ),
    Candidate(
        "spells, r=4, d=1/2",
        (("fatigue.model", "spells"), ("estimator.resolution", 4), ("fatigue.anchors_per_level", 2)),
    ),
)
COST_POINT = ("high", 0.5, "single-round")  # the point whose compact model is built


def errors(
    params: Params,
    candidate: Candidate,
    settings: ErrorSettings,
    robots: Sequence[str] | None = None,
    mixes: Sequence[float] | None = None,
) -> pd.DataFrame:
    """One row per (robot, strategy, mix, metric) for one candidate: the approximation
    table's rows for its representation (same game, same cached evaluations)."""
    p = candidate.apply(params)
    rep = p.fatigue.model
    df = error_table(p, robots=robots, mixes=mixes, representations=(rep,), settings=settings)
    tabs = build_tables(p, str(df["robot"].iloc[0]))
    return pd.DataFrame(
        {
            "candidate": candidate.label,
            "robot": df["robot"],
            "strategy": df["strategy"],
            "p": df["p"],
            "metric": df["metric"],
            "diff": df[f"{rep}_diff"],
            "within": df[f"{rep}_within"],
            "fatigue_states": tabs.fatigue_chain.n,
            "estimates": tabs.n_est,
        }
    )


def storm_cost(params: Params, candidate: Candidate, engine: Any = None) -> dict[str, Any]:
    """The candidate's compact model at COST_POINT checked as the paper sweep checks a point:
    every property of the sweep's files (and their values) on the compact form, one build
    and one batched pass (engines/batched/; its build by Storm or by direct.py, as the
    engine chooses), timed whole."""
    robot, mix, model = COST_POINT
    p = candidate.apply(params)
    tables = build_tables(p, robot)
    spec = load_sweep(None)
    props = [q for f in spec.property_files for q in read_properties(path=f)]
    props = [*props, *value_properties(props), NamedProperty("cost_efficiency", 'R{"time"}=? [ F "end" ]', 1)]
    eng = engine or BatchedStormEngine()
    with tempfile.TemporaryDirectory() as tmp:
        full, comp = (render_model(tables, form, mix, Path(tmp)) for form in ("dtmc", COMPACT))
        for m in (full, comp):
            m.path.write_text(m.text)
        t0 = time.perf_counter()
        run = check_with_compact(
            eng,
            full_path=full.path,
            full_text=full.text,
            compact_path=comp.path,
            horizon=horizon_steps(p.rounds),
            properties=props,
            constants={"p": mix, "x": STRATEGY_CODE[model]},
            compact_text=comp.text,
        )
        seconds = time.perf_counter() - t0
    res = run.result("cost_efficiency")
    notes = " ".join(r.note or "" for r in run.results)
    return {
        "compact_states": run.states,
        "compact_transitions": run.transitions,
        "builder": "direct.py" if "built by direct.py" in notes else "Storm",
        "point_s": seconds,
        "properties": len(props),
        "errors": sum(r.error is not None for r in run.results),
        "efficiency": res.value,
    }


def choice_table(
    params: Params,
    *,
    candidates: Sequence[Candidate] = CANDIDATES,
    settings: ErrorSettings = ErrorSettings(),
    jobs: int = 2,
    measure_cost: bool = True,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(summary per candidate, every row)."""
    frames, summary = [], []
    for cand in candidates:
        df = errors(params, cand, settings)
        frames.append(df)
        row: dict[str, Any] = {"candidate": cand.label, "within_bound": f"{int(df['within'].sum())}/{len(df)}"}
        for metric in METRICS:
            g = df[df["metric"] == metric]
            row[f"{metric}_max_abs_diff"] = float(g["diff"].abs().max())
        row["fatigue_states"] = int(df["fatigue_states"].iloc[0])
        row["estimates"] = int(df["estimates"].iloc[0])
        if measure_cost:
            cost = storm_cost(params, cand)
            row.update({k: cost[k] for k in ("compact_states", "compact_transitions", "builder", "point_s")})
            n_points = len(df) // len(METRICS)
            row["sweep_s_estimate"] = n_points * cost["point_s"] / jobs
        summary.append(row)
    return pd.DataFrame(summary), pd.concat(frames, ignore_index=True)


def write_choice_table(
    params: Params, results: Path, settings: ErrorSettings = ErrorSettings(), **kw: Any
) -> list[Path]:
    """results/tables/representations{,_rows}.{csv,md}."""
    summary, rows = choice_table(params, settings=settings, **kw)
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    robot, mix, model = COST_POINT
    head = (
        "# Candidate finite models: error against the paper's game and cost to the Storm sweep\n\n"
        f"Error: all points of the paper's sweep x {len(METRICS)} metrics, finite model "
        f"(exact, forward propagation) vs the game (exact Bayes filter, continuous curves, "
        f"{settings.paths} paths, seed {settings.seed}); bound as in approximation.md. "
        f"Cost: the compact model of {robot}, P(nrm) = {mix:g}, {model}, checked as the "
        "paper sweep checks a point (every property of its files, one build -- by Storm or, "
        "from 2^21 valuations, by engines/batched/direct.py: `builder` -- and one batched "
        "pass; `point_s`, wall seconds); `sweep_s_estimate` = points x point_s / 2 jobs: an "
        "extrapolation from one point, not a measured sweep (it leaves out rendering and "
        "process start-up; `make bench` measures the paper sweep and the spells sweep). "
        "Measured on the machine that ran `hrc verify --convergence`.\n\n"
        f"Provenance: parameters {Path(params.source).name} (digest "
        f"{params.digest()[:16]}), each candidate = those with the changes its label "
        f"names; engine {BatchedStormEngine().version()}; toolkit {__version__}, code digest "
        f"{code_digest()}; regenerate with `hrc verify --convergence`.\n\n"
    )
    return _write(out, head, {"representations": summary, "representations_rows": rows})


# the committed size, the best spells, and the best with half-level anchors (is it the fatigue?)
SOURCE_CANDIDATES = ("spells, r=1", "spells, r=4", "spells, r=4, d=1/2")


def write_error_sources(
    params: Params,
    results: Path,
    settings: ErrorSettings = ErrorSettings(),
    candidates: Sequence[str] = SOURCE_CANDIDATES,
) -> list[Path]:
    """results/tables/error_sources{,_rows}.{csv,md}: for the trust-aware points of each
    candidate, the finite model's error against the game and how much of it each
    ingredient of the finite model causes on its own (model_error.error_sources_table)."""
    by_label = {c.label: c for c in CANDIDATES}
    frames, summaries = [], []
    for label in candidates:
        p = by_label[label].apply(params)
        df = error_sources_table(p, settings=settings)
        frames.append(df.assign(candidate=label))
        summaries.append(error_sources_summary(df).assign(candidate=label))
    rows = pd.concat(frames, ignore_index=True)
    summary = pd.concat(summaries, ignore_index=True)
    rows = rows[["candidate"] + [c for c in rows.columns if c != "candidate"]]
    summary = summary[["candidate"] + [c for c in summary.columns if c != "candidate"]]
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    own = "the candidate's own"
    sources = "; ".join(
        f"`{label}`: belief {belief}, fatigue {fatigue or own}" for label, belief, fatigue in ERROR_SOURCES
    )
    head = (
        "# Where the finite model's error comes from\n\n"
        "For the trust-aware robots (single-round, multi-round) at every point of the "
        "paper's sweep: `model` = the finite model (exact, forward propagation) minus the "
        f"game (exact Bayes filter, nearest-estimate read, continuous curves, "
        f"{settings.paths} paths, seed {settings.seed}); each other column = the game with "
        f"one ingredient of the finite model put back, simulated ({sources}). "
        "`read_split` keeps the exact filter and only draws the strategy's estimate "
        "between the two grid points around h_pre with the projection's mean-preserving "
        "weights; `estimator` is the finite estimator (canonical belief reset every round "
        "plus that rounding); `fatigue_grid` is the finite fatigue chain with the exact "
        "filter. A simulated column is within when |difference| <= the larger of the fixed "
        "tolerance and the two 95 % half-widths combined; the model column uses the "
        "approximation table's bound. Errors of the ingredients do not add: they interact "
        "through the strategy's reads.\n\n"
        f"Provenance: parameters {Path(params.source).name} (digest "
        f"{params.digest()[:16]}), each candidate = those with the changes its label "
        f"names; toolkit {__version__}, code digest {code_digest()}; regenerate with "
        "`hrc verify --convergence`.\n\n"
    )
    return _write(out, head, {"error_sources": summary, "error_sources_rows": rows})


BELIEF_GRID_CANDIDATE = "spells, r=4"  # its resolution; the fatigue is continuous in every row


def write_belief_grid(params: Params, results: Path, settings: ErrorSettings = ErrorSettings()) -> list[Path]:
    """results/tables/belief_grid.{csv,md}: how many finite beliefs an estimator needs to
    follow the game (error_sources.belief_grid_table)."""
    cand = next(c for c in CANDIDATES if c.label == BELIEF_GRID_CANDIDATE)
    p = cand.apply(params)
    df = belief_grid_table(p, settings=settings)
    out = results / "tables"
    out.mkdir(parents=True, exist_ok=True)
    head = (
        "# How large must a finite belief be?\n\n"
        "For the trust-aware robots at every point of the paper's sweep (estimator "
        f"resolution r = {p.estimator.resolution}): the game (exact Bayes filter, "
        f"continuous curves, {settings.paths} paths, seed {settings.seed}) with its belief "
        "replaced by a finite one, simulated, and nothing else changed (fatigue "
        "continuous). `estimate`: the models' estimator (one of the grid estimates, "
        "canonical belief reset every round, mean-preserving split of the posterior mean). "
        "`simplex D=n`: the whole belief kept on the simplex grid of step 1/n (each "
        "probability a multiple of 1/n), split after every Bayes step between the "
        "vertices of its Freudenthal cell with barycentric weights, so the expected belief "
        "is preserved (generator/model/simplex.py). `beliefs`: the finite beliefs the "
        "representation needs, the estimates or the grid beliefs any strategy reaches in "
        f"{p.rounds} rounds (exact count, the larger of the two robots'); a model "
        "carrying it multiplies its state space by that number where today's carries the "
        "estimates. `within`: rows (points x 5 metrics) whose difference to the game is "
        "at most the larger of the fixed tolerance and the two 95 % half-widths "
        "combined.\n\n"
        f"Provenance: parameters {Path(params.source).name} (digest "
        f"{params.digest()[:16]}) with the changes of candidate `{cand.label}`; toolkit "
        f"{__version__}, code digest {code_digest()}; regenerate with "
        "`hrc verify --convergence`.\n\n"
    )
    return _write(out, head, {"belief_grid": df})


def _write(out: Path, head: str, frames: dict[str, pd.DataFrame]) -> list[Path]:
    """Each frame as <name>.csv (every column) and <name>.md (the header, then the table)."""
    files = []
    for name, frame in frames.items():
        frame.to_csv(out / f"{name}.csv", index=False, float_format="%.6g")
        (out / f"{name}.md").write_text(head + markdown_table(frame) + "\n")
        files += [out / f"{name}.csv", out / f"{name}.md"]
    return files
