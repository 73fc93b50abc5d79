"""Collation: sweep records -> pandas tables (CSV + Markdown) in results/tables/.

* metrics.csv: one row per point (robot, strategy, p) with every property value and its
  provenance (model sha256, engine and version, params digest, result kind).
* efficiency / accuracy / fatigue / trust tables: one row per point coordinate (robot,
  design mix when it differs from p, p, every swept parameter), one column per strategy.
* paper_tables.csv/.md: the paper's Tables 3-5, relative differences of multi-round vs
  no-trust and vs single-round per task mix, our numbers beside the paper's, and a sign
  agreement count. The paper's "Mean" column is not the mean of its row; we report both
  the row mean and the ratio of means (relative difference of the mean values).
"""

from __future__ import annotations

__all__ = [
    "FILE_VALUE",
    "METRIC_PROPERTY",
    "METRIC_TABLES",
    "PAPER",
    "PAPER_MEAN",
    "PAPER_MIXES",
    "PARAM_PREFIX",
    "dimension_columns",
    "metric_table",
    "paper_comparison",
    "records_frame",
    "sign_agreement",
    "sweep_defaults",
    "swept_parameters",
    "write_tables",
]

import json
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from generator.engines.base import PropertyResult
from generator.errors import CollationError

from generator.model.vocabulary import STRATEGIES
from generator.paths import RESULTS
from generator.pipeline.markdown import markdown_table
from generator.pipeline.records import Record
from generator.pipeline.sweep import parameter_defaults

# Paper Tables 3-5 (relative difference of multi-round vs the other model, percent)
PAPER_MIXES = (0.9, 0.7, 0.5, 0.3, 0.1)
PAPER = {
    ("efficiency", "no-trust"): (-1.96, 1.93, 21.85, 50.48, 72.71),
    ("efficiency", "single-round"): (0.64, 1.17, 1.26, 1.67, 0.50),
    ("fatigue", "no-trust"): (78.64, -40.29, -73.28, -68.39, -52.12),
    ("fatigue", "single-round"): (-48.30, -47.62, -39.46, -28.06, -8.38),
    ("accuracy", "no-trust"): (0.23, -1.52, -3.04, -4.36, -5.18),
    ("accuracy", "single-round"): (-0.09, -0.12, -0.10, -0.11, 0.09),
}
PAPER_MEAN = {
    ("efficiency", "no-trust"): 20.24,
    ("fatigue", "no-trust"): -59.40,
    ("accuracy", "no-trust"): -2.77,
    ("efficiency", "single-round"): 1.05,
    ("fatigue", "single-round"): -29.10,
    ("accuracy", "single-round"): -0.06,
}
# which property carries each paper metric: fatigue = expected final fatigue level
# (the paper's sum_n n * P(F end & fa=n)), efficiency = R{"time"}, accuracy = R{"c_rate"}
METRIC_PROPERTY = {"efficiency": "efficiency", "fatigue": "fatigue_end", "accuracy": "accuracy"}
METRIC_TABLES = {
    "efficiency": ["efficiency"],
    "accuracy": ["accuracy", "errors"],
    "fatigue": ["fatigue_end", "fatigue_mean"],
    "trust": ["trust_end", "trust_mean"] + [f"trust_end_{n}" for n in range(1, 8)],
}


PARAM_PREFIX = "param:"
FILE_VALUE = "(file value)"  # a one-at-a-time point that leaves a swept parameter alone


def _value(res: PropertyResult) -> Any:
    if res.error is not None:
        return None
    v = res.value
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


ERROR_CELL = "ERROR"  # a written table's cell whose property errored at that point


def records_frame(
    records: Sequence[Record], defaults: dict[str, Any] | None = None, errors_as: str | None = None
) -> pd.DataFrame:
    """One row per ok point, a column per property value plus provenance columns; a
    ``param:<key>`` column per swept parameter (a point that leaves the key at the file's
    value gets ``defaults[key]`` when given, else an empty cell).

    The primary engine's values are the plain columns; every further engine of the record
    (``--engine both``) adds ``<engine>:<property>`` columns and its version, and the
    cross-check's verdict per property is ``check:<property>`` (agree, mismatch,
    incomparable). ``errors_as`` (e.g. :data:`ERROR_CELL`) replaces the empty cell of a
    property that errored at a point (written tables: an error is never an empty cell)."""
    rows = []
    for rec in records:
        if not rec.ok:
            continue
        pt, run = rec.point, rec.run
        assert rec.model is not None
        row: dict[str, Any] = {
            "robot": pt.robot,
            "strategy": pt.strategy,
            "x": pt.x,
            "p": pt.p,
            "design_mix": pt.design_mix,
            **{f"{PARAM_PREFIX}{k}": v for k, v in pt.overrides},
            "engine": run.engine,
            "engine_version": run.engine_version,
            "model": rec.model.path,
            "model_sha256": rec.model.sha256,
            "params_digest": rec.params_digest,
            "states": run.states,
            "transitions": run.transitions,
        }  # times stay in the records: tables are byte-reproducible
        errored = {r.name for r in rec.property_errors()} if errors_as else set()
        for res in run.results:
            row[res.name] = errors_as if res.name in errored else _value(res)
            row[f"kind:{res.name}"] = res.kind
            if res.exact:
                row[f"exact:{res.name}"] = res.exact
        for other in rec.runs[1:]:
            row[f"{other.engine}:engine_version"] = other.engine_version
            for res in other.results:
                row[f"{other.engine}:{res.name}"] = _value(res)
        for c in rec.cross_check:
            row[f"check:{c.property}"] = c.status
        rows.append(row)
    swept = sorted({k for r in rows for k in r if k.startswith(PARAM_PREFIX)})
    for row in rows:
        for k in swept:
            if k not in row and defaults and k[len(PARAM_PREFIX) :] in defaults:
                row[k] = defaults[k[len(PARAM_PREFIX) :]]
    df = pd.DataFrame(rows)
    if not df.empty:
        df = df.sort_values(["robot", "x", "p"], ascending=[True, True, False], kind="stable").reset_index(drop=True)
    return df


def _rel(a: float, b: float) -> float:
    return (a - b) / b * 100.0 if b else float("nan")


def paper_comparison(df: pd.DataFrame, robot: str = "high") -> pd.DataFrame:
    """Tables 3-5: multi-round vs no-trust / single-round, ours beside the paper's.

    Empty when the sweep has more than one point per (strategy, p) for the robot (swept
    parameters or design mixes apart from p): Tables 3-5 compare single values, and
    picking one of several points would silently drop the others."""
    sub = df[df["robot"] == robot]
    if sub.duplicated(subset=["strategy", "p"]).any():
        return pd.DataFrame()
    rows = []
    for (metric, other), paper_vals in PAPER.items():
        prop = METRIC_PROPERTY[metric]
        ours = []
        for mix in PAPER_MIXES:
            mr = sub[(sub["strategy"] == "multi-round") & (sub["p"].round(6) == mix)]
            ot = sub[(sub["strategy"] == other) & (sub["p"].round(6) == mix)]
            if mr.empty or ot.empty or prop not in sub:
                ours.append(float("nan"))
            else:
                ours.append(_rel(float(mr[prop].iloc[0]), float(ot[prop].iloc[0])))
        mr_all = sub[sub["strategy"] == "multi-round"].set_index("p")[prop] if prop in sub else None
        ot_all = sub[sub["strategy"] == other].set_index("p")[prop] if prop in sub else None
        ratio = (
            _rel(float(mr_all.mean()), float(ot_all.mean()))
            if mr_all is not None and len(mr_all) and len(ot_all)
            else float("nan")
        )
        for mix, o, pv in zip(PAPER_MIXES, ours, paper_vals):
            rows.append(
                {
                    "metric": metric,
                    "vs": other,
                    "task_mix": f"{mix:g}/{1 - mix:.1g}",
                    "ours_%": o,
                    "paper_%": pv,
                    "sign_agrees": (bool((o > 0) == (pv > 0)) if o == o else None),
                }
            )
        rows.append(
            {
                "metric": metric,
                "vs": other,
                "task_mix": "row mean",
                "ours_%": sum(ours) / len(ours),
                "paper_%": sum(paper_vals) / len(paper_vals),
                "sign_agrees": None,
            }
        )
        rows.append(
            {
                "metric": metric,
                "vs": other,
                "task_mix": "ratio of means",
                "ours_%": ratio,
                "paper_%": PAPER_MEAN[(metric, other)],
                "sign_agrees": None,
            }
        )
    return pd.DataFrame(rows)


def sign_agreement(cmp: pd.DataFrame) -> tuple[int, int]:
    cells = cmp[cmp["sign_agrees"].notna()]
    return int(cells["sign_agrees"].sum()), len(cells)


def _write(df: pd.DataFrame, base: Path, floatfmt: str = ".6g") -> list[Path]:
    base.parent.mkdir(parents=True, exist_ok=True)
    csv = base.with_suffix(".csv")
    md = base.with_suffix(".md")
    df.to_csv(csv, index=False, float_format="%.10g")
    md.write_text(markdown_table(df, floatfmt=floatfmt) + "\n")  # <= 12 columns per table
    return [csv, md]


def dimension_columns(df: pd.DataFrame) -> list[str]:
    """The columns that identify a point in a per-metric table (besides strategy): robot,
    the design mix when it is not the task mix of every row, p, every swept parameter."""
    dims = ["robot"]
    if "design_mix" in df and not (df["design_mix"].round(9) == df["p"].round(9)).all():
        dims.append("design_mix")
    return dims + ["p"] + sorted(c for c in df.columns if str(c).startswith(PARAM_PREFIX))


def metric_table(df: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Rows: one per point coordinate (robot, design mix if it varies apart from p, p, every
    swept parameter); columns: one per strategy; cells: the property's value.

    Every point of ``df`` with a value appears exactly once: a coordinate that two points
    share (which a table could only show by aggregating them) is a :class:`CollationError`.
    """
    if metric not in df:
        return pd.DataFrame()
    dims = dimension_columns(df)
    frame = df[dims + ["strategy", metric]].copy()
    for c in dims:
        if c.startswith(PARAM_PREFIX):
            frame[c] = (
                frame[c]
                .astype(object)
                .where(frame[c].notna(), FILE_VALUE)
                .map(lambda v: json.dumps(v) if isinstance(v, (list, dict)) else v)
            )
    dup = frame.duplicated(subset=dims + ["strategy"], keep=False)
    if dup.any():
        row = frame[dup].iloc[0]
        where = ", ".join(f"{c}={row[c]}" for c in dims + ["strategy"])
        raise CollationError(
            f"table {metric}: {int(dup.sum())} points share the coordinates ({where}); a "
            f"table with one row per ({', '.join(dims)}) cannot show them all (were records "
            f"of different sweeps or engines mixed?)"
        )
    t = frame.pivot(index=dims, columns="strategy", values=metric)
    cols = [c for c in STRATEGIES if c in t.columns]
    cols += sorted(c for c in t.columns if c not in cols)
    t = t[cols].reset_index()
    t.columns.name = None
    shown = int(t[cols].notna().sum().sum())
    if shown != int(frame[metric].notna().sum()):  # pivot never drops a value (guard)
        raise CollationError(f"table {metric}: shows {shown} of {int(frame[metric].notna().sum())} values")
    order = [c for c in dims]
    asc = [c not in ("design_mix", "p") for c in order]
    key = {c: (lambda s: s.map(_sort_key)) for c in order if c.startswith(PARAM_PREFIX)}
    t = t.sort_values(
        order, ascending=asc, key=lambda s: key[s.name](s) if s.name in key else s, kind="stable"
    ).reset_index(drop=True)
    return t


def _sort_key(v: Any) -> tuple[int, Any]:
    """Parameter values sort numerically, the file value first."""
    if isinstance(v, str):
        return (0, 0.0) if v == FILE_VALUE else (2, v)
    return (1, float(v)) if isinstance(v, (int, float)) else (2, str(v))


def swept_parameters(df: pd.DataFrame) -> list[str]:
    """Swept parameters (dotted names) with more than one value in ``df``."""
    return [
        c[len(PARAM_PREFIX) :] for c in df.columns if str(c).startswith(PARAM_PREFIX) and df[c].dropna().nunique() > 1
    ]


def sweep_defaults(spec: Any) -> dict[str, Any]:
    """The parameter file's value of every key the sweep varies (for one-at-a-time points
    that leave a key at its default)."""
    return parameter_defaults(spec)


def write_tables(
    records: Sequence[Record], results: Path = RESULTS, defaults: dict[str, Any] | None = None
) -> list[Path]:
    """metrics, the per-metric tables and the paper tables. ``defaults`` (see
    :func:`sweep_defaults`) fills the swept parameters a point did not override."""
    df = records_frame(records, defaults)
    shown = records_frame(records, defaults, errors_as=ERROR_CELL)  # what the tables show
    out_dir = results / "tables"
    paths: list[Path] = []
    if df.empty:
        return paths
    paths += _write(shown, out_dir / "metrics")
    for group, props in METRIC_TABLES.items():
        frames = []
        for prop in props:
            t = metric_table(shown, prop)
            if not t.empty:
                t.insert(0, "property", prop)
                frames.append(t)
        if frames:
            paths += _write(pd.concat(frames, ignore_index=True), out_dir / group)
    if (
        set(STRATEGIES) <= set(df["strategy"])
        and not swept_parameters(df)
        and "design_mix" not in dimension_columns(df)
    ):
        # Tables 3-5 compare one value per (strategy, p): only without other dimensions
        cmp = paper_comparison(df)
        paths += _write(cmp, out_dir / "paper_tables", floatfmt=".2f")
    return paths
