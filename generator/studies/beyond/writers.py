"""The studies' files: results/beyond/{optimality_gap,robustness}.{csv,md,png,svg} and
parametric_robustness.json. :func:`write_beyond` runs the studies and writes them;
:func:`render_beyond` rewrites the tables and figures from the CSV/JSON (no model checking);
``hrc beyond`` (generator/cli/beyond.py) runs them.
Every row carries provenance: model sha256, engine version, rounds used and the bound type."""

from __future__ import annotations

__all__ = ["gap_figure", "render_beyond", "robustness_figure", "write_beyond"]

import json
import math
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import pandas as pd
from matplotlib.figure import Figure

from generator.model.params import Params, load_params
from generator.paths import RESULTS
from generator.pipeline.markdown import markdown_table
from generator.pipeline.plotting import save, style
from generator.pipeline.figures import STRATEGY_COLOURS
from generator.studies.beyond.common import STRATEGY_COLUMNS, STRATEGY_NAMES
from generator.studies.beyond.gap import GAP_MIXES, SMALL_HORIZON, derived_gap_columns, optimality_gap
from generator.studies.beyond.robustness import (
    PARAMETRIC_ROUNDS,
    SWEEP_PS,
    accuracy_ranges,
    fmt_intervals,
    parametric_robustness,
    robustness,
)


def gap_figure(df: pd.DataFrame, out_dir: Path) -> list[Path]:
    with style():
        fig = Figure(figsize=(10, 4), layout="constrained")
        ax1, ax2 = fig.subplots(1, 2)
        main = df[df["rounds"] == df["rounds"].max()].sort_values("p")
        n = int(main["rounds"].iloc[0])
        p = main["p"]
        ax1.fill_between(
            p,
            main["pomdp_lower_best"],
            main["pomdp_upper"],
            color="tab:purple",
            alpha=0.15,
            label="POMDP optimum lies here",
        )
        for col, lab, st in (
            ("mdp_unconstrained", "MDP (trust seen), unconstrained", "k--"),
            ("mdp_constrained", "MDP, accuracy >= req.", "k-"),
            ("pomdp_upper", "POMDP upper (discretisation)", "m:"),
            ("pomdp_lower", "POMDP lower (Storm unfolding)", "m-."),
        ):
            ax1.plot(p, main[col], st, label=lab)
        for x, short in STRATEGY_COLUMNS:
            name = STRATEGY_NAMES[x]
            ax1.plot(
                p, main[f"{short}_eff"], "o-", color=STRATEGY_COLOURS[name], label=f"{name} (ISTSG)" if x == 2 else name
            )
        ax1.set_xlabel("task mix P(nrm) = design mix")
        ax1.set_ylabel("efficiency R{time}")
        ax1.set_title(f"efficiency, high robot, {n} rounds")
        ax1.legend(fontsize=7)
        width = 0.035
        for k, (col, lab) in enumerate(
            (
                ("istsg_pct_pomdp_upper", "of POMDP upper bound"),
                ("istsg_pct_mdp_constrained", "of MDP constrained optimum"),
                ("istsg_pct_mdp_unconstrained", "of MDP unconstrained optimum"),
            )
        ):
            ax2.bar(p + (k - 1) * width, main[col], width=width, label=lab)
        ax2.axhline(100, color="k", lw=0.8)
        lo = min(main[["istsg_pct_pomdp_upper", "istsg_pct_mdp_constrained", "istsg_pct_mdp_unconstrained"]].min())
        ax2.set_ylim(max(0.0, math.floor(lo / 5) * 5 - 5), 101)
        ax2.set_xlabel("task mix P(nrm)")
        ax2.set_ylabel("ISTSG efficiency, % of benchmark")
        ax2.set_title("ISTSG as a share of the optima")
        ax2.legend(fontsize=7, loc="lower right")
    return save(fig, out_dir, "optimality_gap")


def robustness_figure(df: pd.DataFrame, par: Mapping[str, Any] | None, out_dir: Path, threshold: float) -> list[Path]:
    with style():
        fig = Figure(figsize=(12, 3.8), layout="constrained")
        axes = fig.subplots(1, 3 if par else 2)
        n = int(df["rounds"].iloc[0])
        p0 = float(df["design_mix"].iloc[0])
        for name, g in df.sort_values("p").groupby("strategy", sort=False):
            axes[0].plot(g["p"], g["efficiency"], "o-", color=STRATEGY_COLOURS[name], label=name, ms=3)
            axes[1].plot(g["p"], g["accuracy"], "o-", color=STRATEGY_COLOURS[name], label=name, ms=3)
        if "matched_design_efficiency" in df.columns:
            mt = df[df["matched_design_efficiency"].notna()]
            if not mt.empty:
                axes[0].plot(
                    mt["p"],
                    mt["matched_design_efficiency"],
                    "D",
                    mfc="none",
                    color="tab:green",
                    label="ISTSG designed for p",
                )
                axes[1].plot(
                    mt["p"],
                    mt["matched_design_accuracy"],
                    "D",
                    mfc="none",
                    color="tab:green",
                    label="ISTSG designed for p",
                )
        for ax in axes:
            ax.axvline(p0, color="k", lw=0.6, ls=":")
            ax.set_xlabel("true task mix P(nrm)")
        axes[0].set_ylabel("efficiency R{time}")
        axes[0].set_title(f"efficiency, tables for p0={p0:g}, {n} rounds")
        axes[1].axhline(threshold, color="tab:red", lw=0.8, ls="--", label=f"requirement {threshold:g}")
        axes[1].set_ylabel("accuracy R{c_rate}")
        axes[1].set_title(f"accuracy, {n} rounds (float sweep)")
        axes[0].legend(fontsize=7)
        axes[1].legend(fontsize=7)
        if par:
            ax = axes[2]
            for x, e in par["strategies"].items():
                name = e["strategy"]
                ax.plot(
                    e["curve"]["p"], e["curve"]["accuracy"], "-", color=STRATEGY_COLOURS[name], label=f"{name} (exact)"
                )
                pts = [c for c in e["point_checks"] if c["property"] == "accuracy"]
                ax.plot([c["p"] for c in pts], [c["float_check"] for c in pts], "x", color="k", ms=5)
            ax.axhline(threshold, color="tab:red", lw=0.8, ls="--")
            ax.set_ylabel("accuracy")
            ax.set_title(f"exact in p, {par['rounds']} rounds (x = float checks)")
            ax.legend(fontsize=7)
    return save(fig, out_dir, "robustness")


def _gap_markdown(df: pd.DataFrame) -> str:
    lines = ["# Optimality gap: ISTSG against the full-information and observation-based optima", ""]
    thr = df["accuracy_requirement"].iloc[0]
    for n, g in df.groupby("rounds", sort=False):
        g = g.sort_values("p", ascending=False)
        lines += [f"## {n} rounds (high robot; DTMC strategies at p = their design mix)", ""]
        vals = g[
            [
                "p",
                "nt_eff",
                "sr_eff",
                "istsg_eff",
                "istsg_acc",
                "pomdp_lower",
                "pomdp_lower_completed",
                "pomdp_lower_best",
                "pomdp_upper",
                "mdp_constrained",
                "mdp_unconstrained",
                "mdp_unconstrained_acc",
            ]
        ].rename(
            columns={
                "nt_eff": "no-trust",
                "sr_eff": "single-round",
                "istsg_eff": "ISTSG",
                "istsg_acc": "ISTSG acc",
                "pomdp_lower": "POMDP lower (unfolding)",
                "pomdp_lower_completed": "unfolding complete",
                "pomdp_lower_best": "POMDP lower (best)",
                "pomdp_upper": "POMDP upper (discr.)",
                "mdp_constrained": f"MDP acc>={thr:g}",
                "mdp_unconstrained": "MDP unconstr.",
                "mdp_unconstrained_acc": "its acc",
            }
        )
        lines += [markdown_table(vals, floatfmt=".2f", formats={"p": ".1f", "ISTSG acc": ".4f", "its acc": ".4f"}), ""]
        pct = g[
            [
                "p",
                "istsg_pct_pomdp_lower",
                "istsg_pct_pomdp_upper",
                "istsg_pct_mdp_constrained",
                "istsg_pct_mdp_unconstrained",
                "obs_constrained_upper",
                "istsg_pct_obs_constrained_upper",
                "mdp_multi_s",
                "pomdp_lower_s",
                "pomdp_upper_s",
            ]
        ].rename(
            columns={
                "obs_constrained_upper": "obs.+acc. upper",
                "istsg_pct_obs_constrained_upper": "% of obs.+acc. upper",
                "istsg_pct_pomdp_lower": "% of POMDP lower",
                "istsg_pct_pomdp_upper": "% of POMDP upper",
                "istsg_pct_mdp_constrained": "% of MDP constr.",
                "istsg_pct_mdp_unconstrained": "% of MDP unconstr.",
                "mdp_multi_s": "multi-obj. s",
                "pomdp_lower_s": "unfolding s",
                "pomdp_upper_s": "discr. s",
            }
        )
        lines += [
            "ISTSG efficiency as a percentage of each benchmark (and run times):",
            "",
            markdown_table(pct, floatfmt=".2f", formats={"p": ".1f"}),
            "",
        ]
    r0 = df.iloc[0]
    lines += [
        "## Reading the table",
        "",
        f"* Bound types: {r0['bound_types']}.",
        f"* POMDP limits: {r0['pomdp_limits']}.",
        "* `POMDP lower (best)` is the larger of Storm's unfolding bound and the best DTMC strategy value: the "
        "DTMC robot is an observation-based (randomised, finite-memory) controller of the same POMDP, so its value "
        "is achievable by an observation-based robot. The POMDP optimum lies in [POMDP lower (best), POMDP upper].",
        "* `obs.+acc. upper` = min(MDP acc>=req., POMDP optimum if the unfolding completed, else POMDP upper): no observation-based robot that meets the "
        "accuracy requirement can be more efficient (Storm computes neither a constrained POMDP optimum nor a "
        "scheduler for the multi-objective query).",
        "* The POMDP values are for the unconstrained objective (Storm has no multi-objective POMDP analysis); "
        "the MDP values are for a robot that sees the hidden trust, an upper bound for any real robot.",
        "* No MDP value is ever presented as a POMDP value.",
        "",
        "## Provenance",
        "",
    ]
    prov = df[
        [
            "rounds",
            "p",
            "dtmc_model",
            "dtmc_sha256",
            "mdp_model",
            "mdp_sha256",
            "pomdp_model",
            "pomdp_sha256",
            "engine",
            "strategy_source",
        ]
    ].copy()
    for c in ("dtmc_sha256", "mdp_sha256", "pomdp_sha256"):
        prov[c] = prov[c].str[:16]
    lines += [markdown_table(prov), ""]
    errs = df[[c for c in df.columns if c.endswith("_error")]].dropna(how="all")
    if not errs.empty:
        lines += ["## Errors", "", markdown_table(errs), ""]
    return "\n".join(lines) + "\n"


def _robust_markdown(df: pd.DataFrame, ranges: pd.DataFrame, par: Mapping[str, Any] | None) -> str:
    n = int(df["rounds"].iloc[0])
    p0 = df["design_mix"].iloc[0]
    thr = None
    lines = [
        "# Robustness to task-mix shift",
        "",
        f"Strategy tables of `{df['model'].iloc[0]}` (designed for p0 = {p0:g}) kept fixed; true task mix p varied.",
        "",
        f"## Float sweep, {n} rounds (sound value iteration)",
        "",
    ]
    eff = df.pivot(index="p", columns="strategy", values="efficiency")
    acc = df.pivot(index="p", columns="strategy", values="accuracy")
    order = [s for s in STRATEGY_NAMES.values() if s in eff.columns]
    tab = pd.DataFrame({"p": eff.index})
    for s in order:
        tab[f"eff {s}"] = eff[s].values
    for s in order:
        tab[f"acc {s}"] = acc[s].values
    eff_formats = {c: ".2f" for c in tab.columns if c.startswith("eff")}
    lines += [markdown_table(tab, floatfmt=".4f", formats=eff_formats | {"p": ".1f"}), ""]
    mt = df[(df["x"] == 2) & df["matched_design_efficiency"].notna()]
    if not mt.empty:
        lines += [
            f"ISTSG with the p0 = {p0:g} tables against ISTSG designed for the true p (files "
            "`hrc_<robot>_p<p>.pm`, where they exist):",
            "",
            markdown_table(
                mt[
                    [
                        "p",
                        "efficiency",
                        "matched_design_efficiency",
                        "efficiency_pct_of_matched",
                        "accuracy",
                        "matched_design_accuracy",
                    ]
                ].rename(
                    columns={
                        "efficiency": f"eff (p0={p0:g} tables)",
                        "matched_design_efficiency": "eff (tables for p)",
                        "efficiency_pct_of_matched": "% of matched",
                        "accuracy": f"acc (p0={p0:g})",
                        "matched_design_accuracy": "acc (matched)",
                    }
                ),
                floatfmt=".4f",
                formats={
                    "p": ".1f",
                    f"eff (p0={p0:g} tables)": ".2f",
                    "eff (tables for p)": ".2f",
                    "% of matched": ".2f",
                },
            ),
            "",
        ]
    lines += [
        "Where accuracy meets the requirement (grid points; crossings linearly interpolated between grid points):",
        "",
        markdown_table(ranges, floatfmt=".4f"),
        "",
    ]
    if par:
        thr = par["accuracy_requirement"]
        lines += [
            f"## Exact (parametric engine), {par['rounds']} rounds",
            "",
            f"Model {par['model']} (sha256 {par['model_sha256'][:16]}); strategy tables identical to the "
            f"{n}-round file: {par['strategy_tables_match_full_model']}. Engine {par['engine']}.",
            "",
        ]
        rows = []
        for x, e in par["strategies"].items():
            rows.append(
                {
                    "strategy": e["strategy"],
                    "states": e["states"],
                    "build s": e["build_seconds"],
                    "check s": e["check_seconds"],
                    "degree eff (num, den)": str(tuple(e["functions"]["efficiency"]["degree_num_den"])),
                    "degree acc (num, den)": str(tuple(e["functions"]["accuracy"]["degree_num_den"])),
                    "max |exact - float|": e["max_abs_diff"],
                    f"p with accuracy >= {thr:g} (exact)": fmt_intervals(e["accuracy_ge_requirement"], 4),
                }
            )
        lines += [
            markdown_table(pd.DataFrame(rows), floatfmt=".3g"),
            "",
            "Point checks (exact rational function vs float build):",
            "",
        ]
        pc = [
            {
                "strategy": e["strategy"],
                **{k: c[k] for k in ("p", "property", "exact_float", "float_check", "abs_diff")},
            }
            for e in par["strategies"].values()
            for c in e["point_checks"]
        ]
        lines += [
            markdown_table(pd.DataFrame(pc), floatfmt=".10g"),
            "",
            "The full rational functions are in `parametric_robustness.json`. Accuracy is a per-round rate, so "
            f"its p-range on {par['rounds']} rounds is indicative for, not equal to, the {n}-round range.",
            "",
        ]
    lines += [
        "## Provenance",
        "",
        markdown_table(df[["rounds", "model", "model_sha256", "engine", "bound_type"]].drop_duplicates()),
        "",
    ]
    return "\n".join(lines) + "\n"


def write_beyond(
    results_dir: Path | str = RESULTS,
    *,
    params: Params | None = None,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Run the three studies and write results/beyond/ (CSV, Markdown, JSON, PNG + SVG).

    ``quick`` (smoke test): p=0.5 only, robustness at p in {0, 0.5, 1}, parametric on 4 rounds,
    no small-horizon POMDP rows."""
    results_dir = Path(results_dir)
    out = results_dir / "beyond"
    out.mkdir(parents=True, exist_ok=True)
    params = params or load_params()
    say = progress or (lambda _msg: None)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    mixes = (0.5,) if quick else GAP_MIXES
    frames = [optimality_gap(params, mixes=mixes, results_dir=results_dir, progress=say)]
    if not quick:
        frames.append(optimality_gap(params, mixes=mixes, rounds=SMALL_HORIZON, results_dir=results_dir, progress=say))
    gap = pd.concat(frames, ignore_index=True)
    timings["optimality_gap"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    rob = robustness(params, ps=(0.0, 0.5, 1.0) if quick else SWEEP_PS, results_dir=results_dir, progress=say)
    timings["robustness"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    par = parametric_robustness(params, rounds=4 if quick else PARAMETRIC_ROUNDS, progress=say)
    timings["parametric_robustness"] = time.perf_counter() - t0
    gap.to_csv(out / "optimality_gap.csv", index=False)
    rob.to_csv(out / "robustness.csv", index=False)
    (out / "parametric_robustness.json").write_text(json.dumps({**par, "timings_seconds": timings}, indent=1) + "\n")
    say("timings: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()))
    return [out / "optimality_gap.csv", out / "robustness.csv", out / "parametric_robustness.json"] + render_beyond(
        results_dir, threshold=params.accuracy_requirement
    )


def render_beyond(results_dir: Path | str = RESULTS, *, threshold: float | None = None) -> list[Path]:
    """(Re)write the Markdown tables and the figures of results/beyond/ from its CSV and JSON
    files (no model checking)."""
    out = Path(results_dir) / "beyond"
    gap = pd.read_csv(out / "optimality_gap.csv")
    rob = pd.read_csv(out / "robustness.csv")
    par = json.loads((out / "parametric_robustness.json").read_text())
    thr = float(gap["accuracy_requirement"].iloc[0]) if threshold is None else threshold
    derived = pd.DataFrame([derived_gap_columns(r, thr) for r in gap.to_dict("records")])
    gap = pd.concat([gap.drop(columns=[c for c in derived.columns if c in gap.columns]), derived], axis=1)
    gap.to_csv(out / "optimality_gap.csv", index=False)
    ranges = accuracy_ranges(rob, thr)
    (out / "optimality_gap.md").write_text(_gap_markdown(gap))
    (out / "robustness.md").write_text(_robust_markdown(rob, ranges, par))
    paths = [out / "optimality_gap.md", out / "robustness.md"]
    paths += gap_figure(gap, out)
    paths += robustness_figure(rob, par, out, thr)
    return paths
