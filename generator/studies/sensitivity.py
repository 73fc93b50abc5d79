"""Sensitivity of the results to the trust, human and fatigue parameters (issue 9).

:func:`tornado` reads the records of a one-at-a-time sweep
(``generator/config/sweep_sensitivity.toml``) and, for each strategy and metric, measures how
far each parameter moves the metric when it alone varies and every other parameter stays at
its default: the range [min, max] of the metric over the parameter's values (its default
included). It writes

* ``sensitivity_tornado.png/.svg``: one tornado panel per strategy (rows) and metric
  (columns), bars = the range as a % change from the baseline, parameters sorted by their
  swing, markers at the parameter's lowest and highest value;
* ``sensitivity_heatmap.png/.svg``: the swings (% of the baseline) of every parameter
  (rows) for every metric and strategy (columns);
* ``sensitivity.csv`` and ``sensitivity.md``: the numbers of both.

Records are the sweep's own (:class:`generator.pipeline.records.Record`: the point's
overrides, the primary engine's values). A key that is in every record with the same value (``game.rounds``) is a
fixed setting; the others are the varied parameters. The baseline of a group (robot,
design mix, strategy, task mix) is its record without any varied key; for a full
cartesian grid (every record has every key) the baseline is the middle value of each key.

Run ``hrc sensitivity`` (:func:`sensitivity_from_sweep`) after ``hrc sweep
generator/config/sweep_sensitivity.toml --results results/sensitivity``.
"""

from __future__ import annotations

__all__ = [
    "BAR_COLOUR",
    "FONT_SIZE",
    "HIGH_COLOUR",
    "LOW_COLOUR",
    "METRICS",
    "METRIC_TITLES",
    "SensitivityRun",
    "Swing",
    "sensitivity_from_sweep",
    "swings",
    "tornado",
]

import csv
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from generator.paths import RESULTS, SENSITIVITY_SWEEP
from generator.pipeline.markdown import markdown_table
from generator.pipeline.plotting import save, style
from generator.pipeline.records import Record
from generator.pipeline.sweep import load_records, load_sweep, parameter_defaults, points

METRICS: tuple[str, ...] = ("efficiency", "fatigue_mean")
METRIC_TITLES = {
    "efficiency": "efficiency (expected total reward)",
    "fatigue_mean": "mean fatigue level",
    "fatigue_end": "final fatigue level",
    "accuracy": "accuracy",
    "trust_end": "final trust",
}
FONT_SIZE = 8
LOW_COLOUR, HIGH_COLOUR, BAR_COLOUR = "tab:blue", "tab:red", "0.80"


@dataclass(frozen=True)
class Swing:
    """The effect of one parameter on one metric in one group (robot, mix, strategy, p)."""

    robot: str
    design_mix: float
    strategy: str
    p: float
    metric: str
    parameter: str
    baseline: float  # the metric with every parameter at its default
    default: Any  # the parameter's default (None: not in the records)
    low_value: Any  # the parameter's lowest and highest value in the sweep
    high_value: Any
    at_low: float  # the metric there
    at_high: float
    min: float  # the range of the metric over all the parameter's values
    max: float
    n_values: int  # values of the parameter seen (default included)

    @property
    def swing(self) -> float:
        return self.max - self.min

    @property
    def swing_pct(self) -> float:
        return 100.0 * self.swing / abs(self.baseline) if self.baseline else math.nan


def _values(rec: Record) -> dict[str, float]:
    return {k: float(v) for k, v in rec.values().items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def _group(rec: Record) -> tuple[str, float, str, float]:
    pt = rec.point
    return (pt.robot, float(pt.design_mix), pt.strategy, float(pt.p))


def _sort_key(v: Any) -> tuple[int, Any]:
    return (0, v) if isinstance(v, (int, float)) and not isinstance(v, bool) else (1, str(v))


def swings(
    records: Sequence[Record], metrics: Sequence[str] = METRICS, defaults: Mapping[str, Any] | None = None
) -> list[Swing]:
    """One :class:`Swing` per (group, metric, varied parameter); see the module text."""
    ok = [r for r in records if r.ok]
    groups: dict[tuple, list[Record]] = {}
    for r in ok:
        groups.setdefault(_group(r), []).append(r)
    defaults = dict(defaults or {})
    out: list[Swing] = []
    for g, recs in sorted(groups.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2], kv[0][3])):
        ovs = [dict(r.point.overrides) for r in recs]
        keys = sorted({k for o in ovs for k in o})
        varied = [k for k in keys if not all(k in o for o in ovs) or len({repr(o[k]) for o in ovs}) > 1]
        if not varied:
            continue
        oat = not all(all(k in o for k in varied) for o in ovs)
        if oat:
            base: dict[str, Any] = {}  # baseline: no varied key at all
        else:  # cartesian grid: middle value of each key
            base = {k: sorted({o[k] for o in ovs}, key=_sort_key)[(len({o[k] for o in ovs}) - 1) // 2] for k in varied}

        def at_base(o: Mapping[str, Any], k: str, skip: str | None = None) -> bool:
            if k == skip:
                return True
            return (k not in o) if oat else (o.get(k) == base[k])

        base_recs = [r for r, o in zip(recs, ovs) if all(at_base(o, k) for k in varied)]
        if not base_recs:
            raise ValueError(f"sensitivity: no baseline record for {g} (every varied parameter at its default)")
        base_vals = _values(base_recs[0])
        for metric in metrics:
            if metric not in base_vals:
                continue
            for k in varied:
                default = base.get(k, defaults.get(k))
                seen: dict[str, tuple[Any, float]] = {}
                for r, o in zip(recs, ovs):
                    if not all(at_base(o, j, skip=k) for j in varied):
                        continue
                    v = _values(r).get(metric)
                    if v is None:
                        continue
                    pv = o.get(k, default)
                    seen[repr(pv)] = (pv, v)
                known = sorted((pv for pv, _ in seen.values() if pv is not None), key=_sort_key)
                vals = [v for _, v in seen.values()]
                lo, hi = (known[0], known[-1]) if known else (None, None)
                by = {repr(pv): v for pv, v in seen.values()}
                out.append(
                    Swing(
                        *g,
                        metric=metric,
                        parameter=k,
                        baseline=base_vals[metric],
                        default=default,
                        low_value=lo,
                        high_value=hi,
                        at_low=by.get(repr(lo), math.nan),
                        at_high=by.get(repr(hi), math.nan),
                        min=min(vals),
                        max=max(vals),
                        n_values=len(seen),
                    )
                )
    return out


# --------------------------------------------------------------------------- drawing


def _fmt(v: Any) -> str:
    return "default" if v is None else (f"{v:g}" if isinstance(v, float) else str(v))


def _param_order(rows: Sequence[Swing]) -> list[str]:
    """Parameters by their largest relative swing over every panel (largest first)."""
    best: dict[str, float] = {}
    for s in rows:
        v = s.swing_pct if math.isfinite(s.swing_pct) else 0.0
        best[s.parameter] = max(best.get(s.parameter, 0.0), v)
    return sorted(best, key=lambda k: (-best[k], k))


def _draw_tornado(rows: Sequence[Swing], metrics: Sequence[str]) -> Figure:
    panels = sorted({(s.robot, s.design_mix, s.strategy, s.p) for s in rows}, key=lambda g: (g[0], g[1], g[3], g[2]))
    with style(font_size=FONT_SIZE):
        fig = Figure(figsize=(5.6 * len(metrics), 0.6 + 2.4 * len(panels)), layout="constrained")
        axes = fig.subplots(len(panels), len(metrics), squeeze=False)
        for i, g in enumerate(panels):
            for j, metric in enumerate(metrics):
                ax = axes[i][j]
                cell = {
                    s.parameter: s for s in rows if (s.robot, s.design_mix, s.strategy, s.p) == g and s.metric == metric
                }
                if not cell:
                    ax.set_axis_off()
                    continue
                order = sorted(cell, key=lambda k: (cell[k].swing_pct, k))  # largest on top
                base = next(iter(cell.values())).baseline

                def pct(v: float) -> float:
                    return 100.0 * (v - base) / abs(base) if base else math.nan

                for y, k in enumerate(order):
                    s = cell[k]
                    ax.barh(
                        y,
                        pct(s.max) - pct(s.min),
                        left=pct(s.min),
                        height=0.6,
                        color=BAR_COLOUR,
                        edgecolor="0.45",
                        linewidth=0.5,
                    )
                    ax.plot([pct(s.at_low)], [y], marker="v", color=LOW_COLOUR, ms=5, ls="")
                    ax.plot([pct(s.at_high)], [y], marker="^", color=HIGH_COLOUR, ms=5, ls="")
                ax.axvline(0.0, color="k", lw=0.8)
                ax.set_yticks(range(len(order)))
                ax.set_yticklabels(
                    [f"{k}\n[{_fmt(cell[k].low_value)} .. {_fmt(cell[k].high_value)}]" for k in order], fontsize=7
                )
                ax.set_xlabel(f"% change from the baseline ({base:.4g})")
                ax.grid(axis="x", lw=0.3, alpha=0.6)
                robot, dm, strat, p = g
                ax.set_title(
                    f"{METRIC_TITLES.get(metric, metric)}\n{strat}, {robot} robot, design {dm:g}, P(nrm)={p:g}",
                    fontsize=8,
                )
        fig.legend(
            handles=[
                Line2D([], [], marker="v", color=LOW_COLOUR, ls="", label="parameter at its lowest value"),
                Line2D([], [], marker="^", color=HIGH_COLOUR, ls="", label="parameter at its highest value"),
                Patch(color=BAR_COLOUR, label="range over all its values"),
            ],
            loc="outside lower center",
            ncols=3,
            fontsize=7,
            frameon=False,
        )
    return fig


def _draw_heatmap(rows: Sequence[Swing], metrics: Sequence[str]) -> Figure:
    params = _param_order(rows)
    cols = sorted(
        {(s.metric, s.strategy, s.robot, s.design_mix, s.p) for s in rows},
        key=lambda c: (list(metrics).index(c[0]) if c[0] in metrics else 99, c[2], c[3], c[4], c[1]),
    )
    grid = [[math.nan] * len(cols) for _ in params]
    for s in rows:
        c = cols.index((s.metric, s.strategy, s.robot, s.design_mix, s.p))
        grid[params.index(s.parameter)][c] = s.swing_pct
    finite = [v for row in grid for v in row if math.isfinite(v)]
    vmax = max(finite) if finite else 1.0
    with style(font_size=FONT_SIZE):
        fig = Figure(figsize=(1.4 + 1.25 * len(cols), 1.2 + 0.45 * len(params)), layout="constrained")
        ax = fig.subplots()
        im = ax.imshow(grid, cmap="Reds", vmin=0.0, vmax=vmax or 1.0, aspect="auto")
        for i, row in enumerate(grid):
            for j, v in enumerate(row):
                if math.isfinite(v):
                    ax.text(
                        j,
                        i,
                        f"{v:.1f}",
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="white" if v > 0.6 * vmax else "black",
                    )
        ax.set_yticks(range(len(params)))
        ax.set_yticklabels(params)
        ax.set_xticks(range(len(cols)))
        multi_group = len({c[2:] for c in cols}) > 1
        ax.set_xticklabels(
            [f"{m}\n{st}" + (f"\n{rb} {dm:g}/{p:g}" if multi_group else "") for m, st, rb, dm, p in cols], fontsize=7
        )
        ax.set_title("swing of each metric when one parameter varies, % of the baseline value", fontsize=8)
        fig.colorbar(im, ax=ax, label="(max - min) / |baseline|, %", shrink=0.9)
    return fig


def _write_table(rows: Sequence[Swing], out: Path) -> list[Path]:
    fields = [f for f in asdict(rows[0])] + ["swing", "swing_pct"] if rows else []
    csv_path, md_path = out / "sensitivity.csv", out / "sensitivity.md"
    with csv_path.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(fields)
        for s in rows:
            d = asdict(s) | {"swing": s.swing, "swing_pct": s.swing_pct}
            w.writerow([d[f] for f in fields])
    table = pd.DataFrame(
        [
            {
                "robot": s.robot,
                "strategy": s.strategy,
                "P(nrm)": f"{s.p:g}",
                "metric": s.metric,
                "parameter": s.parameter,
                "values": f"{_fmt(s.low_value)} .. {_fmt(s.high_value)}",
                "baseline": float(s.baseline),
                "min": float(s.min),
                "max": float(s.max),
                "swing % of baseline": float(s.swing_pct),
            }
            for s in sorted(rows, key=lambda s: (s.robot, s.strategy, s.p, s.metric, -s.swing_pct))
        ]
    )
    lines = [
        "# Sensitivity (one parameter at a time, the others at their defaults)",
        "",
        markdown_table(table, floatfmt=".6g", formats={"swing % of baseline": ".2f"}),
    ]
    md_path.write_text("\n".join(lines) + "\n")
    return [csv_path, md_path]


def tornado(
    records: Sequence[Record],
    out_dir: str | Path,
    *,
    metrics: Sequence[str] = METRICS,
    defaults: Mapping[str, Any] | None = None,
) -> list[Path]:
    """Tornado and heat-map figures (PNG+SVG) and tables of a one-at-a-time sweep's records.

    ``defaults``: each varied parameter's default value, for the labels (the records of a
    one-at-a-time sweep do not carry it). Returns the written paths.
    """
    rows = swings(records, metrics, defaults)
    if not rows:
        raise ValueError("sensitivity: no ok record varies a parameter; nothing to draw")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    present = [m for m in metrics if any(s.metric == m for s in rows)]
    paths = save(_draw_tornado(rows, present), out, "sensitivity_tornado", font_size=FONT_SIZE)
    paths += save(_draw_heatmap(rows, present), out, "sensitivity_heatmap", font_size=FONT_SIZE)
    paths += _write_table(rows, out)
    return paths


@dataclass(frozen=True)
class SensitivityRun:
    """What :func:`sensitivity_from_sweep` found and wrote."""

    sweep: str
    points_found: int  # points of the sweep with an ok record
    points_wanted: int  # points of the sweep
    paths: tuple[Path, ...]  # the written figures and tables


def sensitivity_from_sweep(
    sweep_file: Path = SENSITIVITY_SWEEP,
    *,
    results: Path = RESULTS / "sensitivity",
    out: Path | None = None,
    metrics: Sequence[str] | None = None,
) -> SensitivityRun:
    """Tornado figures and tables (into ``out``, default ``results``) of the records the
    one-at-a-time sweep ``sweep_file`` wrote into ``results``; ``metrics`` default
    :data:`METRICS`."""
    spec = load_sweep(sweep_file)
    wanted = points(spec)
    recs = [r for r in load_records(results, spec.name, spec) if r.ok]  # newest per point
    paths = tornado(recs, out or results, metrics=metrics or METRICS, defaults=parameter_defaults(spec))
    return SensitivityRun(spec.name, len(recs), len(wanted), tuple(paths))
