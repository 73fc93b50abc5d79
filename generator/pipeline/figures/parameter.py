"""Results across one swept parameter (any sweep over a core-model parameter)."""

from __future__ import annotations

__all__ = ["PARAMETER_METRICS", "build_parameter_figure", "parameter_figure", "parameter_series"]

from pathlib import Path

from matplotlib.figure import Figure

from generator.pipeline.figures.common import ROBOT_STYLES, STRATEGY_COLOURS, new_figure, save, style

PARAMETER_METRICS: tuple[tuple[str, str], ...] = (
    ("efficiency", "efficiency"),
    ("accuracy", "accuracy"),
    ("fatigue_end", "expected final fatigue level"),
    ("trust_end", "expected final trust"),
)


def parameter_series(df, param: str, metric: str) -> dict[tuple[str, str, float], tuple[list[float], list[float]]]:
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
            raise ValueError(
                f"parameter figure: several points at robot={robot}, "
                f"strategy={strat}, p={p:g}, {param}={rows[col].iloc[0]}"
            )
        out[(str(robot), str(strat), float(p))] = ([float(v) for v in rows[col]], [float(v) for v in rows[metric]])
    return out


def build_parameter_figure(df, param: str) -> Figure:
    metrics = [(m, lab) for m, lab in PARAMETER_METRICS if m in df.columns]
    if not metrics:
        raise ValueError(
            f"parameter figure: none of the metrics {[m for m, _ in PARAMETER_METRICS]} is in the data frame"
        )
    ps = sorted({float(p) for p in df["p"]}, reverse=True)
    markers = ["o", "s", "^", "v", "D", "x"]
    with style():
        fig = new_figure(figsize=(8.8, 6.4))
        for i, (metric, label) in enumerate(metrics):
            ax = fig.add_subplot(2, 2, i + 1)
            for (robot, strat, p), (xs, ys) in parameter_series(df, param, metric).items():
                ax.plot(
                    xs,
                    ys,
                    ls=ROBOT_STYLES.get(robot, ":"),
                    marker=markers[ps.index(p) % len(markers)],
                    ms=4,
                    lw=1.4,
                    color=STRATEGY_COLOURS.get(strat),
                    label=f"{strat}, {robot}" + (f", P(nrm)={p:g}" if len(ps) > 1 else ""),
                )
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
    return save(build_parameter_figure(df, param), out_dir, f"sweep_{param}")
