"""The calibration file (generator/config/calibration.toml): free parameters with bounds and
reasons, fixed overrides, the target cells, the objective's constants and the budget.

Every error is one :class:`CalibrationError` line naming the file and the key."""

from __future__ import annotations

__all__ = [
    "Budget",
    "CalibrationConfig",
    "CalibrationError",
    "DEFAULT_CALIBRATED_PARAMS",
    "DEFAULT_CALIBRATION",
    "DEFAULT_OUT",
    "FreeParameter",
    "MAGNITUDES",
    "OTHERS",
    "Objective",
    "TABLES",
    "load_calibration",
]

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from generator.errors import HrcError
from generator.paths import CONFIG, RESULTS
from generator.pipeline.collate import PAPER, PAPER_MIXES
from generator.pipeline.sweep import ENGINES
from generator.model.param_sources import paper_stated, unread_keys

DEFAULT_CALIBRATION = CONFIG / "calibration.toml"
DEFAULT_CALIBRATED_PARAMS = CONFIG / "paper_calibrated.toml"
DEFAULT_OUT = RESULTS / "calibration"
TABLES = ("efficiency", "fatigue", "accuracy")  # paper Tables 3, 4, 5
OTHERS = ("no-trust", "single-round")


class CalibrationError(HrcError):
    """A bad calibration file or a calibration that cannot run."""


@dataclass(frozen=True)
class FreeParameter:
    key: str  # dotted key of the parameter file
    lo: float
    hi: float
    reason: str  # why it is free and why these bounds
    integer: bool = False

    def value(self, u: float, digits: int) -> float | int:
        """The parameter's value at position u in [0, 1] of its range (rounded)."""
        v = self.lo + min(max(u, 0.0), 1.0) * (self.hi - self.lo)
        return int(round(v)) if self.integer else round(v, digits)

    def position(self, v: float) -> float:
        return (v - self.lo) / (self.hi - self.lo)


@dataclass(frozen=True)
class Budget:
    seed: int
    screen: int  # Latin-hypercube points
    local: int  # Nelder-Mead evaluations after the screen
    local_step: float  # initial simplex size, fraction of each range
    sensitivity: bool  # one step per parameter at the optimum
    sensitivity_step: float  # fraction of each range


@dataclass(frozen=True)
class Objective:
    near_zero: float  # |ours| below this (percentage points) has no sign
    disagree_penalty: float  # per cell without sign agreement, added to its magnitude term
    big: float  # weight of one missing sign agreement (lexicographic)
    weights: Mapping[str, float]  # per table
    magnitude: str = "mean_square"  # MAGNITUDES: the term after the sign count


MAGNITUDES = ("mean_square", "median")


@dataclass(frozen=True)
class CalibrationConfig:
    source: Path
    name: str
    params_file: Path
    robot: str
    digits: int
    free: tuple[FreeParameter, ...]
    fixed: tuple[tuple[str, Any], ...]
    tables: tuple[str, ...]
    vs: tuple[str, ...]
    mixes: tuple[float, ...]
    objective: Objective
    budget: Budget
    properties: Path
    engine: str = "storm"  # the runner's engine for every evaluation (ENGINES)

    def cells(self) -> list[tuple[str, str, float]]:
        """The target cells (metric, vs, mix) in the paper's order."""
        return [
            (m, o, mix)
            for (m, o) in PAPER
            if m in self.tables and o in self.vs
            for mix in PAPER_MIXES
            if mix in self.mixes
        ]


def _get(src: Path, table: Mapping[str, Any], key: str, where: str, kind: type | tuple) -> Any:
    if key not in table:
        raise CalibrationError(f"{src}: missing key '{where}.{key}'")
    v = table[key]
    if isinstance(v, bool) and kind is not bool or not isinstance(v, kind):
        raise CalibrationError(f"{src}: key '{where}.{key}': expected {kind}, got {v!r}")
    return v


def load_calibration(path: Path | None = None) -> CalibrationConfig:
    src = Path(path) if path else DEFAULT_CALIBRATION
    try:
        raw = tomllib.loads(src.read_text())
    except OSError as exc:
        raise CalibrationError(f"{src}: cannot read calibration file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise CalibrationError(f"{src}: TOML syntax error: {exc}") from None
    known = {"calibration", "free", "fixed", "target", "objective", "budget"}
    for k in raw:
        if k not in known:
            raise CalibrationError(f"{src}: unknown table '{k}'; expected {sorted(known)}")
    cal = raw.get("calibration", {})
    num = (int, float)
    free = []
    for key, spec in raw.get("free", {}).items():
        where = f"free.{key}"
        lo, hi = (float(_get(src, spec, k, where, num)) for k in ("lo", "hi"))
        if not lo < hi:
            raise CalibrationError(f"{src}: key '{where}': expected lo < hi, got {lo}, {hi}")
        free.append(FreeParameter(key, lo, hi, _get(src, spec, "reason", where, str), bool(spec.get("integer", False))))
    if not free:
        raise CalibrationError(f"{src}: no [free] parameter: nothing to calibrate")
    tgt, obj, bud = raw.get("target", {}), raw.get("objective", {}), raw.get("budget", {})
    tables = tuple(tgt.get("tables", TABLES))
    vs = tuple(tgt.get("vs", OTHERS))
    mixes = tuple(float(m) for m in tgt.get("mixes", PAPER_MIXES))
    for t in tables:
        if t not in TABLES:
            raise CalibrationError(f"{src}: key 'target.tables': {t!r} is not one of {TABLES}")
    for o in vs:
        if o not in OTHERS:
            raise CalibrationError(f"{src}: key 'target.vs': {o!r} is not one of {OTHERS}")
    for m in mixes:
        if m not in PAPER_MIXES:
            raise CalibrationError(f"{src}: key 'target.mixes': {m} is not a paper mix {PAPER_MIXES}")
    weights = {t: float(obj.get("weights", {}).get(t, 1.0)) for t in TABLES}
    magnitude = obj.get("magnitude", "mean_square")
    if magnitude not in MAGNITUDES:
        raise CalibrationError(
            f"{src}: key 'objective.magnitude': expected one of {', '.join(MAGNITUDES)}, got {magnitude!r}"
        )
    objective = Objective(
        float(obj.get("near_zero", 0.05)),
        float(obj.get("disagree_penalty", 5.3)),
        float(obj.get("big", 1000.0)),
        weights,
        magnitude,
    )
    budget = Budget(
        int(_get(src, bud, "seed", "budget", int)),
        int(_get(src, bud, "screen", "budget", int)),
        int(_get(src, bud, "local", "budget", int)),
        float(bud.get("local_step", 0.15)),
        bool(bud.get("sensitivity", True)),
        float(bud.get("sensitivity_step", 0.05)),
    )
    params_file = (src.parent / _get(src, cal, "params", "calibration", str)).resolve()
    try:
        stated, unread = paper_stated(params_file), unread_keys(params_file)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CalibrationError(
            f"{src}: key 'calibration.params': cannot read {params_file} ({getattr(exc, 'strerror', None) or exc})"
        ) from None
    for p in free:
        if p.key in stated:
            s = stated[p.key]
            raise CalibrationError(
                f"{src}: key 'free.{p.key}': {params_file.name}:{s.line} marks it [paper] "
                f"({s.comment or 'its section is marked [paper]'}); the paper-stated values "
                f"stay fixed"
            )
        if p.key in unread:
            raise CalibrationError(
                f"{src}: key 'free.{p.key}': cannot find the line that declares it in "
                f"{params_file.name} (unusual TOML syntax), so cannot tell whether the paper "
                f"states it; write it as 'key = value  # [chosen] ...' under its section"
            )
    props = (src.parent / cal.get("properties", "calibration.props")).resolve()
    engine = cal.get("engine", "storm")
    if engine not in ENGINES:
        raise CalibrationError(f"{src}: key 'calibration.engine': expected one of {', '.join(ENGINES)}, got {engine!r}")
    return CalibrationConfig(
        src,
        str(cal.get("name", "calibration")),
        params_file,
        str(cal.get("robot", "high")),
        int(cal.get("digits", 4)),
        tuple(free),
        tuple(sorted(raw.get("fixed", {}).items())),
        tables,
        vs,
        mixes,
        objective,
        budget,
        props,
        engine,
    )
