"""The requirement side of the report: verdict counts, the traceability matrix
(requirement x (robot, strategy, task mix)) and the evidence of every verdict, each row
read from the sweep record the verdict was computed from."""

from __future__ import annotations

__all__ = [
    "Cell",
    "Counts",
    "Evidence",
    "Matrix",
    "MatrixRow",
    "RequirementView",
    "STATUSES",
    "anchor",
    "count",
    "fmt",
    "matrix",
    "requirement_views",
    "signed",
]

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from generator.pipeline.records import Point, Record
from generator.tolerances import same_float
from generator.props.files import read_properties

STATUSES = ("PASS", "FAIL", "XFAIL", "XPASS", "ERROR", "INCONCLUSIVE")


@dataclass(frozen=True)
class Counts:
    passed: int
    failed: int
    xfail: int
    xpass: int
    errors: int
    inconclusive: int = 0
    accepted: int = 0  # of the inconclusive ones, accepted explicitly

    @property
    def total(self) -> int:
        return self.passed + self.failed + self.xfail + self.xpass + self.errors + self.inconclusive

    def sentence(self) -> str:
        return (
            f"{self.passed} passed, {self.failed} failed, {self.xfail} expected failures, "
            f"{self.xpass} unexpected passes, {self.errors} errors, {self.inconclusive} "
            f"inconclusive ({self.accepted} accepted)"
        )


def count(verdicts: Sequence[Any]) -> Counts:
    s = [v.status for v in verdicts]
    return Counts(
        s.count("PASS"),
        s.count("FAIL"),
        s.count("XFAIL"),
        s.count("XPASS"),
        s.count("ERROR"),
        s.count("INCONCLUSIVE"),
        sum(1 for v in verdicts if v.status == "INCONCLUSIVE" and v.is_accepted),
    )


def anchor(name: str) -> str:
    return "req-" + re.sub(r"[^A-Za-z0-9_-]+", "-", name)


def fmt(v: Any, digits: int = 6) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return f"{v:.{digits}g}"
    return str(v)


def signed(v: float | None) -> str:
    return "" if v is None else f"{v:+.3g}"


@dataclass(frozen=True)
class Evidence:
    """One verdict with everything it rests on."""

    requirement: str
    anchor: str  # id of this row (the matrix cell links here)
    robot: str
    strategy: str
    p: float
    design_mix: float
    overrides: str
    status: str
    value: str
    bounds: str  # [lower, upper] the engine guaranteed, or ""
    kind: str
    margin: float | None
    model: str
    model_sha256: str
    engine: str
    engine_version: str
    seconds: float | None
    note: str
    finite: str = ""  # the finite model's own status (before expected failures)
    game_status: str = ""  # the game's: PASS FAIL UNDECIDED UNSUPPORTED ERROR, "" = not run
    game: str = ""  # the game's evidence in one line


@dataclass(frozen=True)
class RequirementView:
    name: str
    anchor: str
    text: str
    op: str
    bound: float
    rationale: str
    file: str
    line: int | None
    scope: str
    xfail_reasons: tuple[tuple[str, str], ...]  # (condition, reason)
    counts: Counts
    min_margin: float | None  # smallest margin of the passing verdicts
    worst_margin: float | None  # smallest margin of the failing verdicts
    status: str  # worst verdict: FAIL > ERROR > XPASS > INCONCLUSIVE > XFAIL > PASS
    evidence: tuple[Evidence, ...]
    layer: str = "both"  # "game": checked by the game alone
    game_counts: str = ""  # the game verdicts by status
    error: str = ""  # the requirement itself is broken (ERROR)


@dataclass(frozen=True)
class Cell:
    status: str  # a verdict status, or "" when out of scope
    text: str  # the margin, signed, 3 significant digits
    title: str
    href: str
    thin: bool = False  # passing, but by less than the measured approximation error
    game: str = ""  # the game verdict's status ("" = not run)


@dataclass(frozen=True)
class MatrixRow:
    requirement: str
    req_anchor: str
    first: bool  # first row of its requirement (carries the requirement's name)
    span: int  # rows of this requirement
    robot: str
    strategy: str
    extra: str  # design mix (when it differs from p) and parameter overrides
    cells: tuple[Cell, ...]


@dataclass(frozen=True)
class Matrix:
    columns: tuple[str, ...]  # task mixes p as text
    rows: tuple[MatrixRow, ...]


def _overrides(point: Point) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(point.overrides))


def _record_index(records: Sequence[Record]) -> dict[str, Record]:
    return {r.label: r for r in records}


def _evidence(v: Any, rec: Record | None, idx: int) -> Evidence:
    pt, req = v.point, v.requirement
    game = getattr(v, "game", None)
    res, run = None, None
    if rec is not None and rec.ok:
        for run in rec.runs:
            res = next((r for r in run.results if r.name == f"{req.name}__value"), None)
            if res is not None:
                break
    bounds = ""
    if (
        res is not None
        and isinstance(res.lower, (int, float))
        and isinstance(res.upper, (int, float))
        and res.lower != res.upper
    ):
        bounds = f"[{fmt(res.lower, 10)}, {fmt(res.upper, 10)}]"
    value = fmt(v.value, 6)
    if res is not None and res.exact:
        value = f"{value} (= {res.exact})" if len(res.exact) <= 40 else value
    model = rec.model if rec is not None and rec.ok else None
    return Evidence(
        requirement=req.name,
        anchor=f"ev-{anchor(req.name)[4:]}-{idx}",
        robot=pt.robot,
        strategy=pt.strategy,
        p=pt.p,
        design_mix=pt.design_mix,
        overrides=_overrides(pt),
        status=v.status,
        value=value,
        bounds=bounds,
        kind=res.kind if res else "",
        margin=v.margin,
        model=model.path if model else "",
        model_sha256=model.sha256 if model else "",
        engine=run.engine if run else "",
        engine_version=run.engine_version if run else "",
        seconds=res.seconds if res else None,
        note="; ".join(
            dict.fromkeys(
                x
                for x in (
                    v.expected_failure,
                    v.error,
                    getattr(v, "reason", "") if v.status in ("FAIL", "INCONCLUSIVE") else "",
                    v.acceptance(),
                )
                if x
            )
        ),
        finite=getattr(v, "finite_status", v.status),
        game_status=game.status if game is not None else "",
        game=game.text() if game is not None else "",
    )


def _worst(statuses: Sequence[str]) -> str:
    for s in ("FAIL", "ERROR", "XPASS", "INCONCLUSIVE", "XFAIL", "PASS"):
        if s in statuses:
            return s
    return "PASS" if not statuses else statuses[0]


def requirement_views(
    requirements: Sequence[Any],
    verdicts: Sequence[Any],
    records: Sequence[Record],
    requirements_file: Path | None,
    root: Path,
) -> list[RequirementView]:
    lines: dict[str, int] = {}
    if requirements_file is not None and requirements_file.exists():
        lines = {p.name: p.line for p in read_properties(path=requirements_file)}
    rel = ""
    if requirements_file is not None:
        rf = requirements_file.resolve()
        rel = str(rf.relative_to(root)) if rf.is_relative_to(root) else str(rf)
    index = _record_index(records)
    out = []
    k = 0
    for req in requirements:
        mine = [v for v in verdicts if v.requirement.name == req.name]
        ev = []
        for v in mine:
            if v.point is None:  # the requirement itself is broken: no point to show
                continue
            ev.append(_evidence(v, index.get(v.point.label()), k))
            k += 1
        margins = [v.margin for v in mine if v.margin is not None and v.status == "PASS"]
        failing = [v.margin for v in mine if v.margin is not None and v.status == "FAIL"]
        out.append(
            RequirementView(
                name=req.name,
                anchor=anchor(req.name),
                text=req.text,
                op=req.op,
                bound=req.bound,
                rationale=req.rationale,
                file=rel,
                line=lines.get(req.name),
                scope=" ".join(f"{k_}={','.join(v_)}" for k_, v_ in req.scope.items()) or "every point",
                xfail_reasons=tuple(
                    (",".join(f"{a}={b}" for a, b in cond.items()), reason) for cond, reason in req.xfail
                ),
                counts=count(mine),
                min_margin=min(margins) if margins else None,
                worst_margin=min(failing) if failing else None,
                status=_worst([v.status for v in mine]),
                evidence=tuple(ev),
                layer=next((getattr(v, "layer", "both") for v in mine), "both"),
                game_counts=_game_counts(ev),
                error=req.error or "",
            )
        )
    return out


def _game_counts(ev: Sequence[Evidence]) -> str:
    n: dict[str, int] = {}
    for e in ev:
        if e.game_status:
            n[e.game_status] = n.get(e.game_status, 0) + 1
    return ", ".join(f"{c} {k}" for k, c in sorted(n.items())) if n else "not run"


def matrix(views: Sequence[RequirementView], thin: frozenset[str] = frozenset()) -> Matrix:
    """Rows: requirement x (robot, strategy[, design mix, overrides]); columns: task mix p.
    ``thin``: evidence anchors whose margin is below the measured approximation error."""
    ps = sorted({e.p for v in views for e in v.evidence}, reverse=True)
    rows: list[MatrixRow] = []
    order = {"no-trust": 0, "single-round": 1, "multi-round": 2}
    for view in views:
        keys = sorted(
            {(e.robot, e.strategy, _extra(e)) for e in view.evidence},
            key=lambda t: (t[0], order.get(t[1], 9), t[1], t[2]),
        )
        for i, (robot, strategy, extra) in enumerate(keys):
            by_p = {e.p: e for e in view.evidence if (e.robot, e.strategy, _extra(e)) == (robot, strategy, extra)}
            cells = []
            for p in ps:
                e = by_p.get(p)
                if e is None:
                    cells.append(Cell("", "–", "not in the requirement's scope", ""))
                    continue
                title = (
                    f"{view.name} {robot} {strategy} p={p:g}: {e.status}; finite model "
                    f"{e.finite}, value {e.value}, margin {signed(e.margin) or 'n/a'}; "
                    f"{e.game or 'game not run'}"
                )
                if e.anchor in thin:
                    title += " (smaller than the measured approximation error)"
                cells.append(
                    Cell(e.status, signed(e.margin) or e.status, title, f"#{e.anchor}", e.anchor in thin, e.game_status)
                )
            rows.append(MatrixRow(view.name, view.anchor, i == 0, len(keys), robot, strategy, extra, tuple(cells)))
    return Matrix(tuple(f"{p:g}" for p in ps), tuple(rows))


def _extra(e: Evidence) -> str:
    parts = [] if same_float(e.design_mix, e.p) else [f"design {e.design_mix:g}"]
    if e.overrides:
        parts.append(e.overrides)
    return "; ".join(parts)
