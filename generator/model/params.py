"""Typed, frozen parameters loaded from a TOML file (default: config/paper.toml).

Every error is a one-line :class:`ParameterError` naming the file, the dotted key and
what was expected. Unknown keys and missing keys are errors: a typo never falls back
silently to a default.
"""

from __future__ import annotations

__all__ = [
    "AccuracyRewards",
    "Estimator",
    "FATIGUE_MODELS",
    "Fatigue",
    "Human",
    "Numerics",
    "Params",
    "Robot",
    "SCENARIO_KINDS",
    "Strategy",
    "TASKS",
    "TRUST_LEVELS",
    "TimeRewards",
    "Trust",
    "TrustScenario",
    "load_params",
    "parse_params",
]

import dataclasses
import functools
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from generator.tolerances import SAME_FLOAT
from generator.errors import ParameterError

from generator.model.vocabulary import SCENARIO_KINDS, TASKS, TRUST_LEVELS  # noqa: E402,F401  (re-exported)
from generator.paths import DEFAULT_PARAMS  # noqa: E402  (re-exported)


@dataclass(frozen=True)
class TimeRewards:
    exec_check: float
    exec_quit: float
    quit_rexec: float


@dataclass(frozen=True)
class AccuracyRewards:
    exec_check: float
    quit_rexec: float
    exec_quit_success: float
    exec_quit_failure: float


@dataclass(frozen=True)
class Robot:
    name: str
    description: str
    p_success: Mapping[str, float]


@dataclass(frozen=True)
class Human:
    k: float
    c: Mapping[str, float]
    P0: Mapping[str, float]


@dataclass(frozen=True)
class TrustScenario:
    alpha: float
    beta: float
    sigma: float
    source: str


@dataclass(frozen=True)
class Trust:
    initial_belief: tuple[float, ...]
    scenarios: Mapping[str, TrustScenario]  # key "<task>_<kind>"


@dataclass(frozen=True)
class Estimator:
    resolution: int
    belief_sd: float


FATIGUE_MODELS = ("levels", "spells")


@dataclass(frozen=True)
class Fatigue:
    F_max: float
    levels: int
    k_work: float
    t_half: float
    k_rest: float
    lam: float
    initial_level: int
    model: str = "levels"  # "levels" | "spells" (generator/model/fatigue.py)
    anchors_per_level: int = 1  # spells: grid points of F(t0) per level
    saturation: float = 0.01  # spells: u stops counting within this of the limit


@dataclass(frozen=True)
class Strategy:
    grid_step: float
    depth: int
    lambda_R: float
    lambda_P: float


@dataclass(frozen=True)
class Numerics:
    probability_denominator: int
    rounding_denominator: int


@dataclass(frozen=True)
class Params:
    source: str
    rounds: int
    accuracy_requirement: float
    design_task_mixes: tuple[float, ...]
    time_rewards: Mapping[str, TimeRewards]
    accuracy_rewards: AccuracyRewards
    robots: Mapping[str, Robot]
    human: Human
    trust: Trust
    estimator: Estimator
    fatigue: Fatigue
    strategy: Strategy
    numerics: Numerics

    def robot(self, name: str) -> Robot:
        try:
            return self.robots[name]
        except KeyError:
            raise ParameterError(
                f"{self.source}: unknown robot '{name}'; expected one of {sorted(self.robots)}"
            ) from None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able view (used for provenance and hashing)."""
        return _plain(dataclasses.asdict(self))

    def digest(self) -> str:
        """SHA-256 of the canonical JSON of every value (not of the file's comments); kept on
        the instance once computed (a sweep asks for it several times per point)."""
        known = self.__dict__.get("_digest")
        if known is None:
            d = self.to_dict()
            d.pop("source", None)
            known = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
            object.__setattr__(self, "_digest", known)  # not a field: no part of eq, asdict or replace
        return known

    def replace(self, dotted: str, value: Any) -> "Params":
        """A copy with one value changed, e.g. ``replace("fatigue.k_work", 0.2)``.

        Goes through the same validation as the file, so bad values fail the same way.
        """
        raw = _to_raw(self)
        node = raw
        parts = dotted.split(".")
        for part in parts[:-1]:
            if not isinstance(node, dict) or part not in node:
                raise ParameterError(f"{self.source}: unknown parameter '{dotted}'")
            node = node[part]
        if not isinstance(node, dict) or parts[-1] not in node:
            raise ParameterError(f"{self.source}: unknown parameter '{dotted}'")
        node[parts[-1]] = value
        return parse_params(raw, source=f"{self.source} with {dotted}={value!r}")


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def load_params(path: str | Path | None = None) -> Params:
    """Load and validate a parameter file."""
    p = Path(path) if path is not None else DEFAULT_PARAMS
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read parameter file ({exc.strerror})") from None
    return _parse_file(str(p), text)


@functools.lru_cache(maxsize=64)
def _parse_file(source: str, text: str) -> Params:
    """A parameter file's text parsed and validated (memoised on path and text: a sweep
    loads the same file at every point; Params is frozen and nothing mutates its tables;
    errors are raised, not cached)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{source}: TOML syntax error: {exc}") from None
    return parse_params(raw, source=source)


class _Reader:
    """Walks one TOML table, checking keys and types, with dotted names in errors."""

    def __init__(self, source: str, table: Any, where: str):
        if not isinstance(table, dict):
            raise ParameterError(f"{source}: '{where}' must be a table")
        self.source, self.table, self.where, self.used = source, table, where, set()

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, expected: str, got: Any = dataclasses.MISSING) -> ParameterError:
        tail = "" if got is dataclasses.MISSING else f", got {got!r}"
        return ParameterError(f"{self.source}: key '{self._name(key)}': expected {expected}{tail}")

    def get(self, key: str) -> Any:
        if key not in self.table:
            raise ParameterError(f"{self.source}: missing key '{self._name(key)}'")
        self.used.add(key)
        return self.table[key]

    def sub(self, key: str) -> "_Reader":
        return _Reader(self.source, self.get(key), self._name(key))

    def number(
        self, key: str, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False, what: str | None = None
    ) -> float:
        v = self.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(key, what or "a finite number", v)
        if v < lo or v > hi or (lo_open and v == lo):
            raise self.fail(key, what or f"a number in {'(' if lo_open else '['}{lo}, {hi}]", v)
        return float(v)

    def prob(self, key: str) -> float:
        return self.number(key, 0.0, 1.0, what="a probability in [0, 1]")

    def positive(self, key: str) -> float:
        return self.number(key, 0.0, lo_open=True, what="a number > 0")

    def integer(self, key: str, lo: int, hi: int = 10**9) -> int:
        v = self.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise self.fail(key, f"an integer in [{lo}, {hi}]", v)
        return v

    def string(self, key: str) -> str:
        v = self.get(key)
        if not isinstance(v, str):
            raise self.fail(key, "a string", v)
        return v

    def per_task(self, key: str, kind: str = "prob") -> dict[str, float]:
        r = self.sub(key)
        out = {t: (r.prob(t) if kind == "prob" else r.number(t)) for t in TASKS}
        r.done()
        return out

    def done(self) -> None:
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise ParameterError(
                f"{self.source}: unknown key '{self._name(extra[0])}'; expected only {sorted(self.used)}"
            )


def parse_params(raw: Mapping[str, Any], *, source: str = "<params>") -> Params:
    top = _Reader(source, dict(raw), "")

    game = top.sub("game")
    rounds = game.integer("rounds", 1, 100000)
    e_p = game.prob("accuracy_requirement")
    mixes_raw = game.get("design_task_mixes")
    if not isinstance(mixes_raw, list) or not mixes_raw:
        raise game.fail("design_task_mixes", "a non-empty list of probabilities", mixes_raw)
    for m in mixes_raw:
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not 0 <= m <= 1:
            raise game.fail("design_task_mixes", "a non-empty list of probabilities", mixes_raw)
    game.done()

    rew = top.sub("rewards")
    tr = rew.sub("time")
    time_rewards: dict[str, TimeRewards] = {}
    for t in TASKS:
        r = tr.sub(t)
        time_rewards[t] = TimeRewards(r.number("exec_check", 0), r.number("exec_quit", 0), r.number("quit_rexec", 0))
        r.done()
    tr.done()
    ar = rew.sub("accuracy")
    acc = AccuracyRewards(
        *(
            ar.number(k, 0, 1, what="0 or 1 (or a credit in [0, 1])")
            for k in ("exec_check", "quit_rexec", "exec_quit_success", "exec_quit_failure")
        )
    )
    ar.done()
    rew.done()

    rb = top.sub("robots")
    robots: dict[str, Robot] = {}
    for name in list(rb.table):
        r = rb.sub(name)
        robots[name] = Robot(name, r.string("description"), r.per_task("p_success"))
        r.done()
    if not robots:
        raise ParameterError(f"{source}: key 'robots': expected at least one robot table")
    rb.done()

    hu = top.sub("human")
    human = Human(hu.number("k"), hu.per_task("c", kind="number"), hu.per_task("P0"))
    hu.done()

    tru = top.sub("trust")
    b0 = tru.get("initial_belief")
    if (
        not isinstance(b0, list)
        or len(b0) != 7
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1 for v in b0)
    ):
        raise tru.fail("initial_belief", "a list of 7 probabilities (trust 1..7)", b0)
    if abs(sum(b0) - 1.0) > SAME_FLOAT:
        raise tru.fail("initial_belief", f"probabilities summing to 1 (they sum to {sum(b0)!r})")
    sc = tru.sub("scenarios")
    scenarios: dict[str, TrustScenario] = {}
    for t in TASKS:
        for kind in SCENARIO_KINDS:
            s = sc.sub(f"{t}_{kind}")
            # physical ranges: the mean alpha*h + beta of the next trust level stays within
            # a few hundred levels of the 1..7 scale, and sigma is a width in levels
            scenarios[f"{t}_{kind}"] = TrustScenario(
                s.number("alpha", -10, 10, what="a trust persistence in [-10, 10]"),
                s.number("beta", -100, 100, what="a trust offset in [-100, 100] levels"),
                s.number("sigma", 0.01, 100, what="a standard deviation in [0.01, 100] levels"),
                s.string("source"),
            )
            s.done()
    sc.done()
    tru.done()
    trust = Trust(tuple(float(v) for v in b0), scenarios)

    es = top.sub("estimator")
    estimator = Estimator(
        es.integer("resolution", 1, 20),
        es.number("belief_sd", 0.01, 100, what="a belief width in [0.01, 100] trust levels"),
    )
    es.done()

    fa = top.sub("fatigue")
    # rates are per round: above 10 a curve saturates within a tenth of a round
    fatigue = Fatigue(
        fa.number("F_max", 0, 1e6, lo_open=True, what="a maximum in (0, 1e6]"),
        fa.integer("levels", 1, 200),
        fa.number("k_work", 0, 10, lo_open=True, what="a rate per round in (0, 10]"),
        fa.number("t_half", 0, 1e6, what="a number of rounds in [0, 1e6]"),
        fa.number("k_rest", 0, 10, lo_open=True, what="a rate per round in (0, 10]"),
        fa.number("lambda", 0),
        0,
    )
    fatigue = dataclasses.replace(fatigue, initial_level=fa.integer("initial_level", 0, fatigue.levels))
    model = fa.string("model")
    if model not in FATIGUE_MODELS:
        raise fa.fail("model", f"one of {list(FATIGUE_MODELS)}", model)
    fatigue = dataclasses.replace(
        fatigue,
        model=model,
        anchors_per_level=fa.integer("anchors_per_level", 1, 100),
        saturation=fa.positive("saturation"),
    )
    if fatigue.lam * fatigue.F_max >= 1:
        raise fa.fail("lambda", f"lambda*F_max < 1 so that rewards stay positive (F_max={fatigue.F_max})", fatigue.lam)
    fa.done()

    st = top.sub("strategy")
    step = st.number("grid_step", 1e-4, 1, what="a step in [0.0001, 1] dividing 1")
    if abs(round(1 / step) * step - 1) > SAME_FLOAT:
        raise st.fail("grid_step", "a step in (0, 1] that divides 1 (e.g. 0.01, 0.05, 0.1)", step)
    strategy = Strategy(step, st.integer("depth", 0, 50), st.prob("lambda_R"), st.prob("lambda_P"))
    st.done()

    nu = top.sub("numerics")
    numerics = Numerics(
        nu.integer("probability_denominator", 10, 10**12), nu.integer("rounding_denominator", 10, 10**12)
    )
    nu.done()
    top.done()

    return Params(
        source,
        rounds,
        e_p,
        tuple(float(m) for m in mixes_raw),
        time_rewards,
        acc,
        robots,
        human,
        trust,
        estimator,
        fatigue,
        strategy,
        numerics,
    )


def _to_raw(params: Params) -> dict[str, Any]:
    """Inverse of parse_params (same layout as the TOML file)."""
    return {
        "game": {
            "rounds": params.rounds,
            "accuracy_requirement": params.accuracy_requirement,
            "design_task_mixes": list(params.design_task_mixes),
        },
        "rewards": {
            "time": {t: dataclasses.asdict(r) for t, r in params.time_rewards.items()},
            "accuracy": dataclasses.asdict(params.accuracy_rewards),
        },
        "robots": {n: {"description": r.description, "p_success": dict(r.p_success)} for n, r in params.robots.items()},
        "human": {"k": params.human.k, "c": dict(params.human.c), "P0": dict(params.human.P0)},
        "trust": {
            "initial_belief": list(params.trust.initial_belief),
            "scenarios": {k: dataclasses.asdict(s) for k, s in params.trust.scenarios.items()},
        },
        "estimator": dataclasses.asdict(params.estimator),
        "fatigue": {
            "F_max": params.fatigue.F_max,
            "levels": params.fatigue.levels,
            "k_work": params.fatigue.k_work,
            "t_half": params.fatigue.t_half,
            "k_rest": params.fatigue.k_rest,
            "lambda": params.fatigue.lam,
            "initial_level": params.fatigue.initial_level,
            "model": params.fatigue.model,
            "anchors_per_level": params.fatigue.anchors_per_level,
            "saturation": params.fatigue.saturation,
        },
        "strategy": dataclasses.asdict(params.strategy),
        "numerics": dataclasses.asdict(params.numerics),
    }
