"""Robustness to task-mix shift: the strategy tables designed for p0 (file
``hrc_<robot>_p<p0>.pm``) are kept fixed while the true task mix p moves over [0, 1] --
a dense float sweep on the full model (:func:`robustness`) and exact rational functions of
p from StormEngine's parametric check on a small horizon (:func:`parametric_robustness`),
cross-checked against float point checks.

A parametric DTMC build took 21.7 s at 15 rounds, 25.3 s at 16 and 32.2 s at 17 on the
2-core machine, so 16 is the largest horizon that builds in < 30 s.
"""

from __future__ import annotations

__all__ = [
    "PARAMETRIC_ROUNDS",
    "SWEEP_PS",
    "accuracy_ranges",
    "fmt_intervals",
    "parametric_functions",
    "parametric_robustness",
    "robustness",
]

import math
import tempfile
import time
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import pandas as pd

from generator.errors import HrcError
from generator.model.game import build_tables
from generator.model.params import Params, load_params
from generator.paths import RESULTS
from generator.render.prism import MODELS, render_model
from generator.studies.beyond.common import (
    ACCURACY,
    EFFICIENCY,
    ENGINE,
    STRATEGY_NAMES,
    dtmc_point,
    named,
    record_index,
    strategy_values,
    study_model,
)
from generator.studies.beyond.exact import RationalFunction

SWEEP_PS: tuple[float, ...] = tuple(round(0.1 * k, 1) for k in range(11))
PARAMETRIC_ROUNDS = 16  # largest horizon whose parametric DTMC builds in < 30 s (measured)


def _pct(a: float | None, b: float | None) -> float | None:
    return None if a is None or not b or not math.isfinite(b) else 100.0 * a / b


def robustness(
    params: Params | None = None,
    *,
    robot: str = "high",
    design_mix: float = 0.5,
    ps: Sequence[float] = SWEEP_PS,
    xs: Sequence[int] = (0, 1, 2),
    rounds: int | None = None,
    results_dir: Path = RESULTS,
    use_records: bool = True,
    progress: Callable[[str], None] | None = None,
) -> pd.DataFrame:
    """Efficiency and accuracy of the strategies designed for ``design_mix`` at true task
    mixes ``ps`` (float builds, sound value iteration), one row per (strategy, p)."""
    params = params or load_params()
    say = progress or (lambda _msg: None)
    n = rounds or params.rounds
    thr = params.accuracy_requirement
    index = record_index(results_dir) if use_records and n == params.rounds else {}
    version = ENGINE.version()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-") as tmpd:
        path, sha, where = study_model(params, robot, "dtmc", design_mix, n, Path(tmpd))
        matched: dict[float, dict[str, Any]] = {}
        if 2 in xs:  # ISTSG designed for the true p, where such a file exists (design mixes)
            for p in ps:
                if any(math.isclose(p, m) for m in params.design_task_mixes):
                    mp, msha, _ = study_model(params, robot, "dtmc", p, n, Path(tmpd))
                    matched[p] = strategy_values(mp, msha, 2, p, index)
        for x in xs:
            for p in ps:
                t0 = time.perf_counter()
                v = strategy_values(path, sha, x, p, index)
                mv = matched.get(p) if x == 2 else None
                rows.append(
                    {
                        "matched_design_efficiency": mv["efficiency"] if mv else None,
                        "matched_design_accuracy": mv["accuracy"] if mv else None,
                        "efficiency_pct_of_matched": _pct(v["efficiency"], mv["efficiency"]) if mv else None,
                        "robot": robot,
                        "design_mix": design_mix,
                        "x": x,
                        "strategy": STRATEGY_NAMES[x],
                        "p": p,
                        "efficiency": v["efficiency"],
                        "efficiency_lower": v.get("efficiency_lower"),
                        "efficiency_upper": v.get("efficiency_upper"),
                        "accuracy": v["accuracy"],
                        "accuracy_lower": v.get("accuracy_lower"),
                        "accuracy_upper": v.get("accuracy_upper"),
                        "meets_accuracy": v["accuracy"] >= thr,
                        "seconds": time.perf_counter() - t0,
                        "source": v["source"],
                        "rounds": n,
                        "model": where,
                        "model_sha256": sha,
                        "engine": version,
                        "bound_type": "sound value iteration (value with lower/upper bounds)",
                    }
                )
                say(
                    f"robustness x={x} p={p:g}: eff {v['efficiency']:.2f} acc {v['accuracy']:.4f} "
                    f"({time.perf_counter() - t0:.1f} s)"
                )
    return pd.DataFrame(rows)


def accuracy_ranges(df: pd.DataFrame, threshold: float = 0.9) -> pd.DataFrame:
    """Per strategy: the grid points with accuracy >= threshold, as intervals, with the
    crossing points linearly interpolated between neighbouring grid points."""
    out = []
    for (x, name), g in df.sort_values("p").groupby(["x", "strategy"]):
        ps, acc = list(g["p"]), list(g["accuracy"])
        intervals: list[tuple[float, float]] = []
        start = None
        for i, (p, a) in enumerate(zip(ps, acc)):
            ok = a >= threshold
            if ok and start is None:
                start = ps[0] if i == 0 else _cross(ps[i - 1], acc[i - 1], p, a, threshold)
            if not ok and start is not None:
                intervals.append((start, _cross(ps[i - 1], acc[i - 1], p, a, threshold)))
                start = None
        if start is not None:
            intervals.append((start, ps[-1]))
        grid = [p for p, a in zip(ps, acc) if a >= threshold]
        out.append(
            {
                "x": x,
                "strategy": name,
                "grid_points_meeting": ", ".join(f"{p:g}" for p in grid) or "none",
                "range_interpolated": fmt_intervals(intervals),
                "min_accuracy": min(acc),
                "p_at_min": ps[acc.index(min(acc))],
            }
        )
    return pd.DataFrame(out)


def _cross(p0: float, a0: float, p1: float, a1: float, thr: float) -> float:
    return p0 + (thr - a0) * (p1 - p0) / (a1 - a0) if a1 != a0 else p0


def fmt_intervals(iv: Iterable[tuple[float, float]], digits: int = 3) -> str:
    parts = [f"[{a:.{digits}f}, {b:.{digits}f}]" for a, b in iv]
    return " u ".join(parts) if parts else "empty"


def parametric_functions(
    path: Path | str, x: int, properties: Mapping[str, str] | None = None
) -> tuple[dict[str, RationalFunction], dict[str, float]]:
    """Exact rational functions of the open p for a DTMC with x instantiated (StormEngine's
    parametric check): ({name: function}, {"states", "transitions", "build_seconds", "check_seconds"})."""
    texts = dict(properties or {"efficiency": EFFICIENCY, "accuracy": ACCURACY})
    run = ENGINE.check_parametric(model=Path(path), properties=named(texts), constants={"x": x}, parameters=["p"])
    fns = {}
    for r in run.results:
        if r.error or r.exact is None:
            raise HrcError(f"{path}: {r.name}: {r.error or 'no rational function'}")
        fns[r.name] = RationalFunction(r.exact, "p")
    info = {
        "states": run.states,
        "transitions": run.transitions,
        "build_seconds": run.build_seconds,
        "check_seconds": sum(r.seconds for r in run.results),
    }
    return fns, info


def _strategy_lines(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines() if line.strip().startswith("formula pe_")]


def parametric_robustness(
    params: Params | None = None,
    *,
    robot: str = "high",
    design_mix: float = 0.5,
    rounds: int = PARAMETRIC_ROUNDS,
    xs: Sequence[int] = (0, 1, 2),
    check_ps: Sequence[float] = (0.2, 0.5, 0.8),
    curve_points: int = 101,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Exact efficiency and accuracy as rational functions of p (strategy tables of
    ``design_mix`` fixed, ``rounds``-round horizon), with float point checks at ``check_ps``
    and the exact p-range where accuracy >= the requirement."""
    params = params or load_params()
    say = progress or (lambda _msg: None)
    thr = params.accuracy_requirement
    pp = params.replace("game.rounds", rounds) if rounds != params.rounds else params
    tables = build_tables(pp, robot)
    full = render_model(build_tables(params, robot), "dtmc", design_mix, MODELS)
    out: dict[str, Any] = {
        "robot": robot,
        "design_mix": design_mix,
        "rounds": rounds,
        "engine": ENGINE.version(),
        "accuracy_requirement": thr,
        "bound_type": "exact (rational functions of p)",
        "strategies": {},
    }
    with tempfile.TemporaryDirectory(prefix="hrc-beyond-par-") as tmpd:
        rendered = render_model(tables, "dtmc", design_mix, Path(tmpd))
        rendered.path.write_text(rendered.text)
        out["model"] = f"{rendered.path.name} rendered with rounds={rounds} (temp)"
        out["model_sha256"] = rendered.sha256
        out["strategy_tables_match_full_model"] = _strategy_lines(rendered.text) == _strategy_lines(full.text)
        for x in xs:
            exact, info = parametric_functions(rendered.path, x)
            entry: dict[str, Any] = {"strategy": STRATEGY_NAMES[x], **info, "functions": {}, "point_checks": []}
            for name, f in exact.items():
                entry["functions"][name] = {"text": f.text, "degree_num_den": f.degree}
            for p in check_ps:
                fl = dtmc_point(rendered.path, {"x": x, "p": p})
                for name, f in exact.items():
                    v_exact = f(p)
                    entry["point_checks"].append(
                        {
                            "p": p,
                            "property": name,
                            "exact": str(v_exact),
                            "exact_float": float(v_exact),
                            "float_check": fl[name],
                            "abs_diff": abs(float(v_exact) - fl[name]),
                        }
                    )
            entry["max_abs_diff"] = max(c["abs_diff"] for c in entry["point_checks"])
            entry["accuracy_ge_requirement"] = exact["accuracy"].level_set(thr)
            grid = [Fraction(k, curve_points - 1) for k in range(curve_points)]
            entry["curve"] = {
                "p": [float(g) for g in grid],
                **{name: [float(f(g)) for g in grid] for name, f in exact.items()},
            }
            say(
                f"parametric N={rounds} x={x}: build {info['build_seconds']:.1f} s, check {info['check_seconds']:.1f} s, "
                f"max |exact - float| = {entry['max_abs_diff']:.2e}, accuracy >= {thr}: "
                f"{fmt_intervals(entry['accuracy_ge_requirement'], 4)}"
            )
            out["strategies"][str(x)] = entry
    return out
