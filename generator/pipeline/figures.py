"""Figures: the model's building blocks (paper Figs. 6-8) and the sweep results (Figs. 11-14).

Every ``figN_*`` function writes ``figN_<name>.png`` (dpi 120) and ``figN_<name>.svg`` into
``out_dir`` (created if missing) and returns the two paths. Output is byte-identical
between runs: figures are drawn on stand-alone :class:`matplotlib.figure.Figure` objects
(no pyplot state), under matplotlib's default style with a fixed ``svg.hashsalt``, and
saved without dates or software stamps.

The plotted series come from small pure helpers (``fatigue_series``, ``trust_series``,
``intervention_series``, ``result_table``) so that tests can check the numbers without
reading pixels.

Result figures take a :class:`pandas.DataFrame` with one row per (robot, strategy, p) and
columns ``robot``, ``strategy``, ``p`` (P(nrm)) and the metrics ``trust_end``,
``efficiency``, ``fatigue_end``, ``accuracy``. Task mixes are shown as "[p, 1-p]" in the
paper's order (0.9 -> 0.1).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from generator.model import fatigue as fat
from generator.model.game import build_tables
from generator.model.human import check_probability
from generator.model.params import SCENARIO_KINDS, TASKS, TRUST_LEVELS, Params
from generator.model.strategies import MODELS
from generator.pipeline.plotting import save, style

DEFAULT_FATIGUE_PATTERN: tuple[tuple[bool, int], ...] = ((True, 40), (False, 30), (True, 30))
TASK_COLOURS = {"nrm": "tab:blue", "cpx": "tab:red"}
TASK_NAMES = {"nrm": "normal (nrm)", "cpx": "complex (cpx)"}
STRATEGY_COLOURS = {"no-trust": "tab:gray", "single-round": "tab:orange",
                    "multi-round": "tab:green"}
ROBOT_STYLES = {"high": "-", "low": "--"}
METRICS: tuple[str, ...] = ("trust_end", "efficiency", "fatigue_end", "accuracy")
_KIND_TITLES = {"unchecked": "executed, unchecked", "check_success": "checked, success",
                "check_failure": "checked, failure", "quit": "robot quits"}


# --------------------------------------------------------------------------- saving

_style, _save = style, save  # the one style/save helper (pipeline/plotting.py)


def _new_figure(**kwargs) -> Figure:
    """A stand-alone Figure (no pyplot registry, nothing to close, nothing leaks)."""
    return Figure(**kwargs)


# --------------------------------------------------------------------------- Fig. 6

def expand_pattern(spells: Sequence[tuple[bool, int]]) -> list[bool]:
    """[(work?, rounds), ...] -> one boolean per round (True = work)."""
    out: list[bool] = []
    for work, n in spells:
        if n < 0:
            raise ValueError(f"fatigue pattern: negative spell length {n}")
        out.extend([bool(work)] * int(n))
    return out


def fatigue_series(params: Params, pattern: Sequence[bool] | None = None
                   ) -> dict[str, np.ndarray]:
    """The two Fig. 6 series along a work (True) / rest (False) pattern.

    ``t``: rounds 0..len(pattern); ``continuous``: the exact curve
    (:func:`fatigue.continuous_curve`, F(0) = 0); ``chain``: the expected fatigue
    E[level] * F_max / levels of the discretised level chain started at level 0 (the
    same rested start), the distribution pushed through the work/rest level tables;
    ``chain_level``: the same expectation in level units.
    """
    pat = list(expand_pattern(DEFAULT_FATIGUE_PATTERN) if pattern is None else pattern)
    f = params.fatigue
    tables = build_tables(params, next(iter(params.robots)))
    mats = tables.fatigue_np
    levels = np.arange(tables.n_fat, dtype=float)
    dist = np.zeros(tables.n_fat)
    dist[0] = 1.0
    expected = [float(dist @ levels)]
    for work in pat:
        dist = dist @ mats["work" if work else "rest"]
        expected.append(float(dist @ levels))
    chain_level = np.array(expected)
    return {"t": np.arange(len(pat) + 1, dtype=float),
            "continuous": fat.continuous_curve(f, pat),
            "chain": chain_level * f.F_max / f.levels,
            "chain_level": chain_level,
            "work": np.array(pat, dtype=bool)}


def _spells(pattern: np.ndarray) -> list[tuple[bool, int, int]]:
    """(work?, start round, end round) for each maximal spell."""
    out: list[tuple[bool, int, int]] = []
    start = 0
    for i in range(1, len(pattern) + 1):
        if i == len(pattern) or pattern[i] != pattern[start]:
            out.append((bool(pattern[start]), start, i))
            start = i
    return out


def build_fig6(params: Params, pattern: Sequence[bool] | None = None) -> Figure:
    s = fatigue_series(params, pattern)
    f = params.fatigue
    with _style():
        fig = _new_figure(figsize=(7.0, 4.0))
        ax = fig.add_subplot()
        rest_label = "rest spell"
        for work, a, b in _spells(s["work"]):
            if not work:
                ax.axvspan(a, b, color="0.9", zorder=0, label=rest_label)
                rest_label = "_nolegend_"
        ax.plot(s["t"], s["continuous"], color="tab:blue", lw=2,
                label="continuous model F(t) (eqs. 8-9)")
        ax.plot(s["t"], s["chain"], color="tab:red", lw=1.5, ls="--",
                label=f"discretised level chain: E[level]\u00b7F_max/{f.levels}")
        ax.set_xlim(0, s["t"][-1])
        ax.set_ylim(0, f.F_max * 1.05)
        ax.set_xlabel("round t (work/rest pattern: " + ", ".join(
            f"{b - a} {'work' if w else 'rest'}" for w, a, b in _spells(s["work"])) + ")")
        ax.set_ylabel("fatigue F")
        ax.set_title(f"Fig. 6: human fatigue (k_work={f.k_work:g}, t_half={f.t_half:g}, "
                     f"k_rest={f.k_rest:g}, F_max={f.F_max:g})")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
        fig.tight_layout()
    return fig


def fig6_fatigue(params: Params, out_dir: str | Path,
                 pattern: Sequence[bool] | None = None) -> list[Path]:
    """Continuous fatigue curve vs the expected level of the discretised chain."""
    return _save(build_fig6(params, pattern), out_dir, "fig6_fatigue")


# --------------------------------------------------------------------------- Fig. 7

def trust_series(params: Params) -> dict[str, dict[str, np.ndarray]]:
    """Per scenario: ``matrix`` (rows = current trust 1..7, the quantised table) and
    ``expected`` E[h' | h] for h = 1..7."""
    tables = build_tables(params, next(iter(params.robots)))
    levels = np.array(TRUST_LEVELS, dtype=float)
    return {name: {"matrix": m, "expected": m @ levels} for name, m in tables.trust_np.items()}


def build_fig7(params: Params) -> Figure:
    series = trust_series(params)
    lo, hi = TRUST_LEVELS[0], TRUST_LEVELS[-1]
    with _style():
        fig = _new_figure(figsize=(12.0, 6.4))
        axes = fig.subplots(len(TASKS), len(SCENARIO_KINDS), sharex=True, sharey=True,
                            squeeze=False)
        image = None
        for i, task in enumerate(TASKS):
            for j, kind in enumerate(SCENARIO_KINDS):
                ax = axes[i][j]
                name = f"{task}_{kind}"
                s = series[name]
                # x = initial trust (matrix row), y = next trust (matrix column)
                image = ax.imshow(s["matrix"].T, origin="lower", cmap="Blues", vmin=0.0,
                                  vmax=1.0, extent=(lo - 0.5, hi + 0.5, lo - 0.5, hi + 0.5),
                                  interpolation="nearest")
                ax.plot(TRUST_LEVELS, s["expected"], color="red", lw=1.8, marker="o", ms=3,
                        label="expected next trust")
                ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.6, ls=":", label="h' = h")
                sc = params.trust.scenarios[name]
                ax.set_title(f"{task}: {_KIND_TITLES.get(kind, kind)}\n"
                             f"\u03b1={sc.alpha:g}, \u03b2={sc.beta:g}, \u03c3={sc.sigma:g}",
                             fontsize=8)
                ax.set_xticks(TRUST_LEVELS)
                ax.set_yticks(TRUST_LEVELS)
                if i == len(TASKS) - 1:
                    ax.set_xlabel("initial trust h")
                if j == 0:
                    ax.set_ylabel("next trust h'")
        axes[0][0].legend(loc="upper left", fontsize=7)
        fig.suptitle("Fig. 7: trust transition matrices P(h' | h) per scenario "
                     "(red: expected next trust)")
        # fixed layout (tight_layout would cost one more full draw of 8 heatmaps)
        fig.subplots_adjust(left=0.05, right=0.91, bottom=0.08, top=0.87, wspace=0.08,
                            hspace=0.32)
        cax = fig.add_axes((0.925, 0.08, 0.013, 0.79))
        fig.colorbar(image, cax=cax, label="P(h' | h)")
    return fig


def fig7_trust_matrices(params: Params, out_dir: str | Path) -> list[Path]:
    """Heatmap per trust scenario, initial (x) vs next (y) trust, expected value in red."""
    return _save(build_fig7(params), out_dir, "fig7_trust_matrices")


# --------------------------------------------------------------------------- Fig. 8

def intervention_series(params: Params, n: int = 601) -> dict[str, dict[str, np.ndarray]]:
    """Per task: continuous ``h``/``p`` = S(c - k h) P0 on [1, 7] (n points; the integer
    levels are on the grid when 6 divides n-1) and the quantised model values
    ``levels``/``points`` = P(check | task, h) at h = 1..7 (exact tables, as floats)."""
    tables = build_tables(params, next(iter(params.robots)))
    h = np.linspace(TRUST_LEVELS[0], TRUST_LEVELS[-1], n)
    levels = np.array(TRUST_LEVELS, dtype=float)
    return {t: {"h": h, "p": np.asarray(check_probability(params, t, h), dtype=float),
                "levels": levels,
                "points": np.array([float(v) for v in tables.check_true[t]])}
            for t in TASKS}


def build_fig8(params: Params) -> Figure:
    series = intervention_series(params)
    hu = params.human
    with _style():
        fig = _new_figure(figsize=(6.4, 4.2))
        ax = fig.add_subplot()
        for t in TASKS:
            s = series[t]
            c = TASK_COLOURS.get(t)
            ax.plot(s["h"], s["p"], color=c, lw=2,
                    label=f"{TASK_NAMES.get(t, t)}: S({hu.c[t]:g} - {hu.k:g}h)\u00b7{hu.P0[t]:g}")
            ax.plot(s["levels"], s["points"], ls="none", marker="o", color=c, mfc="white",
                    mew=1.5, label=f"{t}: model table at h = 1..7")
        ax.set_xlim(TRUST_LEVELS[0] - 0.2, TRUST_LEVELS[-1] + 0.2)
        ax.set_ylim(0, 1.02)
        ax.set_xticks(TRUST_LEVELS)
        ax.set_xlabel("human trust h")
        ax.set_ylabel("P(check | task, robot executes, h)")
        ax.set_title("Fig. 8: human intervention probability")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
        fig.tight_layout()
    return fig


def fig8_intervention(params: Params, out_dir: str | Path) -> list[Path]:
    """P(check | task, trust): continuous curves and the quantised points at 1..7."""
    return _save(build_fig8(params), out_dir, "fig8_intervention")


def model_figures(params: Params, out_dir: str | Path) -> list[Path]:
    """Figs. 6, 7 and 8."""
    return (fig6_fatigue(params, out_dir) + fig7_trust_matrices(params, out_dir)
            + fig8_intervention(params, out_dir))


# --------------------------------------------------------------------------- results

def mix_label(p: float) -> str:
    """P(nrm) = 0.7 -> "[0.7, 0.3]"."""
    return f"[{round(float(p), 6):g}, {round(1.0 - float(p), 6):g}]"


def _ordered(values: Sequence[str], preferred: Sequence[str]) -> list[str]:
    present = list(dict.fromkeys(values))
    return [v for v in preferred if v in present] + sorted(v for v in present
                                                           if v not in preferred)


def _check_frame(df, metric: str) -> None:
    missing = [c for c in ("robot", "strategy", "p", metric) if c not in df.columns]
    if missing:
        raise ValueError(f"result figures: data frame lacks column(s) {missing}; "
                         f"has {list(df.columns)}")
    if len(df) == 0:
        raise ValueError("result figures: data frame is empty")
    dup = df.duplicated(subset=["robot", "strategy", "p"])
    if dup.any():
        row = df[dup].iloc[0]
        raise ValueError(f"result figures: several rows for robot={row['robot']!r}, "
                         f"strategy={row['strategy']!r}, p={row['p']!r}; filter the frame "
                         f"to one row per (robot, strategy, p)")


def pick_robot(df) -> str:
    """The robot Figs. 12-14 show: "high" if present, else the first robot in the frame."""
    robots = list(dict.fromkeys(str(r) for r in df["robot"]))
    if not robots:
        raise ValueError("result figures: data frame has no robot")
    return "high" if "high" in robots else robots[0]


def result_table(df, metric: str, robot: str) -> tuple[list[float], dict[str, np.ndarray]]:
    """(mixes ordered 0.9 -> 0.1, {strategy: values aligned with the mixes, NaN if absent})."""
    _check_frame(df, metric)
    sub = df[df["robot"].astype(str) == robot]
    if len(sub) == 0:
        raise ValueError(f"result figures: no rows for robot {robot!r}")
    mixes = sorted({float(p) for p in sub["p"]}, reverse=True)
    out: dict[str, np.ndarray] = {}
    for strat in _ordered([str(s) for s in sub["strategy"]], MODELS):
        rows = sub[sub["strategy"].astype(str) == strat]
        by_p = {float(p): float(v) for p, v in zip(rows["p"], rows[metric])}
        out[strat] = np.array([by_p.get(m, math.nan) for m in mixes])
    return mixes, out


def build_fig11(df) -> Figure:
    _check_frame(df, "trust_end")
    robots = _ordered([str(r) for r in df["robot"]], list(ROBOT_STYLES))
    extra_styles = [":", "-."]
    mixes_all = sorted({float(p) for p in df["p"]}, reverse=True)
    xpos = {m: i for i, m in enumerate(mixes_all)}
    with _style():
        fig = _new_figure(figsize=(6.8, 4.4))
        ax = fig.add_subplot()
        for r_i, robot in enumerate(robots):
            ls = ROBOT_STYLES.get(robot, extra_styles[r_i % len(extra_styles)])
            mixes, table = result_table(df, "trust_end", robot)
            x = [xpos[m] for m in mixes]
            for strat, vals in table.items():
                ax.plot(x, vals, ls=ls, marker="o", ms=4, lw=1.6,
                        color=STRATEGY_COLOURS.get(strat), label=f"{strat}, {robot} robot")
        ax.set_xticks(range(len(mixes_all)), [mix_label(m) for m in mixes_all])
        ax.set_xlabel("task mix [P(nrm), P(cpx)]")
        ax.set_ylabel("expected final trust")
        ax.set_ylim(TRUST_LEVELS[0] - 0.1, TRUST_LEVELS[-1] + 0.1)
        ax.set_title("Fig. 11: trust dynamics (solid: high-performance robot, "
                     "dashed: low-performance)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=len(robots), loc="upper center", bbox_to_anchor=(0.5, -0.14))
        fig.tight_layout()
    return fig


def fig11_trust(df, out_dir: str | Path) -> list[Path]:
    """Expected final trust per task mix and strategy; solid = "high", dashed = "low"."""
    return _save(build_fig11(df), out_dir, "fig11_trust")


def _build_bars(df, metric: str, ylabel: str, title: str, e_p: float | None = None
                ) -> Figure:
    robot = pick_robot(df)
    mixes, table = result_table(df, metric, robot)
    n = max(len(table), 1)
    width = 0.8 / n
    with _style():
        fig = _new_figure(figsize=(6.8, 4.4))
        ax = fig.add_subplot()
        x = np.arange(len(mixes), dtype=float)
        for i, (strat, vals) in enumerate(table.items()):
            ax.bar(x + (i - (n - 1) / 2) * width, vals, width=width * 0.95,
                   color=STRATEGY_COLOURS.get(strat), label=strat)
        lo = float(np.nanmin([np.nanmin(v) for v in table.values()]))
        hi = float(np.nanmax([np.nanmax(v) for v in table.values()]))
        if e_p is not None:
            ax.axhline(e_p, color="black", ls="--", lw=1.4,
                       label=f"requirement E_P = {e_p:g}")
            lo, hi = min(lo, e_p), max(hi, e_p)
            span = max(hi - lo, 0.01)
            ax.set_ylim(max(0.0, lo - 0.25 * span), hi + 0.25 * span)
        ax.set_xticks(x, [mix_label(m) for m in mixes])
        ax.set_xlabel("task mix [P(nrm), P(cpx)]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title} ({robot} robot)")
        ax.grid(alpha=0.3, axis="y")
        ax.set_axisbelow(True)
        ax.legend(fontsize=8, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.14))
        fig.tight_layout()
    return fig


def build_fig12(df) -> Figure:
    return _build_bars(df, "efficiency", "efficiency (expected total time reward)",
                       "Fig. 12: efficiency")


def build_fig13(df) -> Figure:
    return _build_bars(df, "fatigue_end", "expected final fatigue level",
                       "Fig. 13: fatigue levels")


def build_fig14(df, e_p: float) -> Figure:
    return _build_bars(df, "accuracy", "accuracy (expected fraction of correct rounds)",
                       "Fig. 14: accuracy", e_p=float(e_p))


def fig12_efficiency(df, out_dir: str | Path) -> list[Path]:
    """Efficiency per task mix, one bar per strategy ("high" robot, else the first)."""
    return _save(build_fig12(df), out_dir, "fig12_efficiency")


def fig13_fatigue(df, out_dir: str | Path) -> list[Path]:
    """Expected final fatigue level per task mix, one bar per strategy."""
    return _save(build_fig13(df), out_dir, "fig13_fatigue")


def fig14_accuracy(df, out_dir: str | Path, e_p: float) -> list[Path]:
    """Accuracy per task mix and strategy, E_P as a black dashed line."""
    return _save(build_fig14(df, e_p), out_dir, "fig14_accuracy")


def result_figures(df, out_dir: str | Path, e_p: float) -> list[Path]:
    """Figs. 11-14."""
    return (fig11_trust(df, out_dir) + fig12_efficiency(df, out_dir)
            + fig13_fatigue(df, out_dir) + fig14_accuracy(df, out_dir, e_p))


# --------------------------------------------------------------------------- swept parameter

PARAMETER_METRICS: tuple[tuple[str, str], ...] = (
    ("efficiency", "efficiency"), ("accuracy", "accuracy"),
    ("fatigue_end", "expected final fatigue level"), ("trust_end", "expected final trust"))


def parameter_series(df, param: str, metric: str
                     ) -> dict[tuple[str, str, float], tuple[list[float], list[float]]]:
    """{(robot, strategy, p): (parameter values ascending, metric values)} for a sweep over
    one parameter (column ``param:<param>`` of :func:`generator.pipeline.collate.records_frame`)."""
    col = f"param:{param}"
    for c in ("robot", "strategy", "p", col, metric):
        if c not in df.columns:
            raise ValueError(f"parameter figure: data frame lacks column {c!r}")
    out: dict[tuple[str, str, float], tuple[list[float], list[float]]] = {}
    for (robot, strat, p), rows in df.groupby(["robot", "strategy", "p"], sort=False):
        rows = rows.dropna(subset=[col, metric]).sort_values(col)
        if rows[col].duplicated().any():
            raise ValueError(f"parameter figure: several points at robot={robot}, "
                             f"strategy={strat}, p={p:g}, {param}={rows[col].iloc[0]}")
        out[(str(robot), str(strat), float(p))] = ([float(v) for v in rows[col]],
                                                   [float(v) for v in rows[metric]])
    return out


def build_parameter_figure(df, param: str) -> Figure:
    metrics = [(m, lab) for m, lab in PARAMETER_METRICS if m in df.columns]
    if not metrics:
        raise ValueError("parameter figure: none of the metrics "
                         f"{[m for m, _ in PARAMETER_METRICS]} is in the data frame")
    ps = sorted({float(p) for p in df["p"]}, reverse=True)
    markers = ["o", "s", "^", "v", "D", "x"]
    with _style():
        fig = _new_figure(figsize=(8.8, 6.4))
        for i, (metric, label) in enumerate(metrics):
            ax = fig.add_subplot(2, 2, i + 1)
            for (robot, strat, p), (xs, ys) in parameter_series(df, param, metric).items():
                ax.plot(xs, ys, ls=ROBOT_STYLES.get(robot, ":"),
                        marker=markers[ps.index(p) % len(markers)], ms=4, lw=1.4,
                        color=STRATEGY_COLOURS.get(strat),
                        label=f"{strat}, {robot}" + (f", P(nrm)={p:g}" if len(ps) > 1 else ""))
            ax.set_xlabel(param)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        handles, labels = fig.axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=7, ncol=3, loc="lower center")
        fig.suptitle(f"Results across the swept parameter {param}")
        fig.tight_layout(rect=(0, 0.12, 1, 0.96))
    return fig


def parameter_figure(df, param: str, out_dir: str | Path) -> list[Path]:
    """Value vs the swept parameter per strategy (robot by line style, P(nrm) by marker):
    ``sweep_<param>.png`` / ``.svg``."""
    return _save(build_parameter_figure(df, param), out_dir, f"sweep_{param}")


__all__ = ["fig6_fatigue", "fig7_trust_matrices", "fig8_intervention", "model_figures",
           "fig11_trust", "fig12_efficiency", "fig13_fatigue", "fig14_accuracy",
           "result_figures", "fatigue_series", "trust_series", "intervention_series",
           "result_table", "pick_robot", "mix_label", "expand_pattern",
           "build_fig6", "build_fig7", "build_fig8", "build_fig11", "build_fig12",
           "build_fig13", "build_fig14", "METRICS", "parameter_series",
           "build_parameter_figure", "parameter_figure"]
