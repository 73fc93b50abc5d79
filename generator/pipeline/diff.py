"""What changed: per metric and point, old -> new and the relative change, between a
baseline ``metrics.csv`` and the current one (library side of ``hrc diff``).

A point is identified by its coordinates (robot, design mix, strategy, p and every swept
parameter ``param:<key>``); a metric is every property value column of metrics.csv (not
the provenance columns). Two values are equal when they differ by at most
``ABS_TOL + REL_TOL * |old|`` (floating-point noise of the engines is far below that).

Baselines (``resolve_baseline``): a CSV file, a results folder (its tables/metrics.csv), a
git revision (``HEAD``, ``HEAD~1``, ``main``: that revision's committed results/tables/
metrics.csv), or by default the committed version of the current metrics.csv (``HEAD``);
when that file is not in git (a results folder outside the repository), the previous
run's file in the same folder (verify reads it before overwriting it). ``hrc diff`` without
a baseline compares a results folder git does not hold (``results/runs/...``) with the
committed paper results (``HEAD:results/tables/metrics.csv``).
"""

from __future__ import annotations

__all__ = [
    "ABS_TOL",
    "Diff",
    "KEY_COLUMNS",
    "MetricChange",
    "PROVENANCE",
    "REL_TOL",
    "committed_metrics",
    "compare",
    "diff_metrics",
    "read_metrics",
    "resolve_baseline",
]

import io
import math
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from generator.errors import DiffError
from generator.paths import RESULTS, ROOT
from generator.tolerances import ROUNDING_GUARD, SAME_FLOAT

ABS_TOL = ROUNDING_GUARD  # two table values are the same number up to float rounding
REL_TOL = SAME_FLOAT
KEY_COLUMNS = ("robot", "design_mix", "strategy", "p")
PROVENANCE = {"x", "engine", "engine_version", "model", "model_sha256", "params_digest", "states", "transitions"}


@dataclass(frozen=True)
class MetricChange:
    point: str  # "robot=high strategy=no-trust p=0.5 param:fatigue.k_work=0.2"
    metric: str
    old: float | None  # None: the point (or the metric) is new
    new: float | None  # None: the point (or the metric) is gone
    relative: float  # (new - old) / |old|; inf when old == 0; nan when one is missing

    @property
    def absolute(self) -> float:
        return (self.new - self.old) if self.old is not None and self.new is not None else math.nan

    def line(self) -> str:
        old = "-" if self.old is None else f"{self.old:.6g}"
        new = "-" if self.new is None else f"{self.new:.6g}"
        rel = (
            "new"
            if self.old is None
            else "removed"
            if self.new is None
            else f"{100 * self.relative:+.3g} %"
            if math.isfinite(self.relative)
            else "from 0"
        )
        return f"{self.metric:22s} {self.point}: {old} -> {new} ({rel})"


@dataclass(frozen=True)
class Diff:
    baseline: str  # where the old values came from
    current: str
    points_compared: int
    changes: tuple[MetricChange, ...]  # largest relative change first
    added_points: tuple[str, ...]
    removed_points: tuple[str, ...]
    input_changes: tuple[str, ...]  # provenance that moved (params digest, model hashes)
    added_metrics: tuple[str, ...] = ()  # metric columns only the current table has
    removed_metrics: tuple[str, ...] = ()  # metric columns only the baseline has

    @property
    def moved(self) -> bool:
        return bool(
            self.changes or self.added_points or self.removed_points or self.added_metrics or self.removed_metrics
        )

    def frame(self) -> pd.DataFrame:
        """The change table (as the report shows it)."""
        return pd.DataFrame(
            [
                {
                    "metric": c.metric,
                    "point": c.point,
                    "old": c.old,
                    "new": c.new,
                    "change": c.absolute,
                    "relative_%": 100 * c.relative if math.isfinite(c.relative) else c.relative,
                }
                for c in self.changes
            ],
            columns=["metric", "point", "old", "new", "change", "relative_%"],
        )

    def summary(self) -> str:
        if not self.moved:
            return f"no change: {self.points_compared} points, every metric equal to {self.baseline}"
        return (
            f"{len(self.changes)} metric value(s) changed over {self.points_compared} "
            f"points compared with {self.baseline}"
            + (f"; {len(self.added_points)} new point(s)" if self.added_points else "")
            + (f"; {len(self.removed_points)} point(s) gone" if self.removed_points else "")
            + (f"; {len(self.added_metrics)} new metric(s)" if self.added_metrics else "")
            + (f"; {len(self.removed_metrics)} metric(s) gone" if self.removed_metrics else "")
        )

    def lines(self, top: int | None = None) -> list[str]:
        out = [self.summary()]
        out += [f"  inputs: {c}" for c in self.input_changes]
        for what, names in (("new metrics", self.added_metrics), ("metrics gone", self.removed_metrics)):
            if names:
                shown_names = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
                out.append(f"  {what}: {shown_names}")
        shown = self.changes if top is None else self.changes[:top]
        out += [f"  {c.line()}" for c in shown]
        if top is not None and len(self.changes) > top:
            out.append(f"  ... {len(self.changes) - top} more (hrc diff lists them all)")
        out += [f"  new point {p}" for p in self.added_points[: top or None]]
        out += [f"  point gone {p}" for p in self.removed_points[: top or None]]
        return out


def _keys(df: pd.DataFrame) -> list[str]:
    return [c for c in KEY_COLUMNS if c in df] + sorted(c for c in df if str(c).startswith("param:"))


def _metrics(df: pd.DataFrame) -> list[str]:
    return [
        c
        for c in df.columns
        if c not in PROVENANCE
        and c not in KEY_COLUMNS
        and not str(c).startswith(("param:", "kind:", "exact:"))
        and (pd.api.types.is_numeric_dtype(df[c]) or _errored_numbers(df[c]))
    ]


def _errored_numbers(col: pd.Series) -> bool:
    """A value column where a property errored at some points (``ERROR`` cells)."""
    vals = col.dropna()
    return bool(len(vals)) and (vals == "ERROR").any() and all(v == "ERROR" or _num(v) is not None for v in vals)


def _label(key_cols: list[str], values: tuple[Any, ...]) -> str:
    parts = []
    for c, v in zip(key_cols, values):
        if isinstance(v, float) and math.isnan(v):
            continue
        parts.append(f"{c}={v:g}" if isinstance(v, float) else f"{c}={v}")
    return " ".join(parts)


def _index(df: pd.DataFrame, keys: list[str]) -> dict[str, pd.Series]:
    out: dict[str, pd.Series] = {}
    for _, row in df.iterrows():
        label = _label(keys, tuple(row.get(k, math.nan) for k in keys))
        if label in out:
            raise DiffError(f"two rows of one metrics table share the point {label}")
        out[label] = row
    return out


def _differs(old: float, new: float) -> bool:
    return abs(new - old) > ABS_TOL + REL_TOL * abs(old)


def _num(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f


def compare(old: pd.DataFrame, new: pd.DataFrame, *, baseline: str = "baseline", current: str = "current") -> Diff:
    keys = [k for k in dict.fromkeys(_keys(old) + _keys(new))]
    old, new = old.copy(), new.copy()
    for df in (old, new):
        for k in keys:
            if k not in df:
                df[k] = math.nan  # a parameter swept only on one side
    a, b = _index(old, keys), _index(new, keys)
    old_m, new_m = _metrics(old), _metrics(new)
    metrics = [m for m in new_m if m in old_m]  # per point: metrics both tables have
    changes = []
    inputs: list[str] = []
    for label in a.keys() & b.keys():
        ro, rn = a[label], b[label]
        for m in metrics:
            vo, vn = _num(ro.get(m)), _num(rn.get(m))
            if vo is None and vn is None:
                continue
            if vo is None or vn is None:
                changes.append(MetricChange(label, m, vo, vn, math.nan))
            elif _differs(vo, vn):
                rel = (vn - vo) / abs(vo) if vo != 0 else math.inf
                changes.append(MetricChange(label, m, vo, vn, rel))
    for col, what in (("params_digest", "parameters sha256"), ("model_sha256", "model sha256")):
        if col in old and col in new:
            moved = sorted(l for l in a.keys() & b.keys() if str(a[l].get(col)) != str(b[l].get(col)))
            if moved:
                olds = sorted({str(a[l][col])[:12] for l in moved})
                news = sorted({str(b[l][col])[:12] for l in moved})
                inputs.append(
                    f"{what} changed at {len(moved)} of {len(a.keys() & b.keys())} "
                    f"points ({', '.join(olds[:3])}{'...' if len(olds) > 3 else ''}"
                    f" -> {', '.join(news[:3])}{'...' if len(news) > 3 else ''})"
                )

    def size(c: MetricChange) -> tuple[int, float, str, str]:
        r = c.relative
        # missing values and changes from 0 first, then by |relative change|
        return (0 if math.isnan(r) or math.isinf(r) else 1, -abs(r) if math.isfinite(r) else 0.0, c.metric, c.point)

    changes.sort(key=size)
    return Diff(
        baseline,
        current,
        len(a.keys() & b.keys()),
        tuple(changes),
        tuple(sorted(b.keys() - a.keys())),
        tuple(sorted(a.keys() - b.keys())),
        tuple(inputs),
        tuple(m for m in new_m if m not in old_m),
        tuple(m for m in old_m if m not in new_m),
    )


# --- baselines ---------------------------------------------------------------------


def read_metrics(path: Path) -> pd.DataFrame:
    try:
        return pd.read_csv(path)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise DiffError(f"{path}: cannot read a metrics table ({exc})") from None


def _git(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30)


def committed_metrics(current: Path, rev: str = "HEAD") -> pd.DataFrame | None:
    """``rev``'s committed version of the file ``current`` (None when it is not in git)."""
    folder = current.resolve().parent
    if not folder.exists():
        return None
    try:
        top = _git(folder, "rev-parse", "--show-toplevel")
    except (OSError, subprocess.SubprocessError):
        return None
    if top.returncode != 0:
        return None
    rel = current.resolve().relative_to(Path(top.stdout.strip()).resolve())
    shown = _git(folder, "show", f"{rev}:{rel.as_posix()}")
    if shown.returncode != 0:
        return None
    return pd.read_csv(io.StringIO(shown.stdout))


def resolve_baseline(baseline: str | None, current: Path) -> tuple[str, pd.DataFrame]:
    """(description, old metrics) for ``hrc diff [BASELINE]`` against the file ``current``."""
    if baseline is None or baseline in ("HEAD",):
        rev = baseline or "HEAD"
        df = committed_metrics(current, rev)
        if df is None:
            raise DiffError(
                f"{current}: no committed version in git ({rev}); pass a baseline "
                f"(a metrics CSV, a results folder or a git revision)"
            )
        return f"{rev}:{current.name} (committed)", df
    p = Path(baseline)
    if p.is_dir():
        f = p / "tables" / "metrics.csv" if (p / "tables").is_dir() else p / "metrics.csv"
        if not f.exists():
            raise DiffError(f"{p}: no tables/metrics.csv in this results folder")
        return str(f), read_metrics(f)
    if p.exists():
        return str(p), read_metrics(p)
    df = committed_metrics(current, baseline)
    if df is None:
        raise DiffError(
            f"baseline {baseline!r}: not a file, a results folder or a git revision with {current.name} committed"
        )
    return f"{baseline}:{current.name}", df


def diff_metrics(baseline: str | None, current: Path) -> Diff:
    if not current.exists():
        raise DiffError(f"{current}: no current metrics table (run hrc sweep or hrc verify)")
    paper = RESULTS / "tables" / "metrics.csv"
    if baseline is None and committed_metrics(current) is None and (old := committed_metrics(paper)) is not None:
        # a results folder git does not hold (results/runs/..., any other folder): against
        # the committed paper results
        label = f"HEAD:{paper.relative_to(ROOT)} (the committed paper results)"
    else:
        label, old = resolve_baseline(baseline, current)
    return compare(old, read_metrics(current), baseline=label, current=str(current))
