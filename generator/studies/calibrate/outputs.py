"""Everything the calibration writes into its results folder: the cells (default vs
calibrated vs paper), every evaluation, the conflict analysis, the parameters that matter,
the optimiser's trace (figure) and the README that ties them together."""

from __future__ import annotations

__all__ = ["PHASE_COLOURS", "trace_figure", "write_cells", "write_conflicts", "write_evaluations", "write_influences"]

import csv
import math
from pathlib import Path
from typing import Any, Sequence

import pandas as pd
from matplotlib.figure import Figure

from generator.pipeline.markdown import markdown_table
from generator.pipeline.plotting import save, style
from generator.studies.calibrate.analysis import ConstraintRow, Influence
from generator.studies.calibrate.objective import cell_name
from generator.studies.calibrate.search import Evaluation

PHASE_COLOURS = {"default": "k", "screen": "tab:blue", "local": "tab:orange", "sensitivity": "tab:green"}


def _write(df: pd.DataFrame, out: Path, stem: str, title: str, floatfmt: str = ".4g") -> list[Path]:
    csv_path, md_path = out / f"{stem}.csv", out / f"{stem}.md"
    df.to_csv(csv_path, index=False, float_format="%.10g")
    md_path.write_text(f"# {title}\n\n" + markdown_table(df, floatfmt=floatfmt) + "\n")
    return [csv_path, md_path]


def write_cells(rows: Sequence[dict[str, Any]], out: Path) -> list[Path]:
    return _write(
        pd.DataFrame(rows),
        out,
        "cells",
        "Tables 3-5 (high robot): paper vs default vs calibrated, % relative difference of multi-round",
        floatfmt=".3g",
    )


def write_evaluations(evals: Sequence[Evaluation], keys: Sequence[str], defaults: dict[str, Any], out: Path) -> Path:
    path = out / "evaluations.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(
            [
                "index",
                "phase",
                *keys,
                "admissible",
                "reasons",
                "signs",
                "magnitude",
                "objective",
                "median_abs_log",
                "seconds",
                "points_cached",
                "agreeing_cells",
            ]
        )
        for e in evals:
            v = dict(defaults) | dict(e.values)
            sc = e.score
            w.writerow(
                [
                    e.index,
                    e.phase,
                    *[v[k] for k in keys],
                    not e.reasons,
                    "; ".join(e.reasons),
                    sc.signs if sc else "",
                    f"{sc.magnitude:.6g}" if sc else "",
                    f"{e.objective:.6g}",
                    f"{sc.median_abs_log:.6g}" if sc else "",
                    f"{e.seconds:.3g}",
                    e.points_cached,
                    "".join("1" if s.agrees else "0" for s in sc.cells) if sc else "",
                ]
            )
    return path


def write_conflicts(rows: Sequence[ConstraintRow], out: Path) -> list[Path]:
    df = pd.DataFrame(
        [
            {
                "cells required to agree": r.label,
                "evaluations satisfying": r.satisfied_by,
                "best signs": r.best_signs if r.best_signs is not None else "none",
                "best magnitude": r.best_magnitude if r.best_magnitude is not None else math.nan,
                "best evaluation": r.best_index if r.best_index is not None else "",
                "cells still disagreeing there": ", ".join(cell_name(c) for c in r.still_disagree),
                "cells disagreeing in every such evaluation": ", ".join(cell_name(c) for c in r.never_with),
                "closest value of the cell (evaluation)": (
                    f"{r.closest[0]:+.3g} ({r.closest[1]})" if r.closest else ""
                ),
            }
            for r in rows
        ]
    )
    return _write(df, out, "conflicts", "Best objective per constraint set (from the evaluations of the search)")


def write_influences(rows: Sequence[Influence], out: Path) -> list[Path]:
    df = pd.DataFrame(
        [
            {
                "parameter": r.parameter,
                "rank corr. with signs": r.rho_signs,
                "rank corr. with magnitude": r.rho_magnitude,
                "step at optimum": r.step if r.step is not None else math.nan,
                "d signs": r.d_signs if r.d_signs is not None else "",
                "d magnitude": r.d_magnitude if r.d_magnitude is not None else math.nan,
                "cells flipped": ", ".join(r.flips),
            }
            for r in rows
        ]
    )
    return _write(
        df,
        out,
        "sensitivity",
        "Which parameters matter: Spearman rank correlation "
        "over the screen and local evaluations, and one step at the optimum",
    )


def trace_figure(evals: Sequence[Evaluation], n_cells: int, out: Path) -> list[Path]:
    with style():
        fig = Figure(figsize=(8.0, 5.2), layout="constrained")
        ax_s, ax_m = fig.subplots(2, 1, sharex=True)
        best_s, best_m, cur = [], [], None
        for e in evals:
            if e.ok and (cur is None or e.objective < cur.objective):
                cur = e
            best_s.append(cur.score.signs if cur else math.nan)
            best_m.append(cur.score.magnitude if cur else math.nan)
        xs = [e.index for e in evals]
        for phase, colour in PHASE_COLOURS.items():
            pts = [e for e in evals if e.phase == phase]
            ok = [e for e in pts if e.ok]
            bad = [e for e in pts if not e.ok]
            ax_s.plot(
                [e.index for e in ok],
                [e.score.signs for e in ok],
                "o",
                ms=3.5,
                color=colour,
                label=f"{phase} ({len(pts)})",
            )
            ax_m.plot([e.index for e in ok], [e.score.magnitude for e in ok], "o", ms=3.5, color=colour)
            if bad:
                ax_s.plot([e.index for e in bad], [0] * len(bad), "x", ms=4, color=colour)
        ax_s.step(xs, best_s, where="post", color="0.3", lw=1, label="best so far")
        ax_m.step(xs, best_m, where="post", color="0.3", lw=1)
        ax_s.axhline(n_cells, color="tab:red", lw=0.6, ls="--")
        ax_s.set_ylabel(f"sign agreements (of {n_cells})")
        ax_s.set_title("calibration trace: x = inadmissible or failed (at 0)")
        ax_s.legend(fontsize=7, ncols=3)
        ax_m.set_yscale("log")
        ax_m.set_ylabel("magnitude term (log scale)")
        ax_m.set_xlabel("evaluation")
        for ax in (ax_s, ax_m):
            ax.grid(lw=0.3, alpha=0.6)
    return save(fig, out, "trace")
