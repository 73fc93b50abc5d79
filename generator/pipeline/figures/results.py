"""The sweep results: paper Figs. 11 (trust), 12 (efficiency), 13 (fatigue), 14 (accuracy)."""

from __future__ import annotations

__all__ = [
    "build_fig11",
    "build_fig12",
    "build_fig13",
    "build_fig14",
    "fig11_trust",
    "fig12_efficiency",
    "fig13_fatigue",
    "fig14_accuracy",
    "mix_label",
    "pick_robot",
    "result_figures",
    "result_table",
]

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from generator.model.params import TRUST_LEVELS
from generator.model.strategies import MODELS
from generator.pipeline.figures.common import ROBOT_STYLES, STRATEGY_COLOURS, new_figure, save, style


def mix_label(p: float) -> str:
    """P(nrm) = 0.7 -> "[0.7, 0.3]"."""
    return f"[{round(float(p), 6):g}, {round(1.0 - float(p), 6):g}]"


def _ordered(values: Sequence[str], preferred: Sequence[str]) -> list[str]:
    present = list(dict.fromkeys(values))
    return [v for v in preferred if v in present] + sorted(v for v in present if v not in preferred)


def _check_frame(df, metric: str) -> None:
    missing = [c for c in ("robot", "strategy", "p", metric) if c not in df.columns]
    if missing:
        raise ValueError(f"result figures: data frame lacks column(s) {missing}; has {list(df.columns)}")
    if len(df) == 0:
        raise ValueError("result figures: data frame is empty")
    dup = df.duplicated(subset=["robot", "strategy", "p"])
    if dup.any():
        row = df[dup].iloc[0]
        raise ValueError(
            f"result figures: several rows for robot={row['robot']!r}, "
            f"strategy={row['strategy']!r}, p={row['p']!r}; filter the frame "
            f"to one row per (robot, strategy, p)"
        )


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
    with style():
        fig = new_figure(figsize=(6.8, 4.4))
        ax = fig.add_subplot()
        for r_i, robot in enumerate(robots):
            ls = ROBOT_STYLES.get(robot, extra_styles[r_i % len(extra_styles)])
            mixes, table = result_table(df, "trust_end", robot)
            x = [xpos[m] for m in mixes]
            for strat, vals in table.items():
                ax.plot(
                    x,
                    vals,
                    ls=ls,
                    marker="o",
                    ms=4,
                    lw=1.6,
                    color=STRATEGY_COLOURS.get(strat),
                    label=f"{strat}, {robot} robot",
                )
        ax.set_xticks(range(len(mixes_all)), [mix_label(m) for m in mixes_all])
        ax.set_xlabel("task mix [P(nrm), P(cpx)]")
        ax.set_ylabel("expected final trust")
        ax.set_ylim(TRUST_LEVELS[0] - 0.1, TRUST_LEVELS[-1] + 0.1)
        ax.set_title("Fig. 11: trust dynamics (solid: high-performance robot, dashed: low-performance)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=len(robots), loc="upper center", bbox_to_anchor=(0.5, -0.14))
        fig.tight_layout()
    return fig


def fig11_trust(df, out_dir: str | Path) -> list[Path]:
    """Expected final trust per task mix and strategy; solid = "high", dashed = "low"."""
    return save(build_fig11(df), out_dir, "fig11_trust")


def _build_bars(df, metric: str, ylabel: str, title: str, e_p: float | None = None) -> Figure:
    robot = pick_robot(df)
    mixes, table = result_table(df, metric, robot)
    n = max(len(table), 1)
    width = 0.8 / n
    with style():
        fig = new_figure(figsize=(6.8, 4.4))
        ax = fig.add_subplot()
        x = np.arange(len(mixes), dtype=float)
        for i, (strat, vals) in enumerate(table.items()):
            ax.bar(
                x + (i - (n - 1) / 2) * width, vals, width=width * 0.95, color=STRATEGY_COLOURS.get(strat), label=strat
            )
        lo = float(np.nanmin([np.nanmin(v) for v in table.values()]))
        hi = float(np.nanmax([np.nanmax(v) for v in table.values()]))
        if e_p is not None:
            ax.axhline(e_p, color="black", ls="--", lw=1.4, label=f"requirement E_P = {e_p:g}")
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
    return _build_bars(df, "efficiency", "efficiency (expected total time reward)", "Fig. 12: efficiency")


def build_fig13(df) -> Figure:
    return _build_bars(df, "fatigue_end", "expected final fatigue level", "Fig. 13: fatigue levels")


def build_fig14(df, e_p: float) -> Figure:
    return _build_bars(
        df, "accuracy", "accuracy (expected fraction of correct rounds)", "Fig. 14: accuracy", e_p=float(e_p)
    )


def fig12_efficiency(df, out_dir: str | Path) -> list[Path]:
    """Efficiency per task mix, one bar per strategy ("high" robot, else the first)."""
    return save(build_fig12(df), out_dir, "fig12_efficiency")


def fig13_fatigue(df, out_dir: str | Path) -> list[Path]:
    """Expected final fatigue level per task mix, one bar per strategy."""
    return save(build_fig13(df), out_dir, "fig13_fatigue")


def fig14_accuracy(df, out_dir: str | Path, e_p: float) -> list[Path]:
    """Accuracy per task mix and strategy, E_P as a black dashed line."""
    return save(build_fig14(df, e_p), out_dir, "fig14_accuracy")


def result_figures(df, out_dir: str | Path, e_p: float) -> list[Path]:
    """Figs. 11-14."""
    return (
        fig11_trust(df, out_dir)
        + fig12_efficiency(df, out_dir)
        + fig13_fatigue(df, out_dir)
        + fig14_accuracy(df, out_dir, e_p)
    )
