"""Calibration (issue 17): how close can the paper's model come to its own Tables 3-5?

``hrc calibrate [calibration.toml]`` searches the free parameters of the calibration file
(bounds and reasons there; the paper-stated values stay fixed) for the parameter set whose
Tables 3-5 (high robot, multi-round vs no-trust and vs single-round, 5 task mixes) come
closest to the paper's: first the number of sign agreements, then the magnitudes
(objective.py). Candidates must be admissible (admissible.py: the worked example, stochastic
matrices, monotone fatigue); the search is a seeded Latin-hypercube screen, Nelder-Mead and
one sensitivity step per parameter (search.py), every evaluation a 15-point sweep through
the runner (cached: a rerun resumes). It writes the calibrated parameter file
(params_file.py) and results/calibration/ (outputs.py, analysis.py: cells, evaluations,
conflict analysis, sensitivity, trace figure, README).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.paths import ROOT
from generator.pipeline.sweep import run_point
from generator.studies.calibrate.analysis import cells_table, conflicts, contested_cells, influences
from generator.studies.calibrate.config import (
    DEFAULT_CALIBRATED_PARAMS,
    DEFAULT_CALIBRATION,
    DEFAULT_OUT,
    CalibrationConfig,
    CalibrationError,
    load_calibration,
)
from generator.studies.calibrate.objective import cell_name
from generator.studies.calibrate.outputs import (
    trace_figure,
    write_cells,
    write_conflicts,
    write_evaluations,
    write_influences,
)
from generator.studies.calibrate.params_file import environment, write_calibrated
from generator.studies.calibrate.search import Evaluation, Search

__all__ = ["CalibrationError", "CalibrationRun", "calibrate", "load_calibration"]


@dataclass(frozen=True)
class CalibrationRun:
    config: CalibrationConfig
    evaluations: tuple[Evaluation, ...]
    default: Evaluation
    best: Evaluation
    params_file: Path
    paths: tuple[Path, ...]
    wall_seconds: float
    points_run: int  # sweep points checked in this run
    points_cached: int  # sweep points whose record came from the cache

    @property
    def n_cells(self) -> int:
        return len(self.config.cells())


def _rel(p: Path) -> str:
    p = Path(p).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _fatigue_model(cfg: CalibrationConfig, search: Search) -> str:
    fixed = dict(cfg.fixed)
    if "fatigue.model" in fixed:
        return str(fixed["fatigue.model"])
    return str(getattr(search.base.fatigue, "model", "levels"))


def calibrate(
    config_file: Path | None = None,
    *,
    out: Path | None = None,
    params_out: Path | None = None,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    point_fn: Any = None,
) -> CalibrationRun:
    t0 = time.perf_counter()
    src = Path(config_file) if config_file else DEFAULT_CALIBRATION
    cfg = load_calibration(src)
    out_dir = Path(out) if out else DEFAULT_OUT
    params_path = Path(params_out) if params_out else DEFAULT_CALIBRATED_PARAMS
    rec_dir = out_dir / "records" / cfg.name
    rec_dir.mkdir(parents=True, exist_ok=True)
    search = Search(
        cfg,
        rec_dir,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        force=force,
        progress=progress,
        point_fn=point_fn or run_point,
    )
    search.run()
    evals = tuple(search.evaluations)
    default = evals[0]
    if not default.ok:
        raise CalibrationError(f"{src}: the default parameter set could not be scored: {'; '.join(default.reasons)}")
    best = search.best()  # the calibrated set (a sensitivity step may win)
    base = search.search_optimum()  # where the sensitivity steps start
    keys = [p.key for p in cfg.free]
    infl = influences(evals, keys, base, search.defaults)
    by_key = {i.parameter: i for i in infl}
    step_pct = 100 * cfg.budget.sensitivity_step
    notes = {}
    for p in cfg.free:
        i = by_key[p.key]
        sens = (
            f"step {i.step:+.4g} at evaluation {base.index}: signs {i.d_signs:+d}, magnitude {i.d_magnitude:+.3g}"
            if i.d_signs is not None
            else "sensitivity not measured"
        )
        notes[p.key] = (
            f"[fitted] default {search.defaults[p.key]!r}, bounds [{p.lo:g}, "
            f"{p.hi:g}]; {sens}; rank corr. signs {i.rho_signs:+.2f}"
        )
    fitted = tuple((k, dict(best.values).get(k, search.defaults[k])) for k in keys)
    model = _fatigue_model(cfg, search)
    model_note = (
        "# Fatigue representation calibrated: spells (issue 16)."
        if model == "spells"
        else "# NOTE: calibrated on the fatigue LEVEL chain (fatigue.model = levels): it fits\n"
        "# that approximation's error too; re-run on spells once available."
    )
    b = cfg.budget
    budget_text = (
        f"1 default + {b.screen} Latin-hypercube + <= {b.local} Nelder-Mead"
        + (f" + {len(keys)} sensitivity" if b.sensitivity else "")
        + f" evaluations of {len(cfg.mixes) * 3} points"
    )
    header = dict(
        config=_rel(src),
        base=_rel(cfg.params_file),
        step_pct=f"{step_pct:g}",
        n_cells=len(cfg.cells()),
        robot=cfg.robot,
        signs=best.score.signs,
        default_signs=default.score.signs,
        median=best.score.median_abs_log,
        default_median=default.score.median_abs_log,
        budget=budget_text,
        seed=b.seed,
        model_note=model_note,
    )
    write_calibrated(cfg.params_file, params_path, fitted, cfg.fixed, notes, header)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = write_cells(cells_table(default, best, cfg.objective.near_zero), out_dir)
    paths.append(write_evaluations(evals, keys, search.defaults, out_dir))
    crows = conflicts(evals, best)
    paths += write_conflicts(crows, out_dir)
    paths += write_influences(infl, out_dir)
    paths += trace_figure(evals, len(cfg.cells()), out_dir)
    wall = time.perf_counter() - t0
    readme = out_dir / "README.md"
    readme.write_text(
        environment()
        .get_template("README.md.j2")
        .render(
            cfg=cfg,
            config=_rel(src),
            params_out=_rel(params_path),
            budget=budget_text,
            default=default,
            best=best,
            base=base,
            evals=evals,
            fitted=dict(fitted),
            defaults=search.defaults,
            influences=infl,
            conflicts=crows,
            contested=[cell_name(c) for c in contested_cells(evals, best)],
            model=model,
            wall=wall,
            n_cells=len(cfg.cells()),
            median_alt=min(
                ((e.score.median_abs_log, e.index) for e in evals if e.ok and e.score.signs == best.score.signs)
            ),
            still_disagree=[cell_name(s.cell) for s in best.score.cells if not s.agrees],
            fixed_text=", ".join(f"{k} = {v!r}" for k, v in cfg.fixed),
            n_ok=sum(e.ok for e in evals),
            n_bad=sum(not e.ok for e in evals),
            points_run=search.points_run,
            points_cached=search.points_cached,
            points=len(cfg.mixes) * 3,
            md={p.stem: p.read_text().split("\n", 2)[2] for p in paths if p.suffix == ".md"},
        )
    )
    paths.append(readme)
    return CalibrationRun(
        cfg, evals, default, best, params_path, tuple(paths), wall, search.points_run, search.points_cached
    )
