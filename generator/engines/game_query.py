"""A requirement's own PCTL formula read as a quantity of the game's paths (issue 26).

The finite model's vocabulary is mapped onto what a simulated path of the game carries
(model/simulate.py, PathSamples), by the model's names and never by a requirement's name:

* reward structures (templates/hrc.prism.j2) -> the path's accumulated reward
  (engines/shapes.REWARD_METRIC: "time" efficiency, "c_rate" the correct-round rate, "trust"
  mean trust, "fatigue" mean fatigue in levels (the game's continuous value / unit),
  "trust_end", "fatigue_end", "checks", "rexec", "errors"), each with its range from the
  model's own numbers (the rewards' extremes over N rounds, the scales 1..7 and 0..levels);
* the label "end" (r = N) -> the path's final state; the variables ``trust`` (hidden trust),
  ``fa`` (the fatigue level the robot reads) and ``r`` (= N) and the constant N there.

Readable shapes: ``R{"r"} op b [ F "end" ]`` (expected reward) and ``P op b [ F "end" & phi ]``
(probability that phi holds at the final state: "end" holds there only, and a path stays in
it). Anything else -- another path formula, a reward structure or variable the game has no
counterpart for, min/max, a filter -- raises GameUnsupported with the reason.
"""

from __future__ import annotations

__all__ = ["END", "FINAL_VARIABLES", "GameQuery", "game_query", "reward_ranges"]

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from generator.engines.shapes import REWARD_METRIC
from generator.errors import GameUnsupported, PropertyFileError
from generator.model.game import PLAYED, GameTables, human_works
from generator.model.params import TASKS
from generator.model.simulate import PathSamples
from generator.props.prism_ast import Binary, Ident, Ite, Label, Lit, Node, Query, Temporal, Unary
from generator.props.prism_ast import to_text
from generator.props.prism_lang import parse_property
from generator.props.results import evaluate_constant_expression

END = "end"
FINAL_VARIABLES = ("trust", "fa", "r")


@dataclass(frozen=True)
class GameQuery:
    """What a requirement asks of the game: the mean of ``quantity`` per path (kind
    "probability": a 0/1 indicator, kind "reward": a value in [lo, hi]) compared with bound."""

    kind: str
    op: str
    bound: float
    lo: float
    hi: float
    metric: str | None  # reward: the PathSamples metric
    condition: Node | None  # probability: the state formula at the final state
    reads: str  # one line: what the formula is read as on the game

    def quantity(self, s: PathSamples, rounds: int) -> np.ndarray:
        if self.kind == "reward":
            return s.metrics[self.metric]
        return np.broadcast_to(_state(self.condition, s, rounds), (s.paths,)).astype(bool)


def reward_ranges(tables: GameTables) -> dict[str, tuple[float, float]]:
    """[lo, hi] of every reward structure's path total, from the model's numbers."""
    p = tables.params
    n, f = p.rounds, p.fatigue
    per_round = []
    for t in TASKS:
        for ws in PLAYED:
            base = tables.time_reward(t, ws, 0)
            per_round += [base, base * (1 - f.lam * f.F_max) if human_works(ws) else base]
    acc = [tables.accuracy_reward(ws) for ws in PLAYED]
    levels = float(f.levels)
    return {
        "time": (n * min(0.0, *per_round), n * max(per_round)),
        "c_rate": (min(0.0, *acc), max(acc)),
        "trust": (1.0, 7.0),
        "trust_end": (1.0, 7.0),
        "fatigue": (0.0, levels),
        "fatigue_end": (0.0, levels),
        "checks": (0.0, float(n)),
        "rexec": (0.0, float(n)),
        "errors": (0.0, float(n)),
    }


def game_query(text: str, tables: GameTables) -> GameQuery:
    """The requirement ``text`` (a bounded P or R query) on the game, or GameUnsupported."""
    try:
        q = parse_property(text)
    except PropertyFileError as exc:
        raise GameUnsupported(f"the formula does not parse: {exc}") from None
    if not isinstance(q, Query) or q.kind not in ("P", "R") or q.rel not in (">=", ">", "<=", "<"):
        raise GameUnsupported(
            'only a bounded P or R query (P>=b [...], R{"r"}<=b [...]) is a requirement the game can test'
        )
    if q.state_filter is not None:
        raise GameUnsupported("a state filter {...} in the query: the game starts in one state")
    try:
        bound = float(evaluate_constant_expression(q.bound, {"N": tables.params.rounds}))
    except (KeyError, ValueError, ZeroDivisionError) as exc:
        raise GameUnsupported(f"its bound is not a number the game knows ({exc})") from None
    path = q.path
    while isinstance(path, Unary) and path.op == "()":
        path = path.arg
    if not isinstance(path, Temporal) or path.op != "F" or path.bound is not None or path.left is not None:
        raise GameUnsupported(
            f"path formula {to_text(path)!r}: the game's paths keep their final "
            'state only, so only an unbounded F "end" or F "end" & phi '
            "is read on them"
        )
    conjuncts = _conjuncts(path.right)
    if Label(END) not in conjuncts:
        raise GameUnsupported(
            f'target {to_text(path.right)!r} is not conjoined with "end": '
            "F phi would need phi at every state of the path, the game's "
            "paths keep their final state only"
        )
    rest = [c for c in conjuncts if c != Label(END)]
    if q.kind == "R":
        if rest:
            raise GameUnsupported(
                'a reward to F "end" & phi: a path may never reach phi '
                '(infinite reward); the game reads R[F "end"] only'
            )
        if not isinstance(q.reward, str):
            raise GameUnsupported('an unnamed reward structure: name it, R{"name"}')
        if q.reward not in REWARD_METRIC:
            raise GameUnsupported(
                f"reward structure {q.reward!r} has no counterpart on the "
                f"game's paths (known: {', '.join(REWARD_METRIC)})"
            )
        lo, hi = reward_ranges(tables)[q.reward]
        metric = REWARD_METRIC[q.reward]
        return GameQuery(
            "reward",
            q.rel,
            bound,
            lo,
            hi,
            metric,
            None,
            f"mean of the path's {metric} (reward {q.reward!r}), range [{lo:g}, {hi:g}]",
        )
    cond: Node = Lit(True, "true")
    for c in rest:
        cond = c if cond == Lit(True, "true") else Binary("&", cond, c)
    _check_state(cond)
    return GameQuery(
        "probability", q.rel, bound, 0.0, 1.0, None, cond, f"fraction of paths whose final state has {to_text(cond)}"
    )


def _conjuncts(n: Node | None) -> list[Node]:
    while isinstance(n, Unary) and n.op == "()":
        n = n.arg
    if isinstance(n, Binary) and n.op == "&":
        return _conjuncts(n.left) + _conjuncts(n.right)
    return [n] if n is not None else []


def _check_state(n: Node) -> None:
    """GameUnsupported unless ``n`` is a state formula over the final variables."""
    if isinstance(n, Lit):
        return
    if isinstance(n, Ident):
        if n.name not in FINAL_VARIABLES + ("N",):
            raise GameUnsupported(
                f"variable or formula {n.name!r}: the game's final state "
                f"carries only {', '.join(FINAL_VARIABLES)} (and N)"
            )
        return
    if isinstance(n, Label):
        if n.name != END:
            raise GameUnsupported(f"label {n.name!r} has no counterpart on the game's paths")
        return
    if isinstance(n, Unary) and n.op in ("!", "-", "()"):
        return _check_state(n.arg)
    if isinstance(n, Binary) and n.op in _OPS:
        _check_state(n.left)
        _check_state(n.right)
        return
    if isinstance(n, Ite):
        for a in (n.cond, n.then, n.other):
            _check_state(a)
        return
    raise GameUnsupported(
        f"{to_text(n)!r} in the target: only arithmetic, comparisons and "
        "Boolean connectives over the final state are read on the game"
    )


_OPS: dict[str, Any] = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.true_divide,
    "&": np.logical_and,
    "|": np.logical_or,
    "=>": lambda a, b: np.logical_or(np.logical_not(a), b),
    "<=>": np.equal,
    "=": np.equal,
    "!=": np.not_equal,
    "<": np.less,
    "<=": np.less_equal,
    ">": np.greater,
    ">=": np.greater_equal,
}


def _state(n: Node, s: PathSamples, rounds: int) -> Any:
    if isinstance(n, Lit):
        v = n.value
        return float(v) if isinstance(v, Fraction) else v
    if isinstance(n, Ident):
        return rounds if n.name in ("r", "N") else s.final[n.name]
    if isinstance(n, Label):
        return True  # "end": every path ends in it
    if isinstance(n, Unary):
        a = _state(n.arg, s, rounds)
        return a if n.op == "()" else (np.logical_not(a) if n.op == "!" else -a)
    if isinstance(n, Ite):
        return np.where(_state(n.cond, s, rounds), _state(n.then, s, rounds), _state(n.other, s, rounds))
    assert isinstance(n, Binary)
    return _OPS[n.op](np.asarray(_state(n.left, s, rounds)), np.asarray(_state(n.right, s, rounds)))
